//! The one error type of the sample module: bad size distributions, files that cannot be read or
//! parsed, and generations that cannot reach their solid fraction.
//!
//! Every variant carries a message written for the user: what was wrong and, where there is one,
//! what to do about it. Nothing in this module panics on bad input.

/// What went wrong while building, reading or writing a sample.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampleError {
    /// A size distribution with impossible parameters (negative diameter, fraction outside
    /// [0, 1], a sieve table that is not increasing, ...).
    #[error("invalid size distribution: {0}")]
    InvalidPsd(String),
    /// A request the generator cannot honour (phi0 outside (0, 0.74), too few particles for the
    /// cell, a solid fraction that the overlap removal could not reach).
    #[error("sample generation failed: {0}")]
    Generation(String),
    /// A file that could not be opened, read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A file whose content is not what was expected.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file (or the name given to an in-memory text).
        path: String,
        /// 1-based line number.
        line: usize,
        /// What was found and what was expected.
        message: String,
    },
    /// A packing that cannot be written in the requested format (e.g. a cell that LAMMPS cannot
    /// represent).
    #[error("cannot write this packing: {0}")]
    Unrepresentable(String),
}

impl SampleError {
    /// A parse error at `line` (1-based) of `path`.
    pub fn parse(path: &str, line: usize, message: impl Into<String>) -> Self {
        SampleError::Parse {
            path: path.to_string(),
            line,
            message: message.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &str, err: &std::io::Error) -> Self {
        SampleError::Io {
            path: path.to_string(),
            message: err.to_string(),
        }
    }
}
