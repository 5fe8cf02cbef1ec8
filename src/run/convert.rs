//! Program settings as the engine's: cell controls, damping, material changes, size
//! distributions.
//!
//! Owns: the conversion (the values are SI on both sides). May not touch: the engine's state
//! beyond the material change it applies.

use super::{err, RunError};
use crate::engine::{self, sample, Engine, EngineError};
use crate::program::{self, AxisControl, MaterialChange};

/// The engine's control for a program stage; `p0_pa` is the mean stress at the stage start
/// (the target of `mean p held`).
pub(super) fn engine_control(
    c: &program::CellControl,
    p0_pa: f64,
) -> Result<engine::CellControl, RunError> {
    let axis = |a: &AxisControl| match *a {
        AxisControl::Fixed => engine::AxisControl::StrainRate { rate_per_s: 0.0 },
        AxisControl::StrainRate { rate_per_s } => engine::AxisControl::StrainRate { rate_per_s },
        AxisControl::Velocity { velocity_m_per_s } => {
            engine::AxisControl::BoundaryVelocity { velocity_m_per_s }
        }
        AxisControl::StressServo {
            target_pa,
            max_rate_per_s,
        } => engine::AxisControl::Stress {
            target_pa,
            max_rate_per_s,
        },
        AxisControl::HoldMeanStress { max_rate_per_s } => engine::AxisControl::Stress {
            target_pa: p0_pa,
            max_rate_per_s,
        },
        AxisControl::ConstantVolume => engine::AxisControl::ConstantVolume,
        AxisControl::CyclicDeviator {
            amplitude_pa,
            omega_rad_per_s,
            max_rate_per_s,
            ..
        } => engine::AxisControl::CyclicDeviatoric {
            amplitude_pa,
            angular_frequency_rad_per_s: omega_rad_per_s,
            max_rate_per_s,
        },
    };
    let control = engine::CellControl {
        axes: [axis(&c.axes[0]), axis(&c.axes[1]), axis(&c.axes[2])],
        shear_rate_xz_per_s: c.shear_xz_rate_per_s,
    };
    control.validate().map_err(engine_err)?;
    Ok(control)
}

/// The stress servos' gain g of a program stage: its cyclic servo's, or the engine's default.
pub(super) fn servo_gain(c: &program::CellControl) -> f64 {
    c.axes
        .iter()
        .find_map(|a| match *a {
            AxisControl::CyclicDeviator { gain, .. } => Some(gain),
            _ => None,
        })
        .unwrap_or(engine::params::DEFAULT_SERVO_GAIN)
}

/// The engine's contact law for a program's material.
pub(super) fn engine_material(m: &program::MaterialSpec) -> engine::Material {
    engine::Material {
        kn_n_per_m: m.kn_n_per_m,
        ks_n_per_m: m.ks_n_per_m,
        friction: m.friction,
    }
}

/// The engine's integration settings for a program's material: time step, density scaling,
/// damping.
pub(super) fn engine_params(m: &program::MaterialSpec) -> engine::EngineParams {
    engine::EngineParams {
        time_step: match m.timestep {
            program::Timestep::Auto { fraction } => engine::TimeStep::Auto(fraction),
            program::Timestep::Fixed { seconds } => engine::TimeStep::Fixed(seconds),
        },
        density_scale: m.density_scale,
        damping: engine_damping(&m.damping),
        ..engine::EngineParams::default()
    }
}

/// The engine's damping for a program's.
pub(super) fn engine_damping(d: &program::Damping) -> engine::Damping {
    engine::Damping {
        local_alpha: d.local,
        contact_viscous_ratio: d.viscous,
        background_drag: d.background,
    }
}

/// Applies a `set` stage's material change to the engine.
pub(super) fn apply_change(e: &mut Engine, change: &MaterialChange) -> Result<(), RunError> {
    match *change {
        MaterialChange::Friction { value } => e.set_friction(value),
        MaterialChange::Kn { n_per_m } => e.set_stiffness(n_per_m, e.material().ks_n_per_m),
        MaterialChange::Ks { n_per_m } => e.set_stiffness(e.material().kn_n_per_m, n_per_m),
        MaterialChange::Damping { damping } => e.set_damping(engine_damping(&damping)),
    }
    .map_err(engine_err)
}

/// The engine's size distribution for a program's.
pub(super) fn engine_psd(p: &program::Psd) -> sample::psd::Psd {
    use sample::psd::Psd as E;
    match p {
        program::Psd::Mono { d_m } => E::Mono { d_m: *d_m },
        program::Psd::Uniform { dmin_m, dmax_m } => E::Uniform {
            dmin_m: *dmin_m,
            dmax_m: *dmax_m,
        },
        program::Psd::Bidisperse {
            d_small_m,
            d_large_m,
            number_fraction_small,
        } => E::Bidisperse {
            d_small_m: *d_small_m,
            d_large_m: *d_large_m,
            number_fraction_small: *number_fraction_small,
        },
        program::Psd::Lognormal { median_m, sigma } => E::Lognormal {
            median_m: *median_m,
            sigma: *sigma,
        },
        program::Psd::Table { rows, .. } => E::Table {
            rows: rows
                .iter()
                .map(|r| (r.diameter_m, r.percent_passing))
                .collect(),
        },
    }
}

/// An engine error as a run's.
pub(super) fn engine_err(e: EngineError) -> RunError {
    err(e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use engine::AxisControl as E;

    /// A program control with `zz` as given and both laterals `lateral`.
    fn control(lateral: AxisControl, zz: AxisControl) -> program::CellControl {
        program::CellControl {
            axes: [lateral, lateral, zz],
            shear_xz_rate_per_s: 0.0,
        }
    }

    /// The engine's zz control for a program's, laterals fixed, at a stage-start p0 of 25 kPa.
    fn zz(a: AxisControl) -> E {
        engine_control(&control(AxisControl::Fixed, a), 2.5e4)
            .unwrap()
            .axes[2]
    }

    #[test]
    fn each_axis_control_maps_to_its_engine_control_in_si() {
        assert_eq!(zz(AxisControl::Fixed), E::StrainRate { rate_per_s: 0.0 });
        let rate = AxisControl::StrainRate { rate_per_s: 1e-3 };
        assert_eq!(zz(rate), E::StrainRate { rate_per_s: 1e-3 });
        let velocity = AxisControl::Velocity {
            velocity_m_per_s: 0.01,
        };
        let boundary = E::BoundaryVelocity {
            velocity_m_per_s: 0.01,
        };
        assert_eq!(zz(velocity), boundary);
        let servo = AxisControl::StressServo {
            target_pa: 1e5,
            max_rate_per_s: 0.1,
        };
        let stress = E::Stress {
            target_pa: 1e5,
            max_rate_per_s: 0.1,
        };
        assert_eq!(zz(servo), stress);
        // `mean p held` servos on the mean stress at the stage start.
        let held = AxisControl::HoldMeanStress {
            max_rate_per_s: 0.2,
        };
        let p0 = E::Stress {
            target_pa: 2.5e4,
            max_rate_per_s: 0.2,
        };
        assert_eq!(zz(held), p0);
    }

    #[test]
    fn a_cyclic_deviator_gets_the_rate_cap_and_constant_volume_laterals() {
        let cyclic = AxisControl::CyclicDeviator {
            amplitude_pa: 1e4,
            omega_rad_per_s: 6.0,
            gain: 0.1,
            max_rate_per_s: 0.3,
        };
        let c = engine_control(&control(AxisControl::ConstantVolume, cyclic), 0.0).unwrap();
        assert_eq!(c.axes[0], E::ConstantVolume);
        assert_eq!(c.axes[1], E::ConstantVolume);
        let deviatoric = E::CyclicDeviatoric {
            amplitude_pa: 1e4,
            angular_frequency_rad_per_s: 6.0,
            max_rate_per_s: 0.3,
        };
        assert_eq!(c.axes[2], deviatoric);
        // The cyclic stage's own gain; any other stage the engine's default.
        assert_eq!(
            servo_gain(&control(AxisControl::ConstantVolume, cyclic)),
            0.1
        );
        let held = control(AxisControl::ConstantVolume, AxisControl::ConstantVolume);
        assert_eq!(servo_gain(&held), engine::params::DEFAULT_SERVO_GAIN);
    }

    #[test]
    fn the_shear_rate_passes_and_an_invalid_control_is_refused() {
        let mut c = program::CellControl::fixed();
        c.shear_xz_rate_per_s = 0.5;
        let e = engine_control(&c, 0.0).unwrap();
        assert_eq!(e.shear_rate_xz_per_s, 0.5);
        // Nothing drives a cell of three constant-volume axes.
        let all_cv = control(AxisControl::ConstantVolume, AxisControl::ConstantVolume);
        assert!(engine_control(&all_cv, 0.0).is_err());
    }

    #[test]
    fn damping_and_size_distributions_keep_their_values() {
        let d = program::Damping {
            local: 0.7,
            viscous: 0.1,
            background: 0.01,
        };
        let e = engine_damping(&d);
        assert_eq!(
            (e.local_alpha, e.contact_viscous_ratio, e.background_drag),
            (0.7, 0.1, 0.01)
        );
        use sample::psd::Psd as P;
        let mono = program::Psd::Mono { d_m: 1e-3 };
        assert_eq!(engine_psd(&mono), P::Mono { d_m: 1e-3 });
        let bi = program::Psd::Bidisperse {
            d_small_m: 1e-3,
            d_large_m: 1.4e-3,
            number_fraction_small: 0.5,
        };
        let expected = P::Bidisperse {
            d_small_m: 1e-3,
            d_large_m: 1.4e-3,
            number_fraction_small: 0.5,
        };
        assert_eq!(engine_psd(&bi), expected);
        let row = |d: f64, pct: f64| program::PsdRow {
            diameter_m: d,
            percent_passing: pct,
        };
        let table = program::Psd::Table {
            path: "sizes.csv".into(),
            rows: vec![row(1e-3, 10.0), row(2e-3, 100.0)],
        };
        let rows = vec![(1e-3, 10.0), (2e-3, 100.0)];
        assert_eq!(engine_psd(&table), P::Table { rows });
    }
}
