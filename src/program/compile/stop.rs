//! Stop conditions: the quantities a stage can stop on and their columns, and the checks that
//! each atom can be reached in its stage.

use super::*;

/// What the cell can do in a stage, for reachability.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum StageContext {
    /// The volume may change.
    Free,
    /// The volume is held constant.
    ConstantVolume,
    /// The cell is held fixed.
    FixedCell,
}

/// Names a stop condition may use.
pub(super) const STOP_NAMES: &[&str] = &[
    "phi",
    "p",
    "q",
    "eps_a",
    "eps_v",
    "eps_q",
    "gamma",
    "cycles",
    "cycle",
    "time",
    "steps",
    "sigma_xx",
    "sigma_yy",
    "sigma_zz",
    "sigma_xy",
    "sigma_yz",
    "sigma_xz",
    "coord_cr",
    "coord_star",
    "coord_mech",
    "coord_mech_thornton",
    "sliding_fraction",
    "coord_iso",
    "n_rattlers",
    "nonrattler_fraction",
    "e_kin",
    "e_pot",
    "energy_ratio",
    "w2_micro",
    "w2_micro_norm",
    "w2_macro",
    "w2_macro_norm",
    "inertial_number",
    "unbalanced_force",
    "order_q6",
];

/// Stop columns that are never negative: a negative threshold on one is a sign slip.
pub(super) const NON_NEGATIVE: &[&str] = &[
    "cycle",
    "time_stage",
    "steps_stage",
    "coord_cr",
    "coord_star",
    "coord_mech",
    "coord_mech_thornton",
    "sliding_fraction",
    "coord_iso",
    "n_rattlers",
    "nonrattler_fraction",
    "e_kin",
    "e_pot",
    "energy_ratio",
    "inertial_number",
    "unbalanced_force",
    "order_q6",
];

/// The column a written stop quantity compiles to, and what its value must be.
pub(super) fn stop_quantity(name: &str) -> Option<(&'static str, Expect)> {
    Some(match name {
        "phi" => ("phi", DIMLESS),
        "p" => ("p", STRESS),
        "q" => ("q", STRESS),
        "sigma_xx" => ("sigma_xx", STRESS),
        "sigma_yy" => ("sigma_yy", STRESS),
        "sigma_zz" => ("sigma_zz", STRESS),
        "sigma_xy" => ("sigma_xy", STRESS),
        "sigma_yz" => ("sigma_yz", STRESS),
        "sigma_xz" => ("sigma_xz", STRESS),
        "eps_a" | "eps_a_stage" => ("eps_a_stage", DIMLESS),
        "eps_v" | "eps_v_stage" => ("eps_v_stage", DIMLESS),
        "eps_q" | "eps_q_stage" => ("eps_q_stage", DIMLESS),
        "gamma" | "gamma_stage" => ("gamma_stage", DIMLESS),
        "cycles" | "cycle" => ("cycle", DIMLESS),
        "time" => ("time_stage", TIME),
        "steps" => ("steps_stage", DIMLESS),
        "e_kin" => ("e_kin", ENERGY),
        "e_pot" => ("e_pot", ENERGY),
        "w2_micro" => ("w2_micro", ENERGY),
        "w2_macro" => ("w2_macro", ENERGY),
        other => {
            let n = STOP_NAMES.iter().find(|n| **n == other)?;
            (n, DIMLESS)
        }
    })
}

impl Compiler {
    pub(super) fn stop(
        &mut self,
        env: &Env,
        stop: &ast::Stop,
        kind: StageKind,
        start_phi: Option<f64>,
    ) -> Option<StopCondition> {
        let ctx = if kind == StageKind::Relax {
            StageContext::FixedCell
        } else {
            StageContext::Free
        };
        self.stop_ctx(env, stop, kind, start_phi, ctx, None)
    }

    /// Compiles a stop condition and checks that each atom can fire in this stage.
    /// `axial_compression`: for triaxial stages, whether ε_a grows (Some(true)) or shrinks.
    pub(super) fn stop_ctx(
        &mut self,
        env: &Env,
        stop: &ast::Stop,
        kind: StageKind,
        start_phi: Option<f64>,
        ctx: StageContext,
        axial_compression: Option<bool>,
    ) -> Option<StopCondition> {
        let mut any = Vec::new();
        let origin = self.main.clone();
        for atom in &stop.atoms {
            let (quantity, abs, op, value, span) = match atom {
                ast::StopAtom::Jammed(_) => {
                    any.push(stage::StopAtom::Jammed);
                    continue;
                }
                ast::StopAtom::Unjammed(_) => {
                    any.push(stage::StopAtom::Unjammed);
                    continue;
                }
                ast::StopAtom::Compare {
                    quantity,
                    abs,
                    op,
                    value,
                    span,
                } => (quantity, *abs, *op, value, *span),
            };
            let Some((column, expect)) = stop_quantity(&quantity.name) else {
                let s = closest(&quantity.name, STOP_NAMES.iter().copied());
                self.err_main(
                    quantity.span,
                    format!("'{}' is not a quantity a stage can stop on", quantity.name),
                );
                self.hint(match s {
                    Some(s) => format!("did you mean '{s}'?"),
                    None => "stop on phi, p, q, eps_a, eps_v, gamma, cycles, time, steps, a criteria column such as coord_cr or energy_ratio, jammed or unjammed".into(),
                });
                continue;
            };
            let Some((x, sv)) = self.scalar_number(env, &quantity.name, value, &origin, expect)
            else {
                continue;
            };
            let kind_name = kind.name();
            let never = |c: &mut Self, why: String| {
                c.err_main(
                    span,
                    format!("this stop condition can never be reached: {why}"),
                );
            };
            match column {
                "cycle" if kind != StageKind::Cyclic => {
                    never(
                        self,
                        format!(
                            "'{}' counts load cycles, and only a cyclic stage has them",
                            quantity.name
                        ),
                    );
                    self.hint("use 'time = …' or 'steps = …', or a strain, to bound this stage");
                    continue;
                }
                "gamma_stage" if kind != StageKind::Shear => {
                    never(self, format!("'gamma' is the simple-shear strain, and a {kind_name} stage does not shear the cell"));
                    continue;
                }
                "phi" | "eps_v_stage" if ctx != StageContext::Free => {
                    let why = if ctx == StageContext::FixedCell {
                        "the cell is held fixed"
                    } else {
                        "the volume is held constant"
                    };
                    never(
                        self,
                        format!(
                            "'{}' does not change in a {kind_name} stage: {why}",
                            quantity.name
                        ),
                    );
                    continue;
                }
                "phi" if !(x > 0.0 && x < 1.0) => {
                    self.range_err("phi", &sv, x, "a solid fraction between 0 and 1");
                    continue;
                }
                _ if x < 0.0 && (abs || NON_NEGATIVE.contains(&column)) => {
                    let written = if abs {
                        format!("abs({})", quantity.name)
                    } else {
                        quantity.name.clone()
                    };
                    let what = match op {
                        CmpOp::Greater => "holds from the start",
                        _ => "can never be reached",
                    };
                    self.err(
                        &sv.origin,
                        sv.scalar.span(),
                        format!("'{written}' is never negative, so this stop condition {what}"),
                    )
                    .hint = Some(format!("the threshold is a size: write {}", -x));
                    continue;
                }
                _ => {}
            }
            // Direction checks: compress only increases phi and eps_v, decompress decreases.
            let grows = match kind {
                StageKind::Compress => Some(true),
                StageKind::Decompress => Some(false),
                _ => None,
            };
            if let (Some(grows), "phi", Some(p0), false) = (grows, column, start_phi, abs) {
                let unreachable = match (op, grows) {
                    (CmpOp::Reach | CmpOp::Greater, true) => x <= p0,
                    (CmpOp::Reach | CmpOp::Less, false) => x >= p0,
                    _ => false,
                };
                let at_once = match (op, grows) {
                    (CmpOp::Less, true) => x > p0,
                    (CmpOp::Greater, false) => x < p0,
                    _ => false,
                };
                if at_once {
                    self.err_main(
                        span,
                        format!(
                            "this stop condition already holds when the stage starts (phi = {p0}), so the stage would stop at once"
                        ),
                    )
                    .hint = Some(format!("did you mean 'phi {} {x}'?", if grows { '>' } else { '<' }));
                    continue;
                }
                if unreachable {
                    never(
                        self,
                        format!(
                            "this stage starts at phi = {p0} and {kind_name} {} phi",
                            if grows {
                                "only increases"
                            } else {
                                "only decreases"
                            }
                        ),
                    );
                    self.hint(if grows {
                        format!("use 'decompress' to go down to phi = {x}, or a target above {p0}")
                    } else {
                        format!("use 'compress' to go up to phi = {x}, or a target below {p0}")
                    });
                    continue;
                }
            }
            let signed_growth = match (column, kind) {
                ("eps_v_stage", StageKind::Compress) => Some(true),
                ("eps_v_stage", StageKind::Decompress) => Some(false),
                ("eps_a_stage", StageKind::Triaxial) => axial_compression,
                _ => None,
            };
            if let (Some(g), false) = (signed_growth, abs) {
                let unreachable = match (op, g) {
                    (CmpOp::Reach | CmpOp::Greater, true) => x <= 0.0,
                    (CmpOp::Reach | CmpOp::Less, false) => x >= 0.0,
                    _ => false,
                };
                if unreachable {
                    never(self, format!("'{}' counts from 0 at the start of the stage and {} in this stage (compression positive)", quantity.name, if g { "grows" } else { "decreases" }));
                    self.hint(if g {
                        "give a positive strain, e.g. '15%'"
                    } else {
                        "give a negative strain, e.g. '-5%', or use abs(…)"
                    });
                    continue;
                }
            }
            if abs && op != CmpOp::Greater && x <= 0.0 {
                never(self, "an absolute value is never below zero".to_string());
                continue;
            }
            any.push(match op {
                CmpOp::Reach => stage::StopAtom::Reach {
                    quantity: column.to_string(),
                    value: x,
                },
                CmpOp::Less => stage::StopAtom::Compare {
                    quantity: column.to_string(),
                    op: Compare::Less,
                    value: x,
                    abs,
                },
                CmpOp::Greater => stage::StopAtom::Compare {
                    quantity: column.to_string(),
                    op: Compare::Greater,
                    value: x,
                    abs,
                },
            });
        }
        if any.len() != stop.atoms.len() {
            return None;
        }
        Some(StopCondition { any })
    }
}

/// The phi of a `phi = X` atom.
pub(super) fn phi_target(c: &StopCondition) -> Option<f64> {
    c.any.iter().find_map(|a| match a {
        stage::StopAtom::Reach { quantity, value } if quantity == "phi" => Some(*value),
        _ => None,
    })
}

/// The phi after the stage, when the only way it stops is reaching a phi.
pub(super) fn only_phi_target(c: &StopCondition) -> Option<f64> {
    match c.any.as_slice() {
        [stage::StopAtom::Reach { quantity, value }] if quantity == "phi" => Some(*value),
        _ => None,
    }
}

/// The largest strain target on `column` in a condition.
pub(super) fn eps_target(c: &StopCondition, column: &str) -> Option<f64> {
    c.any
        .iter()
        .filter_map(|a| match a {
            stage::StopAtom::Reach { quantity, value }
            | stage::StopAtom::Compare {
                quantity, value, ..
            } if quantity == column => Some(value.abs()),
            _ => None,
        })
        .reduce(f64::max)
}

#[cfg(test)]
mod tests {
    use crate::program::compile::tests::*;
    #[test]
    fn phi_is_followed_through_relax_and_quench() {
        // 0.5 → 0.6, relax and quench keep it, so decompressing "to 0.65" is unreachable.
        let d = err(
            "compress rate 1/s to phi = 0.6; relax; quench; decompress rate 1/s to phi = 0.65;",
        );
        assert!(d.message.contains("starts at phi = 0.6"), "{}", d.message);
        // Once a stage ends at an unknown phi (jammed), nothing is claimed.
        ok("compress rate 1/s until jammed; decompress rate 1/s to phi = 0.55;");
    }
}
