//! `cyclic`: a sinusoidal deviator stress, at constant volume or with a lateral control.

use super::*;

impl Compiler {
    /// `cyclic q = Q omega = W [lateral …] until …`: bounded at three times the cycles asked.
    pub(super) fn cyclic(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        (q, omega, lateral, stop): (&Scalar, &Scalar, &Option<Lateral>, &ast::Stop),
    ) -> Option<()> {
        let start_phi = *phi;
        stage.kind = StageKind::Cyclic;
        let amplitude = self.stress(env, "q", q)?;
        let origin = self.main.clone();
        let (w, sv) = self.scalar_number(env, "omega", omega, &origin, OMEGA)?;
        if w <= 0.0 {
            self.range_err("omega", &sv, w, "positive");
            return None;
        }
        let side = match lateral {
            Some(l) => self.lateral(env, l)?,
            None => AxisControl::ConstantVolume,
        };
        let constant_volume = matches!(side, AxisControl::ConstantVolume);
        stage.control = CellControl {
            axes: [
                side,
                side,
                AxisControl::CyclicDeviator {
                    amplitude_pa: amplitude,
                    omega_rad_per_s: w,
                },
            ],
            shear_xz_rate_per_s: 0.0,
        };
        let ctx = if constant_volume {
            StageContext::ConstantVolume
        } else {
            StageContext::Free
        };
        let cond = self.stop_ctx(env, stop, StageKind::Cyclic, start_phi, ctx, None)?;
        let bound = cond
            .any
            .iter()
            .find_map(|a| match a {
                stage::StopAtom::Reach { quantity, value }
                | stage::StopAtom::Compare {
                    quantity, value, ..
                } if quantity == "cycle" => Some(3.0 * value),
                _ => None,
            })
            .unwrap_or(100.0);
        stage.max_bound = Some(MaxBound {
            quantity: "cycle".into(),
            value: bound,
            max_steps: MAX_STEPS,
        });
        stage.stop = Some(cond);
        if !constant_volume {
            *phi = None;
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::compile::tests::*;

    #[test]
    fn hertz_and_pi_give_the_same_cyclic_stage() {
        let a = ok("consolidate to p = 100 kPa; cyclic q = 10 kPa omega = 5 Hz until cycles = 2;");
        let b = ok("consolidate to p = 100 kPa; cyclic q = 10 kPa omega = 10pi until cycles = 2;");
        let w = |r: &Run| match r.stages[1].control.axes[2] {
            AxisControl::CyclicDeviator {
                omega_rad_per_s, ..
            } => omega_rad_per_s,
            other => panic!("{other:?}"),
        };
        assert!((w(&a) - w(&b)).abs() < 1e-12);
        assert!((w(&b) - 31.415_926_535_897_93).abs() < 1e-12);
    }
}
