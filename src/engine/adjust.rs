//! Changes a running state may need between stages (`set kn = …` in a path, a consumer's
//! material on a producer's save), and read-only access to the strain origin.

use super::params::{EngineParams, MAX_TIME_STEP_FRACTION};
use super::{Engine, EngineError, Material};
use crate::math::Matrix;

impl Engine {
    /// Changes the stress servos' dimensionless gain g (in (0, 1]) from the next step on: a
    /// stage's own servo gain. The servo's integral and the state are kept.
    pub fn set_servo_gain(&mut self, gain: f64) -> Result<(), EngineError> {
        let params = EngineParams {
            servo_gain: gain,
            ..self.params
        };
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// Changes the contact stiffnesses from the next step on. The time step stays as it was;
    /// a stiffer `kn` that makes it unsafe (`Δt > 0.5 sqrt(m_min/kn)`) is refused.
    pub fn set_stiffness(&mut self, kn_n_per_m: f64, ks_n_per_m: f64) -> Result<(), EngineError> {
        self.settle_before_change();
        let m = Material {
            kn_n_per_m,
            ks_n_per_m,
            ..self.material
        };
        m.validate()?;
        let m_min = self
            .particles
            .m
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let t_c = (m_min / kn_n_per_m).sqrt();
        if self.dt_s > MAX_TIME_STEP_FRACTION * t_c {
            return Err(EngineError::Unstable {
                cause: format!(
                    "kn = {kn_n_per_m:.4e} N/m makes the time step {:.4e} s larger than \
                     {MAX_TIME_STEP_FRACTION} sqrt(m_min/kn) = {:.4e} s",
                    self.dt_s,
                    MAX_TIME_STEP_FRACTION * t_c
                ),
                fix: "start the run with the stiffest kn it will use, or use density scaling"
                    .into(),
            });
        }
        self.material = m;
        // A new stiffness scales the elastic energy: the runaway window starts again.
        self.energy_window = super::stability::EnergyWindow::default();
        Ok(())
    }

    /// The cell matrix at the strain origin (the run start, or the last
    /// [`Engine::reset_strain_origin`]).
    pub fn cell_at_run_start(&self) -> &Matrix {
        &self.cell.h_run_start
    }
}
