//! The time step of a run, checked where it is written: the critical step
//! `t_c = sqrt(m_min / k_n)` of a generated sample's lightest sphere (mass after density
//! scaling), the step `Δt` it gives, and the strain a rate-controlled stage applies per step.
//! The engine applies the same rule at its start and at every stiffness change; checking it
//! here lets `jam check` refuse what `jam run` would.
//!
//! Owns: the compile-time form of the engine's time-step rule. May not touch: the engine (it
//! reads the engine's bounds only).

use super::{AxisControl, MaterialSpec, Psd, SampleSpec, Stage, Timestep};

/// Largest `Δt / t_c` the engine accepts (the engine's bound, shared).
pub use crate::engine::params::MAX_TIME_STEP_FRACTION;

/// Largest strain a rate-controlled stage may apply to the cell in one step. Above it a pair
/// closes by more than a thousandth of its distance per step, an overlap of 1 % of r in a
/// handful of steps: the contacts are not resolved and the step is no time step of the
/// quasi-static rate (every quasi-static run is orders of magnitude below it).
pub const MAX_STRAIN_PER_STEP: f64 = 1e-3;

use crate::engine::sample::psd::LOGNORMAL_TRUNCATION_SIGMAS;

/// The smallest diameter a size distribution produces (m).
pub fn min_diameter_m(psd: &Psd) -> f64 {
    match psd {
        Psd::Mono { d_m } => *d_m,
        Psd::Uniform { dmin_m, .. } => *dmin_m,
        Psd::Bidisperse { d_small_m, .. } => *d_small_m,
        Psd::Lognormal { median_m, sigma } => {
            median_m * (-LOGNORMAL_TRUNCATION_SIGMAS * sigma).exp()
        }
        Psd::Table { rows, .. } => rows.first().map_or(f64::NAN, |r| r.diameter_m),
    }
}

/// The lightest sphere's mass (kg, after density scaling) of a generated sample; `None` for a
/// sample read from a file (its masses are known at run time only).
pub fn min_mass_kg(sample: &SampleSpec, m: &MaterialSpec) -> Option<f64> {
    let SampleSpec::Generate {
        psd,
        density_kg_per_m3,
        ..
    } = sample
    else {
        return None;
    };
    let d = min_diameter_m(psd);
    Some(m.density_scale * density_kg_per_m3 * std::f64::consts::PI / 6.0 * d * d * d)
}

/// The time step (s) of `timestep` for the critical step `t_c`.
pub fn time_step_s(timestep: Timestep, t_c_s: f64) -> f64 {
    match timestep {
        Timestep::Auto { fraction } => fraction * t_c_s,
        Timestep::Fixed { seconds } => seconds,
    }
}

/// The largest strain rate (1/s) a stage of the path imposes or allows (a servo's cap), with
/// the stage's index.
pub fn fastest_rate_per_s(stages: &[Stage]) -> Option<(usize, f64)> {
    let mut fastest: Option<(usize, f64)> = None;
    for (k, s) in stages.iter().enumerate() {
        let axes = s.control.axes.iter().filter_map(|a| match a {
            AxisControl::StrainRate { rate_per_s } => Some(rate_per_s.abs()),
            AxisControl::StressServo { max_rate_per_s, .. }
            | AxisControl::HoldMeanStress { max_rate_per_s }
            | AxisControl::CyclicDeviator { max_rate_per_s, .. } => Some(max_rate_per_s.abs()),
            _ => None,
        });
        for rate in axes.chain([s.control.shear_xz_rate_per_s.abs()]) {
            if fastest.is_none_or(|f| rate > f.1) {
                fastest = Some((k, rate));
            }
        }
    }
    fastest
}
