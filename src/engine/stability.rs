//! Instability checks after each step: what tells a runaway from a real, dense state.
//!
//! A run is stopped when a position, velocity or force is NaN or infinite, when the energy
//! kinetic energy `E_k` grows by orders of magnitude within a short window, or when an overlap passes
//! a large fraction of a radius, beyond what the linear spring models. A large but steady
//! overlap is not a runaway: the stage warns once (the runner, [`LARGE_OVERLAP_RATIO`]) and
//! the series records `overlap_max`. A user limit (`material { max_overlap = … }`) makes the
//! overlap check strict. (A time step too large for the stiffness is refused up front, see
//! [`super::params::EngineParams::resolve_time_step`].)
//!
//! Owns: the thresholds, the energy window and the messages. May not touch: the state (read
//! only).

use super::error::EngineError;

/// Overlap `δ / min(r_i, r_j)` beyond which a contact is a runaway: at half a radius the
/// spheres' centres are closer than 1.5 radii, a geometry no contact law of small strains
/// describes, and no steady packing at a stress the engine is meant for reaches it (at
/// `p d / k_n = 1e-2`, a mean overlap near 1 % of r, the largest overlaps are a few times the
/// mean).
pub const RUNAWAY_OVERLAP_RATIO: f64 = 0.5;

/// Overlap above which a stage warns once that the stress is high for `k_n` (5 %: the
/// overlaps of the rigid-grain limit are well below it).
pub const LARGE_OVERLAP_RATIO: f64 = 0.05;

/// Steps between two energy checks (the window).
pub const ENERGY_WINDOW_STEPS: u64 = 100;

/// Growth of `E_k` over one window that marks a runaway. An integration that is
/// unstable multiplies the energy by a factor of order `(ω Δt)²` per step; a dissipative
/// packing driven at a quasi-static rate cannot gain a thousand times its energy in a hundred
/// steps (a few contact periods) once above [`energy_floor_j`].
pub const ENERGY_GROWTH_FACTOR: f64 = 1e3;

/// The energy below which growth is not judged: every particle pressed by a 1 % overlap of the
/// smallest radius, `N · ½ k_n (0.01 r_min)²` (J). A packing starting from rest gains energy
/// from zero, which is growth by any factor and no runaway.
pub fn energy_floor_j(n_particles: usize, kn_n_per_m: f64, r_min_m: f64) -> f64 {
    n_particles as f64 * 0.5 * kn_n_per_m * (0.01 * r_min_m).powi(2)
}

/// The overlap check of a run: the engine's runaway bound, or a stricter user limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlapLimit {
    /// Largest allowed `δ / min(r_i, r_j)`.
    pub ratio: f64,
    /// The user set it (`max_overlap`): the message names it.
    pub user: bool,
}

impl Default for OverlapLimit {
    fn default() -> Self {
        OverlapLimit {
            ratio: RUNAWAY_OVERLAP_RATIO,
            user: false,
        }
    }
}

/// The energy at the start of the current window.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyWindow {
    start_step: u64,
    start_energy_j: Option<f64>,
}

impl EnergyWindow {
    /// Whether `step` ends a window (the caller then forms the energy and calls
    /// [`EnergyWindow::check`]).
    pub fn due(&self, step: u64) -> bool {
        step.is_multiple_of(ENERGY_WINDOW_STEPS)
    }

    /// Compares `energy_j` at `step` with the window's start and starts a new window.
    pub fn check(&mut self, energy_j: f64, floor_j: f64, step: u64) -> Result<(), EngineError> {
        let start = self.start_energy_j.replace(energy_j);
        let start_step = std::mem::replace(&mut self.start_step, step);
        let Some(e0) = start else {
            return Ok(());
        };
        if energy_j.is_finite() && energy_j <= ENERGY_GROWTH_FACTOR * e0.max(floor_j) {
            return Ok(());
        }
        Err(EngineError::Unstable {
            cause: format!(
                "runaway energy: the kinetic energy grew from {e0:.3e} J at step {start_step} to \
                 {energy_j:.3e} J at step {step}"
            ),
            fix: "reduce the time step (auto 0.1 or less) or the strain rate".into(),
        })
    }
}

/// Checks the state; `finite` says whether every position, velocity and force of the step is
/// finite (the integrator's passes report it), `max_overlap_ratio` is the largest
/// `δ / min(r_i, r_j)` of the step.
pub fn check(
    finite: bool,
    max_overlap_ratio: f64,
    limit: OverlapLimit,
    step: u64,
) -> Result<(), EngineError> {
    if !finite {
        return Err(EngineError::Unstable {
            cause: format!("a position, velocity or force is NaN or infinite at step {step}"),
            fix: "reduce the time step (auto 0.1 or less) or the strain rate".into(),
        });
    }
    if max_overlap_ratio <= limit.ratio {
        return Ok(());
    }
    let pct = 100.0 * max_overlap_ratio;
    let limit_pct = 100.0 * limit.ratio;
    Err(if limit.user {
        EngineError::Unstable {
            cause: format!(
                "overlap {pct:.2} % of the smaller radius at step {step} exceeds the \
                 material's max_overlap = {limit_pct} %"
            ),
            fix: "stiffen kn, lower the stress target, or raise max_overlap".into(),
        }
    } else {
        EngineError::Unstable {
            cause: format!(
                "runaway overlap: {pct:.2} % of the smaller radius at step {step}, beyond \
                 {limit_pct} %, where no contact law holds"
            ),
            fix: "reduce the time step or the strain rate; if the stress is meant to be this \
                  high, stiffen kn"
                .into(),
        }
    })
}

/// Refuses an input state (a packing read or handed in) with two particles overlapping beyond
/// [`RUNAWAY_OVERLAP_RATIO`] of the smaller radius, or coincident: an error of the input,
/// naming both particles, before any step could report it as an instability.
pub fn check_input(packing: &super::sample::Packing) -> Result<(), EngineError> {
    let Some((i, j, ratio)) = super::sample::overlap::deepest_overlap(packing) else {
        return Ok(());
    };
    if ratio <= RUNAWAY_OVERLAP_RATIO {
        return Ok(());
    }
    Err(EngineError::InvalidInput(format!(
        "particles {i} and {j} of the input state overlap by {:.1} % of the smaller radius \
         (200 % and more: the same centre), beyond the {} % any contact law models; move them \
         apart or remove one",
        100.0 * ratio,
        100.0 * RUNAWAY_OVERLAP_RATIO
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_below_the_runaway_bound_passes_and_beyond_it_stops() {
        let l = OverlapLimit::default();
        assert!(check(true, 0.2, l, 1).is_ok());
        let e = check(true, 0.6, l, 7).unwrap_err().to_string();
        assert!(
            e.contains("runaway overlap: 60.00 %") && e.contains("step 7"),
            "{e}"
        );
        let strict = OverlapLimit {
            ratio: 0.1,
            user: true,
        };
        let e = check(true, 0.12, strict, 3).unwrap_err().to_string();
        assert!(e.contains("max_overlap = 10 %"), "{e}");
        assert!(check(false, 0.0, l, 1)
            .unwrap_err()
            .to_string()
            .contains("NaN"));
    }

    #[test]
    fn an_input_state_with_coincident_particles_is_refused_naming_both() {
        use crate::engine::sample::Packing;
        use crate::engine::{Engine, EngineParams, Material};
        use crate::math::{Matrix, Vector};
        let c = Vector::new(0.005, 0.005, 0.005);
        let packing = |second: Vector| Packing {
            cell: Matrix::identity() * 0.01,
            positions: vec![Vector::new(0.002, 0.002, 0.002), c, second],
            radii: vec![0.0005; 3],
            density_kg_per_m3: vec![2650.0; 3],
            velocities: None,
        };
        let m = Material {
            kn_n_per_m: 1e5,
            ks_n_per_m: 1e5,
            friction: 0.0,
        };
        let e = Engine::new(&packing(c), m, EngineParams::default()).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("particles 1 and 2") && msg.contains("200.0 %"),
            "{msg}"
        );
        // 0.9 mm apart: a 20 % overlap, dense but possible.
        let apart = c + Vector::new(0.0009, 0.0, 0.0);
        assert!(Engine::new(&packing(apart), m, EngineParams::default()).is_ok());
    }

    #[test]
    fn energy_window_judges_growth_above_the_floor_only() {
        let mut w = EnergyWindow::default();
        // From rest: growth from zero up to the floor's thousandfold is not judged.
        assert!(w.check(0.0, 1.0, 0).is_ok());
        assert!(w.check(999.0, 1.0, 100).is_ok());
        // Thousandfold of the window's start: steady growth is fine, 1001x is not.
        assert!(w.check(9.0e5, 1.0, 200).is_ok());
        let e = w.check(9.1e8, 1.0, 300).unwrap_err().to_string();
        assert!(
            e.contains("runaway energy") && e.contains("step 200"),
            "{e}"
        );
        assert!(w.check(f64::NAN, 1.0, 400).is_err());
    }
}
