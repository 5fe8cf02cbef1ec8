//! The bench apparatus of jam, kept out of the tool: the side-by-side protocol with LAMMPS and
//! the profiling workload that the binaries under `src/bin/` and the scripts under `bench/` run.
//!
//! Owns: benchmark protocols, their inputs and their reports.
//! May not touch: the engine beyond its public API and the `bench-hooks` feature.

pub mod lammps_compare;
pub mod workload;
