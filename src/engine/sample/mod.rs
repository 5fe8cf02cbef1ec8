//! Samples: particle size distributions, overlap-free generation at a solid fraction, and
//! exchange with other codes (LAMMPS data files, extended XYZ for OVITO).
//!
//! Owns: turning a size distribution and a seed into a [`Packing`]; reading and writing
//! packings. May not touch: the integrator or contact store (the engine builds its state from a
//! [`Packing`]).
//!
//! One file per concept: [`psd`] (size distributions, by number or by mass), [`generate`](mod@generate)
//! (insertion and frictionless growth to φ0), [`cell_list`] (pair search in any periodic cell),
//! [`overlap`] (O(N) and O(N²) overlap checks), [`lammps`] (LAMMPS data files), [`xyz`]
//! (extended XYZ for OVITO), [`error`] (the one error type). See `docs/samples.md`.

#![deny(missing_docs)]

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
    /// Check that the packing is usable by the engine: as many positions, radii and densities
    /// (and velocities, if any) as particles, all finite, radii and densities positive, and a
    /// cell of positive volume. Readers and the generator produce valid packings; this is for
    /// packings built or edited by hand.
    pub fn check(&self) -> Result<(), SampleError> {
        let n = self.radii.len();
        let bad = |m: String| Err(SampleError::Generation(format!("invalid packing: {m}")));
        if self.positions.len() != n || self.density_kg_per_m3.len() != n {
            return bad(format!(
                "{} positions, {n} radii, {} densities",
                self.positions.len(),
                self.density_kg_per_m3.len()
            ));
        }
        if let Some(v) = &self.velocities {
            if v.len() != n || v.iter().any(|x| !x.iter().all(|c| c.is_finite())) {
                return bad(format!(
                    "{} velocities for {n} particles, or a non-finite one",
                    v.len()
                ));
            }
        }
        let det = self.cell.determinant();
        if !(det.is_finite() && det > 0.0) {
            return bad(format!(
                "the cell matrix has determinant {det}; it must be positive"
            ));
        }
        if let Some(k) = (0..n).find(|&k| !(self.radii[k].is_finite() && self.radii[k] > 0.0)) {
            return bad(format!("particle {k} has radius {}", self.radii[k]));
        }
        if let Some(k) = (0..n).find(|&k| {
            let rho = self.density_kg_per_m3[k];
            !(rho.is_finite() && rho > 0.0)
        }) {
            return bad(format!(
                "particle {k} has density {}",
                self.density_kg_per_m3[k]
            ));
        }
        if let Some(k) = (0..n).find(|&k| !self.positions[k].iter().all(|c| c.is_finite())) {
            return bad(format!("particle {k} has a non-finite position"));
        }
        Ok(())
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    fn one() -> Packing {
        Packing {
            cell: Matrix::identity() * 2.0,
            positions: vec![Vector::new(1.0, 1.0, 1.0)],
            radii: vec![0.5],
            density_kg_per_m3: vec![1000.0],
            velocities: None,
        }
    }

    #[test]
    fn solid_fraction_of_one_sphere_in_a_cube() {
        // (4/3)π(0.5)³ / 8 = π/48.
        assert!((one().solid_fraction() - std::f64::consts::PI / 48.0).abs() < 1e-16);
    }

    #[test]
    fn check_rejects_inconsistent_packings() {
        assert!(one().check().is_ok());
        let mut p = one();
        p.radii.push(0.1);
        assert!(p.check().is_err());
        let mut p = one();
        p.radii[0] = 0.0;
        assert!(p.check().unwrap_err().to_string().contains("radius"));
        let mut p = one();
        p.cell[(2, 2)] = 0.0;
        assert!(p.check().unwrap_err().to_string().contains("determinant"));
        let mut p = one();
        p.velocities = Some(vec![]);
        assert!(p.check().is_err());
        let mut p = one();
        p.positions[0][1] = f64::NAN;
        assert!(p.check().is_err());
    }
}
