//! The `.jam` language: grammar, syntax tree with spans, units and diagnostics.
//!
//! Owns: text → [`ast::File`] and the [`diagnostic::Diagnostic`] type. May not touch: the
//! engine; meaning is given by [`crate::program::compile`](mod@crate::program::compile).

// A diagnostic is a value the user reads; it is returned rarely, so its size does not matter.
#![allow(clippy::result_large_err)]

pub mod ast;
pub mod diagnostic;
pub mod parse;
pub mod units;

pub use diagnostic::Diagnostic;
pub use parse::{parse_override_value, parse_source};
