//! Type aliases so that hot code reads `Vector`, not `nalgebra::Vector3<f64>`.

/// A 3-vector of f64 (positions, velocities, forces), SI units.
pub type Vector = nalgebra::Vector3<f64>;
/// A 3×3 matrix of f64 (cell matrix H, velocity gradient L, stress σ).
pub type Matrix = nalgebra::Matrix3<f64>;
/// An integer image shift across the periodic cell, in cell vectors.
pub type Image = [i32; 3];
