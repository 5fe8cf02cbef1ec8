//! The engine's read-only snapshot at a record: everything the criteria need, nothing more.
//!
//! This is the contract between [`crate::engine`] and [`crate::criteria`]: the engine fills a
//! [`Record`] without changing its own state; the criteria read it and never reach back.
//!
//! Conventions (criteria spec, "Conventions"):
//! - The cell matrix `H` has the three cell vectors as its columns; a point is `x = H s` with
//!   fractional coordinates `s ∈ [0, 1)³`. Orthorhombic cells are diagonal; simple shear xz
//!   tilts the cell with `H[(0, 2)] ≠ 0`.
//! - A contact joins particle `i` (the paper's p) and the periodic image of particle `j` (q)
//!   displaced by `H · image`: its branch vector is `l = x_j + H·image − x_i`.
//! - `force` is the force that i exerts on j, so a compressive contact has `force · branch > 0`.
//! - Stresses are positive in compression: `σ = (1/V) Σ_c f^c ⊗ l^c`, symmetrised.
//! - All values are SI.

use crate::math::{Image, Matrix, Vector};
use serde::{Deserialize, Serialize};

/// One contact at a record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactRecord {
    /// First particle (p), `i < j` or `i == j` only across an image (never for `image == 0`).
    pub i: u32,
    /// Second particle (q).
    pub j: u32,
    /// Image shift of j, in cell vectors: `l = x_j + H·image − x_i`.
    pub image: Image,
    /// Branch vector `l^c` (m), from the centre of i to the centre of j's image.
    pub branch: Vector,
    /// Overlap `δ = r_i + r_j − |l| > 0` (m).
    pub overlap_m: f64,
    /// Magnitude of the normal force `f_n ≥ 0` (N), elastic part only (no damping).
    pub normal_force_n: f64,
    /// Tangential (elastic, Coulomb-capped) force vector on j (N), perpendicular to `branch`.
    pub tangential_force: Vector,
    /// Total elastic contact force on j (N): `f_n l/|l| + f_t`, the normal part pushing j away
    /// from i, so `force · branch > 0` in compression.
    pub force: Vector,
    /// The tangential force sits on the Coulomb limit (the integrator's cap flag).
    pub sliding: bool,
}

/// A snapshot of the whole state at one record. Owned, so the criteria can keep the previous
/// record for increments (second-order work) while the engine runs on.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Record {
    /// Integration step since the start of the run.
    pub step: u64,
    /// Simulated time since the start of the run (s).
    pub time_s: f64,
    /// Cell matrix H (columns are the cell vectors), m.
    pub cell: Matrix,
    /// Cell matrix at the start of the run (for strains from the run start).
    pub cell_at_run_start: Matrix,
    /// Velocity gradient L currently applied to the cell (1/s): `dH/dt = L H`.
    pub velocity_gradient: Matrix,
    /// Particle centres, wrapped into the cell (m).
    pub positions: Vec<Vector>,
    /// How many cell vectors each particle has been wrapped by since the run start, so that
    /// `positions[k] + H·wraps[k]` is continuous in time.
    pub wraps: Vec<Image>,
    /// Velocity fluctuation about the affine field `L x` (m/s).
    pub velocities: Vec<Vector>,
    /// Angular velocities (rad/s).
    pub spins: Vec<Vector>,
    /// Radii (m).
    pub radii: Vec<f64>,
    /// Masses after density scaling (kg).
    pub masses: Vec<f64>,
    /// Resultant of the contact forces on each particle (N), no damping, no drag.
    pub contact_force: Vec<Vector>,
    /// Non-affine displacement accumulated from the fluctuating velocity since the run start (m).
    pub nonaffine_displacement: Vec<Vector>,
    /// Every contact with `δ > 0`, sorted by `(i, j, image)`.
    pub contacts: Vec<ContactRecord>,
    /// Love–Weber contact stress (Pa), symmetric, compression positive.
    pub stress_contact: Matrix,
    /// Kinetic stress `(1/V) Σ m v'⊗v'` of the fluctuations (Pa), compression positive.
    pub stress_kinetic: Matrix,
    /// Kinetic energy of the fluctuations, translation + rotation (J).
    pub e_kin: f64,
    /// Elastic energy `Σ_c (f_n²/2k_n + |f_t|²/2k_s)` (J).
    pub e_pot: f64,
    /// Normal contact stiffness in force at this record (N/m).
    pub kn_n_per_m: f64,
    /// Tangential contact stiffness in force at this record (N/m).
    pub ks_n_per_m: f64,
    /// Coulomb friction coefficient in force at this record.
    pub friction: f64,
    /// Mass (density) scaling factor s in force (1 = none).
    pub density_scale: f64,
}

impl Record {
    /// A record of no particles and no contacts, to be filled by `Engine::record_into`.
    pub fn empty() -> Record {
        Record {
            step: 0,
            time_s: 0.0,
            cell: Matrix::zeros(),
            cell_at_run_start: Matrix::zeros(),
            velocity_gradient: Matrix::zeros(),
            positions: Vec::new(),
            wraps: Vec::new(),
            velocities: Vec::new(),
            spins: Vec::new(),
            radii: Vec::new(),
            masses: Vec::new(),
            contact_force: Vec::new(),
            nonaffine_displacement: Vec::new(),
            contacts: Vec::new(),
            stress_contact: Matrix::zeros(),
            stress_kinetic: Matrix::zeros(),
            e_kin: 0.0,
            e_pot: 0.0,
            kn_n_per_m: 0.0,
            ks_n_per_m: 0.0,
            friction: 0.0,
            density_scale: 1.0,
        }
    }

    /// Cell volume `det H` (m³).
    pub fn volume_m3(&self) -> f64 {
        self.cell.determinant().abs()
    }
}
