//! One stage of a controller program: what each component of the cell does, when the stage
//! stops, and the bound that stops it if the condition never comes.
//!
//! Owns: [`Stage`] and its parts. Conventions: strain rates are true (logarithmic) rates in
//! 1/s, positive in compression; velocities in m/s, positive when the edge shortens; stresses
//! in Pa, positive in compression; angular frequencies in rad/s.

use serde::{Deserialize, Serialize};

/// The kind of a stage, one per path statement (the `stage_kind` column); the kinds that
/// record rows fix the stage's natural coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageKind {
    /// Isotropic compression at a constant rate.
    Compress,
    /// Isotropic expansion at a constant rate.
    Decompress,
    /// Cell held fixed while the sample dissipates.
    Relax,
    /// Velocity fluctuations and spins set to zero (an instant).
    Quench,
    /// Isotropic stress servo to a mean stress.
    Consolidate,
    /// Axial strain control, lateral constant volume or stress servo.
    Triaxial,
    /// Stress-controlled deviatoric cycles.
    Cyclic,
    /// Simple shear of the periodic cell.
    Shear,
    /// A material change (an instant).
    Set,
    /// Write the full state under a label (an instant).
    Save,
    /// FIRE energy minimisation at the fixed cell (no simulated time).
    Minimize,
    /// O'Hern et al.'s bisection to the frictionless φ_J (no simulated time).
    FindPhiJ,
}

impl StageKind {
    /// The name written in the `stage_kind` column and in summaries.
    pub fn name(self) -> &'static str {
        match self {
            StageKind::Compress => "compress",
            StageKind::Decompress => "decompress",
            StageKind::Relax => "relax",
            StageKind::Quench => "quench",
            StageKind::Consolidate => "consolidate",
            StageKind::Triaxial => "triaxial",
            StageKind::Cyclic => "cyclic",
            StageKind::Shear => "shear",
            StageKind::Set => "set",
            StageKind::Save => "save",
            StageKind::Minimize => "minimize",
            StageKind::FindPhiJ => "find_phi_j",
        }
    }

    /// The kinds that record rows (every kind but the instants), in the spec's order.
    pub const RECORDED: [StageKind; 7] = [
        StageKind::Compress,
        StageKind::Decompress,
        StageKind::Relax,
        StageKind::Consolidate,
        StageKind::Triaxial,
        StageKind::Cyclic,
        StageKind::Shear,
    ];

    /// Reads a `stage_kind` column value: one of the kinds that record rows.
    pub fn from_name(name: &str) -> Result<StageKind, String> {
        StageKind::RECORDED
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown stage kind `{name}` (expected one of: compress, decompress, relax, \
                     consolidate, triaxial, cyclic, shear)"
                )
            })
    }

    /// The column the detectors report positions in: `phi`, `eps_a_stage` (%), `cycle`,
    /// `gamma_stage` (`phi` for the instants, which record nothing).
    pub fn coordinate(self) -> &'static str {
        match self {
            StageKind::Triaxial => "eps_a_stage",
            StageKind::Cyclic => "cycle",
            StageKind::Shear => "gamma_stage",
            _ => "phi",
        }
    }

    /// A shearing stage (`q_peak`, `yield_stress` apply).
    pub fn is_shearing(self) -> bool {
        matches!(self, StageKind::Triaxial | StageKind::Shear)
    }

    /// An isotropic stage whose φ changes (`pressure_fit` applies).
    pub fn is_isotropic_path(self) -> bool {
        matches!(
            self,
            StageKind::Compress | StageKind::Decompress | StageKind::Consolidate
        )
    }

    /// Whether the stage takes no simulated time.
    pub fn is_instant(self) -> bool {
        matches!(
            self,
            StageKind::Quench
                | StageKind::Set
                | StageKind::Save
                | StageKind::Minimize
                | StageKind::FindPhiJ
        )
    }
}

impl std::fmt::Display for StageKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What one normal component of the cell (edge length L_i) does.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AxisControl {
    /// L_i held.
    Fixed,
    /// `L_i(t) = L_i0 exp(−rate t)`: true strain rate, positive in compression.
    StrainRate {
        /// Strain rate (1/s).
        rate_per_s: f64,
    },
    /// The edge shortens at a constant speed (negative: lengthens).
    Velocity {
        /// Edge velocity (m/s).
        velocity_m_per_s: f64,
    },
    /// A servo drives the normal stress σ_ii to `target_pa`, its strain rate capped at
    /// `max_rate_per_s`.
    StressServo {
        /// Target normal stress (Pa).
        target_pa: f64,
        /// Cap of the servo's strain rate (1/s).
        max_rate_per_s: f64,
    },
    /// The lateral servo of `mean p held`: drives σ_ii so that p stays at its value at the
    /// start of the stage.
    HoldMeanStress {
        /// Cap of the servo's strain rate (1/s).
        max_rate_per_s: f64,
    },
    /// This axis takes the strain rate that keeps the cell volume exactly constant, shared
    /// equally with the other `ConstantVolume` axes: `−(sum of the other rates)/n`.
    ConstantVolume,
    /// The axial servo of a cyclic stage: `q(t) = amplitude_pa sin(omega t)`, t from the start
    /// of the stage; the strain rate is servoed on the error q(t) − q (gain from the contact
    /// stiffness K: ε̇ = g (e + I/T_i)/(K Δt)), capped at `max_rate_per_s`.
    CyclicDeviator {
        /// Amplitude Q (Pa).
        amplitude_pa: f64,
        /// Angular frequency ω (rad/s).
        omega_rad_per_s: f64,
        /// The servo's dimensionless gain g, in (0, 1].
        gain: f64,
        /// Cap of the axial strain rate (1/s): the rate of the run-out once the sample can no
        /// longer carry q(t).
        max_rate_per_s: f64,
    },
}

/// The cell control of a stage: one control per normal component, and the shear rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellControl {
    /// Controls of x, y, z (z is the axial direction).
    pub axes: [AxisControl; 3],
    /// Velocity-gradient component ∂v_x/∂z (1/s) of simple shear (Lees–Edwards, tilted cell);
    /// 0 when not shearing.
    pub shear_xz_rate_per_s: f64,
}

impl CellControl {
    /// Every component held fixed.
    pub fn fixed() -> Self {
        CellControl {
            axes: [AxisControl::Fixed; 3],
            shear_xz_rate_per_s: 0.0,
        }
    }

    /// The same control on all three axes.
    pub fn isotropic(a: AxisControl) -> Self {
        CellControl {
            axes: [a; 3],
            shear_xz_rate_per_s: 0.0,
        }
    }
}

/// Comparison of a stop atom.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Compare {
    /// `<`.
    Less,
    /// `>`.
    Greater,
}

/// One condition that stops a stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StopAtom {
    /// `quantity = value`: fires when the quantity reaches the value from either side (the
    /// record at which it crosses or touches it).
    Reach {
        /// The series column (strains are the `_stage` columns; see [`StopCondition`]).
        quantity: String,
        /// The value, SI.
        value: f64,
    },
    /// `quantity < value`, `quantity > value`, or with `abs(…)`.
    Compare {
        /// The series column.
        quantity: String,
        /// The comparison.
        op: Compare,
        /// The threshold, SI.
        value: f64,
        /// Compare `|quantity|`.
        abs: bool,
    },
    /// `consolidate`'s stop: |p − p_target| ≤ rel_tol · p_target and the load-bearing
    /// network is static (`unbalanced_force < unbalanced_force_below`), and both still hold
    /// after the cell has been held still for a period of the slowest mode (the runner's
    /// `RestTest`: a creeping packing that only the servo holds up loses p at fixed volume).
    Settled {
        /// The servo's target mean stress (Pa).
        p_target_pa: f64,
        /// Relative tolerance on p.
        rel_tol: f64,
        /// Static when the unbalanced-force ratio `⟨|F^p|⟩/⟨|f^c|⟩` is below this.
        unbalanced_force_below: f64,
    },
    /// The stress reference detector says jammed (p above `p_tol` for `persist` records).
    Jammed,
    /// The stress reference detector says unjammed (p below `p_tol` for `persist` records).
    Unjammed,
}

/// Stop conditions, any of which stops the stage.
///
/// Quantity names are criteria columns, with stage-relative meaning where it matters:
/// `eps_a`, `eps_v`, `eps_q`, `gamma` compile to `eps_a_stage`, … ; `cycles` to `cycle`;
/// `time` and `steps` to `time_stage` and `steps_stage` (simulated time and integration steps
/// since the start of the stage).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StopCondition {
    /// The atoms (an `or`).
    pub any: Vec<StopAtom>,
}

/// The bound that ends a stage whose condition never comes: the stage stops, with a message
/// in the run's log, when `|quantity| > value` or after `max_steps` steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaxBound {
    /// The stage coordinate bounded (`eps_v_stage`, `eps_a_stage`, `gamma_stage`, `cycle`,
    /// `time_stage` or `steps_stage`).
    pub quantity: String,
    /// Its largest magnitude.
    pub value: f64,
    /// Step cap, whatever happens.
    pub max_steps: u64,
}

/// A material change (`set`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "key", rename_all = "snake_case")]
pub enum MaterialChange {
    /// New friction coefficient.
    Friction {
        /// μ.
        value: f64,
    },
    /// New normal stiffness.
    Kn {
        /// k_n (N/m).
        n_per_m: f64,
    },
    /// New tangential stiffness.
    Ks {
        /// k_s (N/m).
        n_per_m: f64,
    },
    /// New damping.
    Damping {
        /// The terms.
        damping: super::Damping,
    },
}

/// The settings of `minimize` and `find phi_J` (FIRE, Bitzek et al. 2006).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FireSpec {
    /// Force tolerance: a minimisation stops when `max_i |F_i| ≤ ftol ⟨|f_c|⟩`.
    pub ftol: f64,
    /// Step cap of one minimisation.
    pub max_steps: u64,
    /// `find phi_J`: the target `p̂ = p ⟨d⟩ / k_n` above which a minimised state is jammed.
    pub p_target: Option<f64>,
    /// `find phi_J`: the tolerance on φ_J.
    pub phi_tol: Option<f64>,
}

/// Where a stage was written (byte span, 1-based line and column), so that run-time messages
/// point at the text.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SourceSpan {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
    /// Line, 1-based.
    pub line: usize,
    /// Column, 1-based.
    pub column: usize,
}

/// One stage of the path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// What kind of stage.
    pub kind: StageKind,
    /// The cell control (all fixed for instants).
    pub control: CellControl,
    /// The stop condition; `None` for instants.
    pub stop: Option<StopCondition>,
    /// The bound; `None` for instants.
    pub max_bound: Option<MaxBound>,
    /// The target mean stress of `consolidate` (Pa), written to the `p_target` column.
    pub p_target_pa: Option<f64>,
    /// `set`: the change.
    pub material_change: Option<MaterialChange>,
    /// `save`: the label.
    pub save_label: Option<String>,
    /// `minimize` and `find phi_J`: the FIRE settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fire: Option<FireSpec>,
    /// Where the statement was written.
    pub span: SourceSpan,
}

impl std::fmt::Display for StopAtom {
    /// The condition as a user writes it (`phi = 0.63`, `|eps_a| > 0.05`, `jammed`), SI values.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text = match self {
            StopAtom::Reach { quantity, value } => format!("{quantity} = {value}"),
            StopAtom::Compare {
                quantity,
                op,
                value,
                abs,
            } => {
                let q = if *abs {
                    format!("|{quantity}|")
                } else {
                    quantity.clone()
                };
                let o = if *op == Compare::Less { "<" } else { ">" };
                format!("{q} {o} {value}")
            }
            StopAtom::Settled {
                p_target_pa,
                rel_tol,
                unbalanced_force_below,
            } => format!(
                "p within {}% of {p_target_pa} Pa and unbalanced_force < {unbalanced_force_below}, \
                 held at fixed volume",
                rel_tol * 100.0
            ),
            StopAtom::Jammed => "jammed".into(),
            StopAtom::Unjammed => "unjammed".into(),
        };
        f.write_str(&text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorded_kinds_read_back_from_their_column_name_and_instants_do_not() {
        for k in StageKind::RECORDED {
            assert_eq!(StageKind::from_name(k.name()), Ok(k));
            assert!(!k.is_instant(), "{k}");
        }
        use StageKind::*;
        for k in [Quench, Set, Save, Minimize, FindPhiJ] {
            assert!(k.is_instant(), "{k}");
            assert!(StageKind::from_name(k.name()).is_err(), "{k}");
        }
        assert!(StageKind::from_name("stir").is_err());
        assert_eq!(Triaxial.to_string(), "triaxial");
        assert_eq!(FindPhiJ.name(), "find_phi_j");
    }

    #[test]
    fn each_recorded_kind_has_its_natural_coordinate() {
        use StageKind::*;
        for k in [Compress, Decompress, Relax, Consolidate] {
            assert_eq!(k.coordinate(), "phi", "{k}");
        }
        assert_eq!(Triaxial.coordinate(), "eps_a_stage");
        assert_eq!(Cyclic.coordinate(), "cycle");
        assert_eq!(Shear.coordinate(), "gamma_stage");
        let shearing: Vec<_> = StageKind::RECORDED
            .into_iter()
            .filter(|k| k.is_shearing())
            .collect();
        assert_eq!(shearing, [Triaxial, Shear]);
    }
}
