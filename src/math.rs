//! Type aliases so that hot code reads `Vector`, not `nalgebra::Vector3<f64>`, the small
//! helpers on them that more than one module needs, and the four-lane type of the hot loops
//! ([`lanes`]).

pub mod lanes;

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

/// Every entry off the diagonal is zero.
pub fn is_diagonal(h: &Matrix) -> bool {
    (0..3).all(|a| (0..3).all(|b| a == b || h[(a, b)] == 0.0))
}

/// `h x`; with `DIAGONAL` (h has zeros off its diagonal) as the three products `h_aa x_a`.
/// The full product adds the exact zeros `h_ab x_b`, which leave every nonzero component as
/// it is, so the two differ at most in the sign of a zero component (and in which components
/// a NaN or an infinity of x spreads to).
#[inline(always)]
pub fn mat_vec<const DIAGONAL: bool>(h: &Matrix, x: Vector) -> Vector {
    if DIAGONAL {
        Vector::new(h[(0, 0)] * x.x, h[(1, 1)] * x.y, h[(2, 2)] * x.z)
    } else {
        h * x
    }
}
