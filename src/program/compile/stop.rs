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
        let scope = StopScope {
            kind,
            start_phi,
            ctx,
            axial_compression,
        };
        let any: Vec<stage::StopAtom> = stop
            .atoms
            .iter()
            .filter_map(|atom| self.stop_atom(env, atom, &scope))
            .collect();
        if any.len() != stop.atoms.len() {
            return None;
        }
        Some(StopCondition { any })
    }

    /// One atom of a stop condition; `None` after an error when it names no quantity or cannot
    /// be reached in the stage.
    fn stop_atom(
        &mut self,
        env: &Env,
        atom: &ast::StopAtom,
        scope: &StopScope,
    ) -> Option<stage::StopAtom> {
        let (quantity, abs, op, value, span) = match atom {
            ast::StopAtom::Jammed(_) => return Some(stage::StopAtom::Jammed),
            ast::StopAtom::Unjammed(_) => return Some(stage::StopAtom::Unjammed),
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
            return None;
        };
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, &quantity.name, value, &origin, expect)?;
        let c = Comparison {
            quantity,
            abs,
            op,
            span,
            column,
            x,
            sv,
        };
        self.stop_fits_stage(&c, scope)?;
        self.stop_phi_direction(&c, scope)?;
        self.stop_strain_sign(&c, scope)?;
        if abs && op != CmpOp::Greater && x <= 0.0 {
            self.never(span, "an absolute value is never below zero".to_string());
            return None;
        }
        Some(compiled_atom(column, op, x, abs))
    }

    /// "This stop condition can never be reached: `why`", at `span`.
    fn never(&mut self, span: Span, why: String) {
        self.err_main(
            span,
            format!("this stop condition can never be reached: {why}"),
        );
    }

    /// The quantity changes in this kind of stage (cycles, shear strain, volume), a solid
    /// fraction is one, and a quantity that is never negative is not compared with a negative.
    fn stop_fits_stage(&mut self, c: &Comparison, scope: &StopScope) -> Option<()> {
        let (kind, ctx, x, sv) = (scope.kind, scope.ctx, c.x, &c.sv);
        let kind_name = kind.name();
        let name = &c.quantity.name;
        match c.column {
            "cycle" if kind != StageKind::Cyclic => {
                self.never(
                    c.span,
                    format!("'{name}' counts load cycles, and only a cyclic stage has them"),
                );
                self.hint("use 'time = …' or 'steps = …', or a strain, to bound this stage");
                None
            }
            "gamma_stage" if kind != StageKind::Shear => {
                self.never(c.span, format!("'gamma' is the simple-shear strain, and a {kind_name} stage does not shear the cell"));
                None
            }
            "phi" | "eps_v_stage" if ctx != StageContext::Free => {
                let why = if ctx == StageContext::FixedCell {
                    "the cell is held fixed"
                } else {
                    "the volume is held constant"
                };
                self.never(
                    c.span,
                    format!("'{name}' does not change in a {kind_name} stage: {why}"),
                );
                None
            }
            "phi" if !(x > 0.0 && x < 1.0) => {
                self.range_err("phi", sv, x, "a solid fraction between 0 and 1");
                None
            }
            _ if x < 0.0 && (c.abs || NON_NEGATIVE.contains(&c.column)) => {
                let written = if c.abs {
                    format!("abs({name})")
                } else {
                    name.clone()
                };
                let what = match c.op {
                    CmpOp::Greater => "holds from the start",
                    _ => "can never be reached",
                };
                self.err(
                    &sv.origin,
                    sv.scalar.span(),
                    format!("'{written}' is never negative, so this stop condition {what}"),
                )
                .hint = Some(format!("the threshold is a size: write {}", -x));
                None
            }
            _ => Some(()),
        }
    }

    /// `compress` only increases phi and `decompress` only decreases it: a target on the wrong
    /// side of the starting phi is never reached, or holds at once.
    fn stop_phi_direction(&mut self, c: &Comparison, scope: &StopScope) -> Option<()> {
        let grows = match scope.kind {
            StageKind::Compress => true,
            StageKind::Decompress => false,
            _ => return Some(()),
        };
        let (Some(p0), "phi", false) = (scope.start_phi, c.column, c.abs) else {
            return Some(());
        };
        let (x, op, kind_name) = (c.x, c.op, scope.kind.name());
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
                c.span,
                format!(
                    "this stop condition already holds when the stage starts (phi = {p0}), so the stage would stop at once"
                ),
            )
            .hint = Some(format!("did you mean 'phi {} {x}'?", if grows { '>' } else { '<' }));
            return None;
        }
        if unreachable {
            self.never(
                c.span,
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
            return None;
        }
        Some(())
    }

    /// A stage strain counts from 0 with a known sign in `compress`, `decompress` and
    /// `triaxial`: a target of the other sign is never reached.
    fn stop_strain_sign(&mut self, c: &Comparison, scope: &StopScope) -> Option<()> {
        let signed_growth = match (c.column, scope.kind) {
            ("eps_v_stage", StageKind::Compress) => Some(true),
            ("eps_v_stage", StageKind::Decompress) => Some(false),
            ("eps_a_stage", StageKind::Triaxial) => scope.axial_compression,
            _ => None,
        };
        let (Some(g), false) = (signed_growth, c.abs) else {
            return Some(());
        };
        let unreachable = match (c.op, g) {
            (CmpOp::Reach | CmpOp::Greater, true) => c.x <= 0.0,
            (CmpOp::Reach | CmpOp::Less, false) => c.x >= 0.0,
            _ => false,
        };
        if unreachable {
            self.never(c.span, format!("'{}' counts from 0 at the start of the stage and {} in this stage (compression positive)", c.quantity.name, if g { "grows" } else { "decreases" }));
            self.hint(if g {
                "give a positive strain, e.g. '15%'"
            } else {
                "give a negative strain, e.g. '-5%', or use abs(…)"
            });
            return None;
        }
        Some(())
    }
}

/// What a stage can do, for the reachability of its stop conditions.
struct StopScope {
    kind: StageKind,
    /// The solid fraction at the start of the stage, when it is known.
    start_phi: Option<f64>,
    ctx: StageContext,
    /// For triaxial stages, whether ε_a grows (`Some(true)`) or shrinks.
    axial_compression: Option<bool>,
}

/// A comparison atom as written, with its column and its value in SI.
struct Comparison<'a> {
    quantity: &'a ast::Ident,
    abs: bool,
    op: CmpOp,
    span: Span,
    column: &'static str,
    x: f64,
    sv: Sv,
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

/// The stage's form of a checked comparison on `column`.
fn compiled_atom(column: &str, op: CmpOp, x: f64, abs: bool) -> stage::StopAtom {
    let quantity = column.to_string();
    match op {
        CmpOp::Reach => stage::StopAtom::Reach { quantity, value: x },
        CmpOp::Less => stage::StopAtom::Compare {
            quantity,
            op: Compare::Less,
            value: x,
            abs,
        },
        CmpOp::Greater => stage::StopAtom::Compare {
            quantity,
            op: Compare::Greater,
            value: x,
            abs,
        },
    }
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
