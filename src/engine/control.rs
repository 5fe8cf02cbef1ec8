//! The per-component cell control: what each of the diagonal components xx, yy, zz and the
//! shear component xz does during a stage, resolved once and checked up front (like the styles
//! of LAMMPS `fix deform`).
//!
//! Sign convention: compression positive. A positive compressive strain rate `ε̇_a` shrinks the
//! cell: `L_aa = −ε̇_a`. Stresses are compression positive. The shear rate `γ̇` is `L_xz`
//! (`dx/dt = γ̇ z`).
//!
//! Owns: the description of a control and its validation. May not touch: the state (the
//! servos in [`super::servo`] turn a control into `L` each step).

use super::error::EngineError;
use serde::{Deserialize, Serialize};

/// What one diagonal component of the cell does.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum AxisControl {
    /// Compressive strain rate `ε̇_a` (1/s), compression positive.
    StrainRate {
        /// `ε̇_a` (1/s).
        rate_per_s: f64,
    },
    /// Boundary velocity v (m/s), compression positive: `ε̇_a = v / H_aa` recomputed each step.
    BoundaryVelocity {
        /// v (m/s).
        velocity_m_per_s: f64,
    },
    /// Stress servo on `σ_aa` (Pa) with a cap on the strain rate.
    Stress {
        /// Target `σ_aa` (Pa), compression positive.
        target_pa: f64,
        /// Cap on `|ε̇_a|` (1/s).
        max_rate_per_s: f64,
    },
    /// Rate computed from the other components so that V stays constant to round-off.
    ConstantVolume,
    /// Axial servo on the deviator `q = σ_zz − (σ_xx + σ_yy)/2` following `q(t) = Q sin(ω t)`,
    /// t from the start of the control; only on zz, with both laterals `ConstantVolume`.
    CyclicDeviatoric {
        /// Amplitude Q (Pa).
        amplitude_pa: f64,
        /// Angular frequency ω (rad/s).
        angular_frequency_rad_per_s: f64,
        /// Cap on `|ε̇_zz|` (1/s).
        max_rate_per_s: f64,
    },
}

/// The control of the whole cell for a stage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellControl {
    /// Controls of xx, yy, zz.
    pub axes: [AxisControl; 3],
    /// Shear rate `γ̇ = L_xz` (1/s).
    pub shear_rate_xz_per_s: f64,
}

impl Default for CellControl {
    fn default() -> Self {
        CellControl::hold()
    }
}

impl CellControl {
    /// Whether the servo reads the stress (and the stiffness) each step: a stress servo or a
    /// cyclic deviator on some axis.
    pub fn reads_stress(&self) -> bool {
        self.axes.iter().any(|a| {
            matches!(
                a,
                AxisControl::Stress { .. } | AxisControl::CyclicDeviatoric { .. }
            )
        })
    }

    /// A fixed cell (relaxation).
    pub fn hold() -> CellControl {
        CellControl::isotropic_strain_rate(0.0)
    }

    /// Isotropic compression (rate > 0) or decompression (rate < 0) at a strain rate.
    pub fn isotropic_strain_rate(rate_per_s: f64) -> CellControl {
        CellControl {
            axes: [AxisControl::StrainRate { rate_per_s }; 3],
            shear_rate_xz_per_s: 0.0,
        }
    }

    /// Isotropic compression at a boundary velocity (m/s, compression positive).
    pub fn isotropic_boundary_velocity(velocity_m_per_s: f64) -> CellControl {
        CellControl {
            axes: [AxisControl::BoundaryVelocity { velocity_m_per_s }; 3],
            shear_rate_xz_per_s: 0.0,
        }
    }

    /// Isotropic consolidation to the mean stress p (each σ_aa servoed on p).
    pub fn consolidation(p_pa: f64, max_rate_per_s: f64) -> CellControl {
        CellControl {
            axes: [AxisControl::Stress {
                target_pa: p_pa,
                max_rate_per_s,
            }; 3],
            shear_rate_xz_per_s: 0.0,
        }
    }

    /// Constant-volume (undrained) triaxial: axial strain rate on zz, laterals keep V.
    pub fn constant_volume_triaxial(axial_rate_per_s: f64) -> CellControl {
        CellControl {
            axes: [
                AxisControl::ConstantVolume,
                AxisControl::ConstantVolume,
                AxisControl::StrainRate {
                    rate_per_s: axial_rate_per_s,
                },
            ],
            shear_rate_xz_per_s: 0.0,
        }
    }

    /// Drained triaxial: axial strain rate on zz, laterals servoed on σ_lateral.
    pub fn drained_triaxial(
        axial_rate_per_s: f64,
        lateral_pa: f64,
        max_rate_per_s: f64,
    ) -> CellControl {
        let lat = AxisControl::Stress {
            target_pa: lateral_pa,
            max_rate_per_s,
        };
        CellControl {
            axes: [
                lat,
                lat,
                AxisControl::StrainRate {
                    rate_per_s: axial_rate_per_s,
                },
            ],
            shear_rate_xz_per_s: 0.0,
        }
    }

    /// Stress-controlled cyclic deviator `q(t) = Q sin(ω t)` at constant volume.
    pub fn cyclic_deviatoric(
        amplitude_pa: f64,
        angular_frequency_rad_per_s: f64,
        max_rate_per_s: f64,
    ) -> CellControl {
        CellControl {
            axes: [
                AxisControl::ConstantVolume,
                AxisControl::ConstantVolume,
                AxisControl::CyclicDeviatoric {
                    amplitude_pa,
                    angular_frequency_rad_per_s,
                    max_rate_per_s,
                },
            ],
            shear_rate_xz_per_s: 0.0,
        }
    }

    /// Simple shear xz at rate γ̇, diagonal fixed (volume constant).
    pub fn simple_shear(shear_rate_per_s: f64) -> CellControl {
        CellControl {
            shear_rate_xz_per_s: shear_rate_per_s,
            ..CellControl::hold()
        }
    }

    /// Rejects bad combinations and non-finite numbers.
    pub fn validate(&self) -> Result<(), EngineError> {
        let bad = |m: String| Err(EngineError::InvalidInput(m));
        let names = ["xx", "yy", "zz"];
        let n_cv = self
            .axes
            .iter()
            .filter(|a| matches!(a, AxisControl::ConstantVolume))
            .count();
        if n_cv == 3 {
            return bad("all three axes are constant-volume: at least one must be driven".into());
        }
        if !self.shear_rate_xz_per_s.is_finite() {
            return bad("shear rate must be finite".into());
        }
        for (a, c) in self.axes.iter().enumerate() {
            let ok = match *c {
                AxisControl::StrainRate { rate_per_s } => rate_per_s.is_finite(),
                AxisControl::BoundaryVelocity { velocity_m_per_s } => velocity_m_per_s.is_finite(),
                AxisControl::Stress {
                    target_pa,
                    max_rate_per_s,
                } => target_pa.is_finite() && max_rate_per_s.is_finite() && max_rate_per_s > 0.0,
                AxisControl::ConstantVolume => true,
                AxisControl::CyclicDeviatoric {
                    amplitude_pa,
                    angular_frequency_rad_per_s,
                    max_rate_per_s,
                } => {
                    if a != 2 || n_cv != 2 {
                        return bad(
                            "a cyclic deviatoric control must be on zz with both laterals \
                             constant-volume"
                                .into(),
                        );
                    }
                    amplitude_pa.is_finite()
                        && angular_frequency_rad_per_s.is_finite()
                        && max_rate_per_s.is_finite()
                        && max_rate_per_s > 0.0
                }
            };
            if !ok {
                return bad(format!(
                    "control of {} has a non-finite value or a non-positive rate cap: {c:?}",
                    names[a]
                ));
            }
        }
        Ok(())
    }
}
