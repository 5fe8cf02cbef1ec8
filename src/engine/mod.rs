//! The DEM engine: a periodic cell of frictional polydisperse spheres under affine deformation,
//! with strain and stress servos.
//!
//! Owns: the cell, the particle arrays, the contact store, forces, the integrator, servos,
//! checkpoints and the read-only [`record::Record`] it hands to the criteria.
//! May not touch: the language, the criteria, the outputs. It knows nothing of `.jam` files.

pub mod record;
pub mod sample;
