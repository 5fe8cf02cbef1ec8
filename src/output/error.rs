//! The one error type of [`crate::output`]: a message that names the file and what went wrong.

use std::fmt;
use std::path::Path;

/// Writing or reading an output failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct OutputError {
    message: String,
}

impl OutputError {
    /// An error with this message.
    pub fn new(message: impl Into<String>) -> OutputError {
        OutputError {
            message: message.into(),
        }
    }

    /// An error about `path`.
    pub fn at(path: &Path, what: impl fmt::Display) -> OutputError {
        OutputError::new(format!("{}: {what}", path.display()))
    }

    /// The message.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl From<std::io::Error> for OutputError {
    fn from(e: std::io::Error) -> Self {
        OutputError::new(format!("i/o error: {e}"))
    }
}

impl From<parquet::errors::ParquetError> for OutputError {
    fn from(e: parquet::errors::ParquetError) -> Self {
        OutputError::new(format!("parquet: {e}"))
    }
}

impl From<arrow_schema::ArrowError> for OutputError {
    fn from(e: arrow_schema::ArrowError) -> Self {
        OutputError::new(format!("arrow: {e}"))
    }
}
