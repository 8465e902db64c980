//! Why a picture could not be made or written.

use std::path::PathBuf;

/// Why a picture could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("cannot make a {width}×{height} px picture: {reason}")]
    Size { width: u32, height: u32, reason: &'static str },
    #[error("nothing to animate: the session has no trial with frames")]
    NoFrames,
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("encoding PNG {path}: {message}")]
    Png { path: PathBuf, message: String },
    #[error("encoding GIF: {0}")]
    Gif(#[from] gif::EncodingError),
    #[error("cannot run ffmpeg ({path}): {source}")]
    FfmpegSpawn { path: PathBuf, source: std::io::Error },
    #[error("ffmpeg failed ({status}) writing {path}: {stderr}")]
    Ffmpeg { path: PathBuf, status: String, stderr: String },
}
