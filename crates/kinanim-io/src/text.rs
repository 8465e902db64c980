//! Stub: to be written.
use std::path::Path;

use kinanim_core::Trial;

use crate::{ReadError, ReadOptions};

/// Parses a trial from the bytes of `path`.
pub fn parse(path: &Path, _bytes: &[u8], _options: &ReadOptions) -> Result<Trial, ReadError> {
    Err(ReadError::Empty {
        path: path.to_path_buf(),
    })
}
