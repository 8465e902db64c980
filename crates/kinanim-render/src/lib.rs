//! Seeing the numbers: the paper's two conclusions are that an animation makes analysis much
//! easier and that several motions can be compared at once.
//!
//! - [`view`]: what a picture needs of a trial and of a session (built by the binary from the
//!   analysis), in lab coordinates (metres, x toward the target, y up; pictures look from +z).
//! - [`raster`], [`anim`]: anti-aliased frames (tiny-skia), written as PNG frames, GIF or MP4.
//! - [`plot`]: angle, release and learning-curve plots as SVG and PNG.
//! - [`scene`]: the scene every picture draws (figures, ground, wall, target, views' extents
//!   and floor ticks, in 3-D lab metres) and the view rotation that projects it.
//! - [`report`]: one self-contained HTML file with a canvas viewer, plots and tables.

pub mod anim;
pub mod error;
pub mod overlay;
pub mod plot;
pub mod raster;
pub mod report;
pub mod scene;
pub mod view;

pub use view::{trial_colour, ColorBy, ReleaseView, SessionView, TrialView, VideoBackdrop};
