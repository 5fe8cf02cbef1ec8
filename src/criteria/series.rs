//! One row of a run's time series: every column of `criteria.md`, named as the contract names
//! it. Quantities fill it from a record; detectors read slices of it; output writes it.

use serde::{Deserialize, Serialize};

/// The strong-force-network percolation columns for one `k` (`perc_k{K}_{x,y,z}` and
/// `perc_k{K}_wrap_{x,y,z}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Percolation {
    /// The threshold multiple k of the mean contact force.
    pub k: f64,
    /// `min(1, ξ_i / L_i)` of the largest strong cluster along x, y, z.
    pub index: [f64; 3],
    /// Whether that cluster wraps the periodic cell along x, y, z.
    pub wraps: [bool; 3],
}

/// One record's row. `Option` columns are null where the spec says so.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct SeriesRow {
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Index of the path stage (0-based).
    pub stage: u32,
    /// Kind of the path stage (`compress`, `decompress`, `relax`, `consolidate`, `triaxial`,
    /// `cyclic`, `shear`).
    pub stage_kind: String,
    pub phi: f64,
    /// Mean stress (Pa), compression positive.
    pub p: f64,
    /// Deviatoric stress `σ_zz − (σ_xx + σ_yy)/2` (Pa).
    pub q: f64,
    pub sigma_xx: f64,
    pub sigma_yy: f64,
    pub sigma_zz: f64,
    pub sigma_xy: f64,
    pub sigma_yz: f64,
    pub sigma_xz: f64,
    pub q_target: Option<f64>,
    pub p_target: Option<f64>,
    pub eps_v: f64,
    pub eps_a: f64,
    pub eps_q: f64,
    pub gamma: f64,
    pub eps_v_stage: f64,
    pub eps_a_stage: f64,
    pub eps_q_stage: f64,
    pub gamma_stage: f64,
    pub cycle: Option<f64>,
    pub coord_cr: f64,
    pub coord_star: f64,
    pub coord_mech: Option<f64>,
    pub coord_mech_thornton: Option<f64>,
    pub sliding_fraction: f64,
    pub coord_iso: f64,
    pub n_rattlers: u64,
    pub nonrattler_fraction: f64,
    pub e_kin: f64,
    pub e_pot: f64,
    pub energy_ratio: Option<f64>,
    pub percolation: Vec<Percolation>,
    pub w2_micro: Option<f64>,
    pub w2_micro_norm: Option<f64>,
    pub w2_macro: Option<f64>,
    /// `w2_macro / (V |δσ| |δε|)`, normalised as `w2_micro_norm` (Nicot–Darve).
    pub w2_macro_norm: Option<f64>,
    pub inertial_number: Option<f64>,
    pub unbalanced_force: Option<f64>,
    pub order_q6: Option<f64>,
    /// Largest overlap `δ / min(r_i, r_j)` of the record's contacts (null with no contacts;
    /// an extension column, see `docs/engine.md`, "Stability guard").
    #[serde(default)]
    pub overlap_max: Option<f64>,
}
