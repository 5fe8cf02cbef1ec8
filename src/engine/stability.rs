//! Instability checks after each step: non-finite positions, velocities or forces, and runaway
//! overlap. (A time step too large for the stiffness is refused up front, see
//! [`super::params::EngineParams::resolve_time_step`].)
//!
//! Owns: the thresholds and the messages. May not touch: the state (read only).

use super::error::EngineError;

/// Largest allowed overlap as a fraction of the smaller radius of the contact.
pub const MAX_OVERLAP_RATIO: f64 = 0.05;

/// Checks the state; `finite` says whether every position, velocity and force of the step is
/// finite (the integrator's passes report it), `max_overlap_ratio` is the largest
/// `δ / min(r_i, r_j)` of the step.
pub fn check(finite: bool, max_overlap_ratio: f64, step: u64) -> Result<(), EngineError> {
    if !finite {
        return Err(EngineError::Unstable {
            cause: format!("a position, velocity or force is NaN or infinite at step {step}"),
            fix: "reduce the time step (auto 0.1 or less) or the strain rate".into(),
        });
    }
    if max_overlap_ratio > MAX_OVERLAP_RATIO {
        return Err(EngineError::Unstable {
            cause: format!(
                "runaway overlap: {:.2} % of the smaller radius at step {step} (limit {} %)",
                100.0 * max_overlap_ratio,
                100.0 * MAX_OVERLAP_RATIO
            ),
            fix: "the stress is too high for kn: stiffen kn, lower the stress target or slow \
                  the compression rate"
                .into(),
        });
    }
    Ok(())
}
