//! Contact material: the linear spring stiffnesses and the Coulomb friction coefficient.
//!
//! Owns: the numbers of the contact law and their validation. May not touch: particle state.

use super::error::EngineError;
use serde::{Deserialize, Serialize};

/// Contact material shared by all particles (paper §2: linear elastic–frictional contacts).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Normal contact stiffness k_n (N/m).
    pub kn_n_per_m: f64,
    /// Tangential contact stiffness k_s (N/m).
    pub ks_n_per_m: f64,
    /// Coulomb friction coefficient μ (dimensionless, ≥ 0).
    pub friction: f64,
}

impl Material {
    /// Checks that the stiffnesses are positive (k_s may be zero) and μ is finite and ≥ 0.
    pub fn validate(&self) -> Result<(), EngineError> {
        if !(self.kn_n_per_m.is_finite() && self.kn_n_per_m > 0.0) {
            return Err(EngineError::InvalidInput(format!(
                "normal stiffness kn must be positive and finite, got {}",
                self.kn_n_per_m
            )));
        }
        if !(self.ks_n_per_m.is_finite() && self.ks_n_per_m >= 0.0) {
            return Err(EngineError::InvalidInput(format!(
                "tangential stiffness ks must be >= 0 and finite, got {}",
                self.ks_n_per_m
            )));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(EngineError::InvalidInput(format!(
                "friction coefficient must be >= 0 and finite, got {}",
                self.friction
            )));
        }
        Ok(())
    }
}
