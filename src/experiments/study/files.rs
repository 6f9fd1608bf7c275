//! The study's error type and the file helpers every study file goes through.

use std::path::Path;

use sha2::{Digest, Sha256};
use thiserror::Error;

use crate::config::ConfigError;

#[derive(Debug, Error)]
pub enum StudyError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{path}: {msg}")]
    Io { path: String, msg: String },
    #[error("{0}")]
    Refused(String),
}

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> StudyError {
    StudyError::Io {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

pub fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Writes `bytes` to `path` atomically, through the crate's one atomic writer.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    crate::config::outputs::write_atomic(path, bytes)
        .map_err(|e| StudyError::Refused(e.to_string()))
}
