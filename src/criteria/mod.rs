//! Jamming criteria: the quantities of `criteria.md` computed from the engine's read-only
//! [`crate::engine::record::Record`]s, and the detectors that locate transitions in them.
//!
//! Owns: every series column and every detector. May not touch: the engine's state (records are
//! read-only snapshots) or files (that is [`crate::output`]).
//!
//! One file per quantity: [`stress_strain`], [`coordination`], [`rattlers`], [`energy`],
//! [`percolation`], [`second_order_work`], [`inertial`], [`unbalanced`], [`order`];
//! [`quantities::compute_row`] assembles them into a [`series::SeriesRow`].

pub mod coordination;
pub mod detect;
pub mod energy;
pub mod error;
pub mod inertial;
pub mod order;
pub mod percolation;
pub mod quantities;
pub mod rattlers;
pub mod second_order_work;
pub mod series;
pub mod stress_strain;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod unbalanced;
