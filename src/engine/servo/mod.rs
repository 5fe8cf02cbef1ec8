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
