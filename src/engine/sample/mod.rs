//! Samples: particle size distributions, overlap-free generation at a solid fraction, and
//! exchange with other codes (LAMMPS data files, extended XYZ for OVITO).
//!
//! Owns: turning a size distribution and a seed into a [`Packing`]; reading and writing
//! packings. May not touch: the integrator or contact store (the engine builds its state from a
//! [`Packing`]).

pub mod cell_list;
pub mod error;
pub mod generate;
pub mod lammps;
pub mod overlap;
pub mod psd;
pub mod xyz;

pub use error::SampleError;
pub use generate::{generate, generate_with_stats, GenerationStats};
pub use lammps::{format_lammps_data, parse_lammps_data, read_lammps_data, write_lammps_data};
pub use psd::Psd;
pub use xyz::{format_xyz, write_xyz};

use crate::math::{Matrix, Vector};
use serde::{Deserialize, Serialize};

/// A set of spheres in a periodic cell, before (or outside) any simulation: the hand-off
/// between sample generation / file readers and the engine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Packing {
    /// Cell matrix H, columns are the cell vectors (m). Generated samples are cubic.
    pub cell: Matrix,
    /// Particle centres inside the cell (m).
    pub positions: Vec<Vector>,
    /// Radii (m).
    pub radii: Vec<f64>,
    /// Material density of each particle (kg/m³), before any mass scaling.
    pub density_kg_per_m3: Vec<f64>,
    /// Translational velocities (m/s), when the source had them (a LAMMPS `Velocities`
    /// section); generated samples have none (all at rest).
    pub velocities: Option<Vec<Vector>>,
}

impl Packing {
    /// Solid fraction `Σ (4/3)π r³ / det H` (overlaps not subtracted).
    pub fn solid_fraction(&self) -> f64 {
        let vs: f64 = self
            .radii
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .sum();
        vs / self.cell.determinant().abs()
    }
}
