//! Typed controller programs: what the engine runner consumes, every value in SI units, every
//! default resolved, the sweep expanded into runs.
//!
//! Owns: the [`Program`] types (serde-serialisable) and the compiler from the syntax tree
//! ([`compile`](mod@compile)). May not touch: the engine (a program says what to do, never how).

// A diagnostic is a value the user reads; it is returned rarely, so its size does not matter.
#![allow(clippy::result_large_err)]

pub mod compile;
pub mod dump;
pub mod stage;
pub mod sweep;
pub mod time_step;

pub use compile::{compile, compile_file, compile_file_with_overrides, compile_with_overrides};
pub use dump::{DumpField, DumpRule};
pub use stage::*;
pub use sweep::{swept_values, Overrides, SweptValue};

use serde::{Deserialize, Serialize};

/// One compiled experiment: a `.jam` file with its sweep expanded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Program {
    /// The `experiment "…"` name.
    pub experiment: String,
    /// The file as the user named it.
    pub source_file: String,
    /// BLAKE3 hash of the source text, 64 hex digits: outputs record it so that a result
    /// can be traced to the exact text that produced it.
    pub source_hash: String,
    /// The runs of the sweep (one run, id `base`, when nothing is swept).
    pub runs: Vec<Run>,
}

/// One run: one point of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Stable id made of the swept values in written order, e.g. `friction=0.25,seed=3`
    /// (values as written, spaces removed); `base` when nothing is swept.
    pub id: String,
    /// The sample the path starts from.
    pub sample: SampleSpec,
    /// The contact material at the start of the path (`set` stages change it later).
    pub material: MaterialSpec,
    /// The path, one stage per statement, in order.
    pub stages: Vec<Stage>,
    /// When to write a record.
    pub record: RecordRule,
    /// When to write the particles' states (`dump every …`); none without a `dump`. Absent
    /// from a run's serialised form when none, so that runs without one keep their input hash.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dump: Option<DumpRule>,
    /// The transition detectors' settings.
    pub detect: DetectSpec,
    /// The run of another experiment whose saved state this run starts from.
    pub depends_on: Option<Dependency>,
}

/// `sample from "<file>.jam" save "<label>"`: the producing run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dependency {
    /// The producing `.jam` file, resolved relative to the consuming file.
    pub file: String,
    /// The label of its `save` statement.
    pub save_label: String,
    /// The producing run's id (the consumer runs once per producer run).
    pub run_id: String,
}

/// Where the sample comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SampleSpec {
    /// Generated: inserted without overlap at low solid fraction, brought to `phi0`.
    Generate {
        /// Number of spheres N.
        particles: u64,
        /// The size distribution.
        psd: Psd,
        /// Grain density ρ (kg/m³), before mass scaling.
        density_kg_per_m3: f64,
        /// Target initial solid fraction φ0.
        phi0: f64,
        /// Random seed of the generator.
        seed: u64,
    },
    /// The state another experiment's `save "label"` wrote (see [`Run::depends_on`]).
    FromSave {
        /// The producing `.jam` file, resolved relative to this one.
        file: String,
        /// The save label.
        label: String,
    },
    /// A LAMMPS data file (atom_style sphere), resolved relative to the `.jam` file.
    FromLammps {
        /// Path of the data file.
        path: String,
    },
}

/// A particle size distribution (diameters in m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Psd {
    /// All spheres of diameter `d_m`.
    Mono {
        /// Diameter (m).
        d_m: f64,
    },
    /// Diameters uniform in number in `[dmin_m, dmax_m]`.
    Uniform {
        /// Smallest diameter (m).
        dmin_m: f64,
        /// Largest diameter (m).
        dmax_m: f64,
    },
    /// Two sizes, `number_fraction_small` of the spheres (by number) small.
    Bidisperse {
        /// Small diameter (m).
        d_small_m: f64,
        /// Large diameter (m).
        d_large_m: f64,
        /// Number fraction of small spheres, in (0, 1).
        number_fraction_small: f64,
    },
    /// Log-normal in number: `ln d` normal with median `median_m` and standard deviation
    /// `sigma`.
    Lognormal {
        /// Median diameter (m).
        median_m: f64,
        /// Standard deviation of ln d.
        sigma: f64,
    },
    /// A grading curve: diameter against percent passing by mass (a sieve table).
    Table {
        /// The CSV file, resolved relative to the `.jam` file.
        path: String,
        /// Its rows, diameters increasing, percent passing non-decreasing from 0 to 100.
        rows: Vec<PsdRow>,
    },
}

/// One row of a grading table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PsdRow {
    /// Sieve size (m).
    pub diameter_m: f64,
    /// Percentage of the mass finer than `diameter_m`.
    pub percent_passing: f64,
}

/// The contact law's parameters and the integration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialSpec {
    /// Normal contact stiffness k_n (N/m).
    pub kn_n_per_m: f64,
    /// Tangential contact stiffness k_s (N/m); default k_s = k_n.
    pub ks_n_per_m: f64,
    /// Coulomb friction coefficient μ; default 0.
    pub friction: f64,
    /// Damping terms; default local 0.1 (the paper's value).
    pub damping: Damping,
    /// Time step; default `auto 0.2`.
    pub timestep: Timestep,
    /// Mass scaling factor s (≥ 1 speeds up quasi-static runs); default 1.
    pub density_scale: f64,
    /// Strict overlap guard: the largest `δ / min(r_i, r_j)` a step may reach; default none
    /// (the engine's runaway bound).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_overlap: Option<f64>,
}

/// Damping terms; each a fraction in [0, 1), terms combine.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Damping {
    /// Local (non-viscous, Cundall) damping coefficient.
    pub local: f64,
    /// Viscous contact damping, fraction of critical.
    pub viscous: f64,
    /// Background drag on the velocity fluctuation about the affine field, fraction of
    /// `sqrt(k_n/m)`.
    pub background: f64,
}

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Timestep {
    /// `fraction × sqrt(m_min / k_n)` (critical time step of the lightest particle).
    Auto {
        /// Fraction of the critical step, in (0, 1].
        fraction: f64,
    },
    /// A fixed step.
    Fixed {
        /// Step (s).
        seconds: f64,
    },
}

/// When to write a record (a row of the time series).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "every", rename_all = "snake_case")]
pub enum RecordRule {
    /// Every `n` integration steps.
    Steps {
        /// Interval in steps.
        n: u64,
    },
    /// Every change of solid fraction by `dphi`.
    Phi {
        /// Interval in φ.
        dphi: f64,
    },
    /// Every change of the stage's strain (its natural one: ε_v isotropic, ε_a triaxial, γ
    /// shear) by `dstrain` (a fraction: `0.01 %` is 1e-4).
    Strain {
        /// Interval in strain.
        dstrain: f64,
    },
    /// Every `dcycles` load cycles (cyclic stages).
    Cycles {
        /// Interval in cycles.
        dcycles: f64,
    },
    /// Every `dt_s` seconds of simulated time.
    Time {
        /// Interval (s).
        dt_s: f64,
    },
}

/// Settings of the transition detectors (criteria spec).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectSpec {
    /// Mean stress below which the sample counts as stress-free (Pa); default 1 kPa.
    pub p_tol_pa: f64,
    /// Deviatoric stress threshold of the shear detectors (Pa); default 1 kPa.
    pub q_tol_pa: f64,
    /// Extent of φ or strain (a fraction) a W2 sign must hold, `w2_hold`; default 1e-3.
    #[serde(default = "default_w2_hold")]
    pub w2_hold: f64,
    /// The same in cyclic stages, in cycles, `w2_hold_cycles`; default 0.05.
    #[serde(default = "default_w2_hold_cycles")]
    pub w2_hold_cycles: f64,
    /// Increments with `|δσ|` below this × the stage's median count neither way in the W2
    /// sign rule, `w2_noise`; default 0.1.
    #[serde(default = "default_w2_noise")]
    pub w2_noise: f64,
    /// Fraction of its stage maximum below which `|W2| / |Δε|²` counts as vanished (the
    /// `w2_*_vanish` detectors); default 1e-3.
    #[serde(default = "default_w2_vanish_frac")]
    pub w2_vanish_frac: f64,
    /// Records a crossing must hold for; default 3.
    pub persist: u32,
    /// The k values of the strong-force networks; default [1.0, 1.5, 2.2].
    pub percolation_k: Vec<f64>,
}

impl Default for DetectSpec {
    fn default() -> Self {
        DetectSpec {
            p_tol_pa: 1000.0,
            q_tol_pa: 1000.0,
            w2_hold: default_w2_hold(),
            w2_hold_cycles: default_w2_hold_cycles(),
            w2_noise: default_w2_noise(),
            w2_vanish_frac: default_w2_vanish_frac(),
            persist: 3,
            percolation_k: vec![1.0, 1.5, 2.2],
        }
    }
}

/// The default `w2_vanish` of [`DetectSpec`] (also what a `run.toml` written before the key
/// existed reads as).
fn default_w2_vanish_frac() -> f64 {
    1e-3
}

/// The default `w2_hold` of [`DetectSpec`].
fn default_w2_hold() -> f64 {
    crate::criteria::detect::second_order_work::DEFAULT_HOLD
}

/// The default `w2_hold_cycles` of [`DetectSpec`].
fn default_w2_hold_cycles() -> f64 {
    crate::criteria::detect::second_order_work::DEFAULT_HOLD_CYCLES
}

/// The default `w2_noise` of [`DetectSpec`].
fn default_w2_noise() -> f64 {
    crate::criteria::detect::second_order_work::DEFAULT_NOISE
}

/// BLAKE3 of `text`, as 64 lowercase hex digits (the content hash of the whole tool).
pub fn source_hash(text: &str) -> String {
    blake3::hash(text.as_bytes()).to_hex().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_hash_is_blake3() {
        // The BLAKE3 reference vector of the empty input (BLAKE3 specification, test vectors).
        assert_eq!(
            source_hash(""),
            "af1349b9f5f9a1a6a0404dea36dcc9499bcb25c9adc112b7cc9a93cae41f3262"
        );
        assert_ne!(source_hash("a"), source_hash("b"));
    }
}
