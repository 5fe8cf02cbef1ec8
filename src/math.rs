//! Type aliases so that hot code reads `Vector`, not `nalgebra::Vector3<f64>`.

/// A 3-vector of f64 (positions, velocities, forces), SI units.
pub type Vector = nalgebra::Vector3<f64>;
/// A 3×3 matrix of f64 (cell matrix H, velocity gradient L, stress σ).
pub type Matrix = nalgebra::Matrix3<f64>;
/// An integer image shift across the periodic cell, in cell vectors.
pub type Image = [i32; 3];

/// The image shift of a listed pair, in cell vectors: a component is −1, 0 or 1 at the
/// neighbour build (the cell is at least 4 largest diameters wide) and stays so until the
/// next; i16 keeps the contact entry at 40 bytes.
pub type PairImage = [i16; 3];
