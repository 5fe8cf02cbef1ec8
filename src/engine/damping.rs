//! Damping forms, combinable (paper §2; Cundall & Strack 1979 for the local form).
//!
//! - Local non-viscous (Cundall): each component of the force and torque on a particle is
//!   reduced by `α |F_a| sign(v'_a)` (and `α |T_a| sign(ω_a)`).
//! - Viscous contact damping: a normal dashpot `c = 2 ζ sqrt(m_eff k_n)` on each contact, ζ the
//!   fraction of critical damping; restitution `e = exp(−π ζ / sqrt(1 − ζ²))`.
//! - Background drag on the fluctuating velocity: `F −= β sqrt(k_n/m) m v'` and
//!   `T −= β sqrt(k_n/m) I ω`, β a fraction of `sqrt(k_n/m)`.
//!
//! Local and contact damping act only through contacts; the drag acts on every particle.
//!
//! Owns: the damping coefficients and the per-particle forms. May not touch: contact history.

use super::error::EngineError;
use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// Damping coefficients (all dimensionless, 0 = off).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Damping {
    /// Cundall local damping coefficient α in [0, 1).
    pub local_alpha: f64,
    /// Viscous normal contact damping ζ as a fraction of critical, in [0, 1).
    pub contact_viscous_ratio: f64,
    /// Background drag β on v' and ω, as a fraction of `sqrt(k_n/m)`.
    pub background_drag: f64,
}

impl Damping {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EngineError> {
        if !(0.0..1.0).contains(&self.local_alpha) {
            return Err(EngineError::InvalidInput(format!(
                "local damping alpha must be in [0, 1), got {}",
                self.local_alpha
            )));
        }
        if !(0.0..1.0).contains(&self.contact_viscous_ratio) {
            return Err(EngineError::InvalidInput(format!(
                "viscous contact damping ratio must be in [0, 1), got {}",
                self.contact_viscous_ratio
            )));
        }
        if !(self.background_drag.is_finite() && self.background_drag >= 0.0) {
            return Err(EngineError::InvalidInput(format!(
                "background drag must be >= 0, got {}",
                self.background_drag
            )));
        }
        Ok(())
    }

    /// Normal dashpot coefficient `c = 2 ζ sqrt(m_eff k_n)` (N s/m).
    #[inline]
    pub fn contact_dashpot(&self, m_eff_kg: f64, kn_n_per_m: f64) -> f64 {
        2.0 * self.contact_viscous_ratio * (m_eff_kg * kn_n_per_m).sqrt()
    }
}

/// Cundall local damping of a force (or torque) `f` against the velocity `v`.
#[inline]
pub fn local(f: Vector, v: Vector, alpha: f64) -> Vector {
    if alpha == 0.0 {
        return f;
    }
    Vector::new(
        f.x - alpha * f.x.abs() * sign(v.x),
        f.y - alpha * f.y.abs() * sign(v.y),
        f.z - alpha * f.z.abs() * sign(v.z),
    )
}

/// 1, −1 or 0 (also for NaN), without a branch: the sign of a velocity component is as
/// likely one way as the other, so a branch on it is mispredicted half the time.
#[inline]
pub(super) fn sign(x: f64) -> f64 {
    let positive = if x > 0.0 { 1.0 } else { 0.0 };
    let negative = if x < 0.0 { 1.0 } else { 0.0 };
    positive - negative
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_damping_removes_alpha_of_the_force_along_the_motion() {
        let f = local(
            Vector::new(2.0, -4.0, 1.0),
            Vector::new(1.0, 1.0, 0.0),
            0.25,
        );
        // Along +v: 2 − 0.5; against: −4 − 1; no velocity: untouched.
        assert_eq!(f, Vector::new(1.5, -5.0, 1.0));
    }

    #[test]
    fn sign_is_one_minus_one_or_zero() {
        assert_eq!(sign(3.0), 1.0);
        assert_eq!(sign(f64::MIN_POSITIVE), 1.0);
        assert_eq!(sign(-2.0), -1.0);
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sign(f64::NAN), 0.0);
        // +0, not −0: a zero velocity leaves the force bit for bit as it was.
        assert_eq!(sign(0.0).to_bits(), 0.0f64.to_bits());
        let f = Vector::new(-0.0, 2.0, 1.0);
        assert_eq!(
            local(f, Vector::zeros(), 0.3).map(f64::to_bits),
            f.map(f64::to_bits)
        );
    }

    #[test]
    fn dashpot_is_twice_zeta_times_critical() {
        let d = Damping {
            contact_viscous_ratio: 0.1,
            ..Damping::default()
        };
        assert!((d.contact_dashpot(2.0, 8.0) - 0.8).abs() < 1e-15);
    }
}
