//! Jamming criteria: the quantities of `criteria.md` computed from the engine's read-only
//! [`crate::engine::record::Record`]s, and the detectors that locate transitions in them.
//!
//! Owns: every series column and every detector. May not touch: the engine's state (records are
//! read-only snapshots) or files (that is [`crate::output`]).

pub mod detect;
pub mod series;
