//! Video in: markers tracked from a camera's own frames and calibrated into metres.
//!
//! - [`source`]: frames decoded in order through the system's ffmpeg, with their times;
//! - [`detect`]: round markers (bright, or of a colour) found and refined to a fraction of a
//!   pixel, each with a quality score and a position uncertainty;
//! - [`assign`]: the Hungarian method (a minimum-cost assignment of tracks to detections);
//! - [`track`]: identities kept by a constant-velocity prediction and one global assignment per
//!   frame under a maximum speed; static spots dropped; the ball tracked by its colour;
//! - [`plane`]: planar calibration (a scale, an origin and a direction, or a homography from
//!   four or more known points) from pixels into lab metres.
//!
//! Pixel convention: `u` to the right, `v` down, the centre of the top-left pixel at (0, 0), so
//! a pixel covers `u ± 0.5`, `v ± 0.5`.

pub mod assign;
pub mod detect;
pub mod plane;
pub mod source;
pub mod track;

use std::path::PathBuf;

/// What can go wrong reading and tracking a video. `NoFfmpeg` and `Io` are the machine's; the
/// rest are the input's.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("reading video needs {program} on PATH (install ffmpeg)")]
    NoFfmpeg { program: &'static str },
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    #[error("{}: not a video kinanim can read: {message}", path.display())]
    NotVideo { path: PathBuf, message: String },
    #[error("{}: frame {frame}: {message}", path.display())]
    Decode { path: PathBuf, frame: usize, message: String },
    #[error("{}: frame {frame}: {message}", path.display())]
    Track { path: PathBuf, frame: usize, message: String },
    #[error("{message}")]
    Usage { message: String },
    #[error("{}: {message}", path.display())]
    Calibration { path: PathBuf, message: String },
}

impl VideoError {
    /// Whether the input (the file, the options) is at fault rather than the machine.
    pub fn is_input(&self) -> bool {
        !matches!(self, VideoError::NoFfmpeg { .. } | VideoError::Io { .. })
    }
}
