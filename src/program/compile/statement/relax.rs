//! `relax` and its default stop (a static packing) and bound; `quench` has no settings.

use super::*;

/// Default bound of `relax`, in steps.
const RELAX_MAX_STEPS: f64 = 2.0e6;
/// `relax`'s default static state: the unbalanced-force ratio `⟨|F^p|⟩/⟨|f^c|⟩` of the
/// load-bearing network below this (rattlers carry no force; see `docs/engine.md`,
/// "Settling"). A vibration of energy `E_k` about equilibrium leaves resultants of order
/// `sqrt(E_k / E_el)` of the contact forces: 1e-4 matches `energy_ratio < 1e-8`.
const RELAX_UNBALANCED_FORCE: f64 = 1e-4;

impl Compiler {
    /// `relax [until …] [max …]`: the cell fixed until the packing is static.
    pub(super) fn relax(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        (stop, max): (&Option<ast::Stop>, &Option<(Scalar, bool)>),
    ) -> Option<()> {
        let start_phi = *phi;
        stage.kind = StageKind::Relax;
        stage.stop = Some(match stop {
            Some(s) => self.stop(env, s, StageKind::Relax, start_phi)?,
            None => StopCondition {
                any: vec![
                    stage::StopAtom::Compare {
                        quantity: "unbalanced_force".into(),
                        op: Compare::Less,
                        value: RELAX_UNBALANCED_FORCE,
                        abs: false,
                    },
                    stage::StopAtom::Compare {
                        quantity: "coord_cr".into(),
                        op: Compare::Less,
                        value: 0.05,
                        abs: false,
                    },
                ],
            },
        });
        let default = MaxBound {
            quantity: "steps_stage".into(),
            value: RELAX_MAX_STEPS,
            max_steps: MAX_STEPS,
        };
        stage.max_bound = Some(match max {
            None => default,
            Some(m) => self.written_max(env, m, default)?,
        });
        Some(())
    }
}
