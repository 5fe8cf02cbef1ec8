//! Servos: each step they turn the [`super::control::CellControl`] into the diagonal
//! deformation factors `f_a = 1 + Δt L_aa` and the shear rate `L_xz`.
//!
//! Owns: the servo state (the start time of the control, for cyclic targets). May not touch:
//! particles or contacts (they read the stress and the stiffness estimate only).

pub mod strain;
pub mod stress;

use super::control::{AxisControl, CellControl};
use crate::math::Matrix;

/// What the servos need to know about the current state.
#[derive(Clone, Copy, Debug)]
pub struct ServoInputs {
    /// Contact stress σ (Pa), compression positive, symmetric.
    pub stress_pa: Matrix,
    /// Stiffness estimate K (Pa), see [`stress::stiffness_pa`].
    pub stiffness_pa: f64,
    /// Cell matrix H (m).
    pub h: Matrix,
    /// Time step (s).
    pub dt_s: f64,
    /// Time since the control started (s).
    pub control_time_s: f64,
    /// Dimensionless gain g.
    pub gain: f64,
}

/// The servos' result for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deformation {
    /// Diagonal factors `f_a = 1 − Δt ε̇_a`.
    pub factors: [f64; 3],
    /// Shear rate `L_xz` (1/s).
    pub l_xz_per_s: f64,
    /// The deviator target of a cyclic control at this step (Pa), if any.
    pub q_target_pa: Option<f64>,
}

/// Resolves a control into one step's deformation.
pub fn deformation(control: &CellControl, inp: &ServoInputs) -> Deformation {
    let mut factors = [1.0; 3];
    let mut q_target_pa = None;
    for (a, c) in control.axes.iter().enumerate() {
        let rate = match *c {
            AxisControl::StrainRate { rate_per_s } => rate_per_s,
            AxisControl::BoundaryVelocity { velocity_m_per_s } => {
                strain::boundary_rate(velocity_m_per_s, inp.h[(a, a)])
            }
            AxisControl::Stress {
                target_pa,
                max_rate_per_s,
            } => stress::rate(
                target_pa - inp.stress_pa[(a, a)],
                inp.stiffness_pa,
                inp.gain,
                inp.dt_s,
                max_rate_per_s,
            ),
            AxisControl::ConstantVolume => continue,
            AxisControl::CyclicDeviatoric {
                amplitude_pa,
                angular_frequency_rad_per_s,
                max_rate_per_s,
            } => {
                let target =
                    amplitude_pa * (angular_frequency_rad_per_s * inp.control_time_s).sin();
                q_target_pa = Some(target);
                let s = &inp.stress_pa;
                let q = s[(2, 2)] - 0.5 * (s[(0, 0)] + s[(1, 1)]);
                stress::rate(
                    target - q,
                    inp.stiffness_pa,
                    inp.gain,
                    inp.dt_s,
                    max_rate_per_s,
                )
            }
        };
        factors[a] = strain::factor(rate, inp.dt_s);
    }
    strain::constant_volume(&control.axes, &mut factors);
    Deformation {
        factors,
        l_xz_per_s: control.shear_rate_xz_per_s,
        q_target_pa,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(stress: Matrix) -> ServoInputs {
        ServoInputs {
            stress_pa: stress,
            stiffness_pa: 1e6,
            h: Matrix::from_diagonal(&crate::math::Vector::new(2.0, 4.0, 5.0)),
            dt_s: 1e-3,
            control_time_s: 0.25,
            gain: 0.1,
        }
    }

    #[test]
    fn boundary_velocity_rate_is_v_over_length() {
        let c = CellControl::isotropic_boundary_velocity(0.01);
        let d = deformation(&c, &inputs(Matrix::zeros()));
        // ε̇ = v / H_aa: 0.005, 0.0025, 0.002 1/s; f = 1 − Δt ε̇.
        assert_eq!(d.factors, [1.0 - 5e-6, 1.0 - 2.5e-6, 1.0 - 2e-6]);
    }

    #[test]
    fn cyclic_target_is_q_sin_omega_t_and_volume_is_kept() {
        let c = CellControl::cyclic_deviatoric(100.0, std::f64::consts::PI * 2.0, 1.0);
        let d = deformation(&c, &inputs(Matrix::zeros()));
        // ω t = π/2: target Q; error 100 Pa on K = 1e6: ε̇ = 0.1 · 1e-4 / 1e-3 = 0.01 1/s.
        assert!((d.q_target_pa.unwrap() - 100.0).abs() < 1e-12);
        assert!((d.factors[2] - (1.0 - 1e-5)).abs() < 1e-16);
        assert!((d.factors.iter().product::<f64>() - 1.0).abs() < 1e-15);
    }
}
