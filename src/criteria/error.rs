//! The one error type of the criteria: a record or a context that the quantities cannot be
//! computed from. Every message names the offending field so that the caller can fix its input.

use std::fmt;

/// Why a series row could not be computed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CriteriaError {
    /// Human-readable explanation, naming the field and the value that is wrong.
    pub message: String,
}

impl CriteriaError {
    /// An error with the given message.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

impl fmt::Display for CriteriaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "criteria: {}", self.message)
    }
}

impl std::error::Error for CriteriaError {}
