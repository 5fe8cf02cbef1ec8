//! Servos: each step they turn the [`super::control::CellControl`] into the diagonal
//! deformation factors `f_a = 1 + Δt L_aa` and the shear rate `L_xz`.
//!
//! Owns: the servo state (the start time of the control, for cyclic targets). May not touch:
//! particles or contacts (they read the stress and the stiffness estimate only).

pub mod strain;
pub mod stress;

use super::control::{AxisControl, CellControl};
use crate::math::Matrix;
use serde::{Deserialize, Serialize};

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
    /// Integral of each axis's stress error so far (Pa·steps).
    pub integral_pa_steps: [f64; 3],
    /// Integral time T_i of the servo (steps).
    pub integral_time_steps: f64,
}

/// The servos' result for one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Deformation {
    /// Diagonal factors `f_a = 1 − Δt ε̇_a`.
    pub factors: [f64; 3],
    /// Shear rate `L_xz` (1/s).
    pub l_xz_per_s: f64,
    /// The deviator target of a cyclic control at this step (Pa), if any.
    pub q_target_pa: Option<f64>,
}

/// [`deformation`] of a proportional–integral servo: each stress-controlled axis's rate is
/// `g (e + I/T_i) / (K Δt)`, capped; the integral I of the error grows by e each step unless
/// the rate is at its cap in the error's direction (no wind-up). Returns the new integrals.
pub fn deformation_pi(control: &CellControl, inp: &ServoInputs) -> (Deformation, [f64; 3]) {
    let mut integral = inp.integral_pa_steps;
    let mut errors = [None; 3];
    let s = &inp.stress_pa;
    let q = s[(2, 2)] - 0.5 * (s[(0, 0)] + s[(1, 1)]);
    for (a, c) in control.axes.iter().enumerate() {
        errors[a] = match *c {
            AxisControl::Stress {
                target_pa,
                max_rate_per_s,
            } => Some((target_pa - s[(a, a)], max_rate_per_s)),
            AxisControl::CyclicDeviatoric {
                amplitude_pa,
                angular_frequency_rad_per_s,
                max_rate_per_s,
            } => Some((
                amplitude_pa * (angular_frequency_rad_per_s * inp.control_time_s).sin() - q,
                max_rate_per_s,
            )),
            _ => None,
        };
    }
    let mut d = deformation(control, inp);
    for a in 0..3 {
        let Some((e, cap)) = errors[a] else { continue };
        let effective = e + integral[a] / inp.integral_time_steps;
        let rate = stress::rate(effective, inp.stiffness_pa, inp.gain, inp.dt_s, cap);
        let saturated = rate.abs() >= cap && rate.signum() == e.signum();
        if !saturated {
            integral[a] += e;
        }
        d.factors[a] = strain::factor(rate, inp.dt_s);
    }
    strain::constant_volume(&control.axes, &mut d.factors);
    (d, integral)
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
            integral_pa_steps: [0.0; 3],
            integral_time_steps: 1e9,
        }
    }

    #[test]
    fn a_persistent_error_drives_the_pi_servo_to_its_cap_without_wind_up() {
        // A sample that cannot carry its target: the stress stays 100 Pa short whatever the
        // strain. P alone: ε̇ = g e / (K Δt) = 0.1 · 100 / (1e6 · 1e-3) = 0.01 /s for ever.
        let c = CellControl::consolidation(1100.0, 0.5);
        let mut inp = inputs(Matrix::from_diagonal(&crate::math::Vector::new(
            1000.0, 1000.0, 1000.0,
        )));
        inp.integral_time_steps = 100.0;
        let rate = |d: &Deformation| (1.0 - d.factors[0]) / inp.dt_s;
        let (first, _) = deformation_pi(&c, &inp);
        assert!((rate(&first) - 0.01).abs() < 1e-12, "{}", rate(&first));
        let mut steps = 0;
        loop {
            let (d, integral) = deformation_pi(&c, &inp);
            if rate(&d) >= 0.5 - 1e-12 {
                // At the cap the integral holds still (no wind-up).
                let held = ServoInputs {
                    integral_pa_steps: integral,
                    ..inp
                };
                let (_, again) = deformation_pi(&c, &held);
                assert_eq!(again, integral);
                break;
            }
            inp.integral_pa_steps = integral;
            steps += 1;
            assert!(steps < 10_000, "never ran out");
        }
        // e (1 + n/T_i) reaches 50 e: n = 49 T_i = 4900 steps.
        assert!((4850..=4950).contains(&steps), "{steps}");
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
