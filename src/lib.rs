//! `jam`: jamming and unjamming of frictional particle packings.
//!
//! The data flows one way, and the modules follow it:
//!
//! `.jam` text → [`lang`] (grammar, syntax tree with spans, diagnostics) → [`program`] (typed
//! stages in SI units) → [`engine`] (cell, particles, contacts, forces, integrator, servos) →
//! [`criteria`] (quantities and detectors over the engine's read-only records) → [`output`]
//! (Parquet, manifests) → [`run`] (one run driven stage by stage into its folder) → [`batch`]
//! (sweeps, dependencies, parallel runs) → [`cli`].
//!
//! Engine code never knows about the language; criteria never mutate the engine; output never
//! computes physics. Below them all: [`math`] (vectors, cell matrices) and [`input_file`] (input
//! files read safely, whoever parses them).

pub mod batch;
pub mod cli;
pub mod criteria;
pub mod engine;
pub mod figures;
pub mod input_file;
pub mod lang;
pub mod math;
pub mod output;
pub mod program;
pub mod run;
