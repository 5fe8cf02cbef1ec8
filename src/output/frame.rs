//! One dump of a run's particles: the cell, the per-particle values a `dump` asked for, and the
//! contact network. Filled by the run layer from a record (every value arrives computed); read
//! by the particle tables ([`super::particles`]) and the exporters ([`super::export`]).
//!
//! Owns: the [`Frame`] type. May not touch: how its values are computed.

use crate::math::{Matrix, Vector};

/// One contact of a frame (see [`crate::engine::record::ContactRecord`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRow {
    /// First particle p.
    pub i: u32,
    /// Second particle q (its periodic image at `x_i + branch`).
    pub j: u32,
    /// Branch vector `l^c` from the centre of i to that of j's image (m).
    pub branch: Vector,
    /// Normal force magnitude `f_n` (N).
    pub fn_n: f64,
    /// Tangential force vector on j `f_t` (N).
    pub ft_n: Vector,
    /// The tangential force is on the Coulomb limit.
    pub sliding: bool,
}

/// The particles at one dump. Each per-particle field is `None` when the dump left it out;
/// particle `k` of every field is the sample's particle `k` (its id).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The dump's index in the run, from 0.
    pub record: u32,
    /// Integration step since the start of the run.
    pub step: u64,
    /// Simulated time since the start of the run (s).
    pub time_s: f64,
    /// Stage index, from 0.
    pub stage: u32,
    /// Cell matrix H, columns are the cell vectors (m).
    pub cell: Matrix,
    /// Number of particles N.
    pub n: usize,
    /// Unwrapped centres `x + H·n` (m).
    pub position: Option<Vec<Vector>>,
    /// Centres wrapped into the cell (m).
    pub wrapped: Option<Vec<Vector>>,
    /// Radii (m).
    pub radius: Option<Vec<f64>>,
    /// Masses after density scaling (kg).
    pub mass: Option<Vec<f64>>,
    /// Velocity fluctuations about the affine field (m/s).
    pub velocity: Option<Vec<Vector>>,
    /// Angular velocities (rad/s).
    pub spin: Option<Vec<Vector>>,
    /// Resultant contact forces (N).
    pub force: Option<Vec<Vector>>,
    /// Contact counts `z_i`.
    pub contacts: Option<Vec<u32>>,
    /// Rattler flags.
    pub rattler: Option<Vec<bool>>,
    /// The contact network.
    pub network: Option<Vec<ContactRow>>,
}

impl Frame {
    /// A frame of `n` particles holding no field yet.
    pub fn empty(record: u32, step: u64, time_s: f64, stage: u32, cell: Matrix, n: usize) -> Frame {
        Frame {
            record,
            step,
            time_s,
            stage,
            cell,
            n,
            position: None,
            wrapped: None,
            radius: None,
            mass: None,
            velocity: None,
            spin: None,
            force: None,
            contacts: None,
            rattler: None,
            network: None,
        }
    }

    /// The centres to draw: wrapped if the frame has them, else unwrapped.
    pub fn centres(&self) -> Option<&[Vector]> {
        self.wrapped.as_deref().or(self.position.as_deref())
    }
}
