//! Run parameters of the engine: time step, density scaling, damping, neighbour skin, servo
//! gain. Resolved and validated once in [`super::Engine::new`].

use super::damping::Damping;
use super::error::EngineError;
use serde::{Deserialize, Serialize};

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeStep {
    /// `Δt = f · sqrt(m_min / k_n)` with m after density scaling (`auto f` in the language).
    Auto(f64),
    /// A fixed time step (s).
    Fixed(f64),
}

/// Engine parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EngineParams {
    /// Time step rule.
    pub time_step: TimeStep,
    /// Density (mass) scaling factor s: every mass is multiplied by s (1 = none).
    pub density_scale: f64,
    /// Damping forms, combinable.
    pub damping: Damping,
    /// Verlet skin as a fraction of the smallest diameter, in (0, 0.5].
    pub skin_fraction: f64,
    /// Dimensionless stress-servo gain g (see [`super::servo::stress`]).
    pub servo_gain: f64,
}

/// The stress servos' gain g unless a stage sets its own (see [`super::servo::stress`]).
pub const DEFAULT_SERVO_GAIN: f64 = 0.02;

impl Default for EngineParams {
    fn default() -> Self {
        EngineParams {
            time_step: TimeStep::Auto(0.1),
            density_scale: 1.0,
            damping: Damping::default(),
            skin_fraction: 0.3,
            servo_gain: DEFAULT_SERVO_GAIN,
        }
    }
}

/// Largest allowed `Δt / sqrt(m_min / k_n)`: above it the fastest contact oscillation is
/// resolved by fewer than ~4π steps per period and the integration is unreliable.
pub const MAX_TIME_STEP_FRACTION: f64 = 0.5;

impl EngineParams {
    /// Checks the parameters; returns the resolved time step (s) given `m_min` and `k_n`.
    pub fn resolve_time_step(&self, m_min_kg: f64, kn_n_per_m: f64) -> Result<f64, EngineError> {
        let t_c = (m_min_kg / kn_n_per_m).sqrt();
        let dt = match self.time_step {
            TimeStep::Auto(f) => {
                if !(f.is_finite() && f > 0.0) {
                    return Err(EngineError::InvalidInput(format!(
                        "time step fraction must be positive, got {f}"
                    )));
                }
                f * t_c
            }
            TimeStep::Fixed(dt) => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(EngineError::InvalidInput(format!(
                        "time step must be positive, got {dt} s"
                    )));
                }
                dt
            }
        };
        // NOTE: a stiffness or mass out of range (kn = 1e-320 N/m) makes t_c infinite or NaN,
        // which every comparison below would pass.
        if !(t_c.is_finite() && t_c > 0.0) {
            return Err(EngineError::InvalidInput(format!(
                "kn = {kn_n_per_m:e} N/m with the lightest sphere ({m_min_kg:.3e} kg) gives no \
                 usable time step (sqrt(m_min/kn) = {t_c:e} s); a contact stiffness is \
                 typically 1e4 to 1e9 N/m"
            )));
        }
        if dt > MAX_TIME_STEP_FRACTION * t_c {
            return Err(EngineError::Unstable {
                cause: format!(
                    "time step {dt:.4e} s exceeds {MAX_TIME_STEP_FRACTION} sqrt(m_min/kn) = {:.4e} s",
                    MAX_TIME_STEP_FRACTION * t_c
                ),
                fix: "use `auto` with a fraction <= 0.2, a softer kn, or density scaling".into(),
            });
        }
        Ok(dt)
    }

    /// Checks everything except the time step.
    pub fn validate(&self) -> Result<(), EngineError> {
        if !(self.density_scale.is_finite() && self.density_scale > 0.0) {
            return Err(EngineError::InvalidInput(format!(
                "density scaling factor must be positive, got {}",
                self.density_scale
            )));
        }
        if !(self.skin_fraction > 0.0 && self.skin_fraction <= 0.5) {
            return Err(EngineError::InvalidInput(format!(
                "neighbour skin must be in (0, 0.5] smallest diameters, got {}",
                self.skin_fraction
            )));
        }
        if !(self.servo_gain > 0.0 && self.servo_gain <= 1.0) {
            return Err(EngineError::InvalidInput(format!(
                "servo gain must be in (0, 1], got {}",
                self.servo_gain
            )));
        }
        self.damping.validate()
    }
}
