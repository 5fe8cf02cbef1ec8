//! The one error type of the criteria: a record or a context that the quantities cannot be
//! computed from. Every message names the offending field so that the caller can fix its input.

/// Why a series row could not be computed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("criteria: {message}")]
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
