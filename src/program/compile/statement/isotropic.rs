//! `compress`, `decompress` and `consolidate`: an isotropic strain rate or velocity, and the
//! isotropic stress servo.

use super::*;

/// `consolidate`'s static state, as `relax`'s `RELAX_UNBALANCED_FORCE`: 1e-3 matches
/// `energy_ratio < 1e-6`.
const CONSOLIDATE_UNBALANCED_FORCE: f64 = 1e-3;

impl Compiler {
    /// `compress` (or `decompress`, `compress` false): bounded in volumetric strain, three times
    /// what its `phi` target needs.
    pub(super) fn compress(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        (rate, stop, compress): (&Option<Scalar>, &ast::Stop, bool),
    ) -> Option<()> {
        let start_phi = *phi;
        let (kind, sign, word) = if compress {
            (StageKind::Compress, 1.0, "compress")
        } else {
            (StageKind::Decompress, -1.0, "decompress")
        };
        stage.kind = kind;
        stage.control = CellControl::isotropic(self.rate(env, rate.as_ref(), sign, word)?);
        let cond = self.stop(env, stop, kind, start_phi)?;
        let target = phi_target(&cond);
        let bound = match (target, start_phi) {
            (Some(t), Some(s)) => 3.0 * (t / s).ln().abs(),
            _ => eps_target(&cond, "eps_v_stage").map_or(GENERIC_MAX_EPS_V, |e| 3.0 * e.abs()),
        };
        stage.max_bound = Some(MaxBound {
            quantity: "eps_v_stage".into(),
            value: bound,
            max_steps: MAX_STEPS,
        });
        *phi = only_phi_target(&cond);
        stage.stop = Some(cond);
        Some(())
    }

    /// `consolidate to p = P`: the stress servo until the mean stress holds and the packing is
    /// static.
    pub(super) fn consolidate(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        (target, rate): (&ast::Stop, &Option<Scalar>),
    ) -> Option<()> {
        stage.kind = StageKind::Consolidate;
        let p = match target.atoms.as_slice() {
            [ast::StopAtom::Compare {
                quantity,
                abs: false,
                op: CmpOp::Reach,
                value,
                ..
            }] if quantity.name == "p" => self.stress(env, "p", value)?,
            _ => {
                self.err_main(target.span, "consolidate takes a mean stress target")
                    .hint = Some("write 'consolidate to p = 100 kPa'".into());
                return None;
            }
        };
        let cap = match rate {
            Some(r) => self.strain_rate(env, r)?,
            None => 1.0,
        };
        stage.control = CellControl::isotropic(AxisControl::StressServo {
            target_pa: p,
            max_rate_per_s: cap,
        });
        stage.p_target_pa = Some(p);
        stage.stop = Some(StopCondition {
            any: vec![stage::StopAtom::Settled {
                p_target_pa: p,
                rel_tol: 0.01,
                unbalanced_force_below: CONSOLIDATE_UNBALANCED_FORCE,
            }],
        });
        stage.max_bound = Some(MaxBound {
            quantity: "eps_v_stage".into(),
            value: GENERIC_MAX_EPS_V,
            max_steps: MAX_STEPS,
        });
        *phi = None;
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::compile::tests::*;

    #[test]
    fn max_bound_is_three_times_the_needed_volumetric_strain() {
        let run = ok("compress rate 2/s to phi = 0.6;");
        let m = run.stages[0].max_bound.clone().unwrap();
        // φ ∝ 1/V, so reaching 0.6 from 0.5 needs |ε_v| = ln(0.6/0.5) = 0.18232.
        assert_eq!(m.quantity, "eps_v_stage");
        assert!((m.value - 3.0 * (1.2f64).ln()).abs() < 1e-15);
        assert_eq!(m.max_steps, MAX_STEPS);
    }
}
