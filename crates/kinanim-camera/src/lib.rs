//! kinanim's cameras in 3-D.
//!
//! * [`camera`]: the pinhole with OpenCV's lens distortion (k1, k2, p1, p2), projection and its
//!   inverse.
//! * [`dlt`]: the 11-parameter DLT from known points, its decomposition into a camera, and
//!   DLTdv's pixel convention.
//! * [`calibrate`]: DLT → modified DLT (no skew: a real camera) → the lens refined, with each
//!   point's reprojection residual and outliers flagged.
//! * [`triangulate`]: a marker from two or more cameras, with its residual, uncertainty and the
//!   cameras dropped.
//! * [`wand`]: sparse bundle adjustment of the cameras with a wand's positions;
//!   [`essential`]: cameras from a wand alone (the essential matrix), then adjusted.
//! * [`file`]: `CAL.json`, DLTdv/easyWand coefficient CSVs, the points' and pixels' CSVs.
//!
//! World coordinates are the calibration object's (its points define the lab frame), metres;
//! pixels are kinanim's everywhere: u right, v down, the top-left pixel's centre at (0, 0).

use std::path::PathBuf;

pub mod calibrate;
pub mod camera;
pub mod dlt;
pub mod essential;
pub mod file;
pub mod lm;
pub mod triangulate;
pub mod wand;

pub use calibrate::{calibrate, CameraCalibration, Lens, Observation};
pub use camera::{Camera, Distortion};
pub use file::{CalibrationFile, NamedCamera};
pub use triangulate::{triangulate, Point, View};

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    /// A file that is not what it should be (line 0: the file as a whole).
    #[error("{}{}: {message}", path.display(), if *line > 0 { format!(", line {line}") } else { String::new() })]
    Parse { path: PathBuf, line: usize, message: String },
    #[error("{message}")]
    Calibration { message: String },
}
