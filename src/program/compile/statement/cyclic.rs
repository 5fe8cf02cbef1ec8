//! `cyclic`: a sinusoidal deviator stress, at constant volume or with a lateral control.

use super::*;
use crate::engine::params::DEFAULT_SERVO_GAIN;

/// Default cap of a cyclic stage's axial strain rate (1/s): fast enough for the run-out at
/// liquefaction to outpace the next reversal of the target at the paper's frequencies.
const CYCLIC_MAX_RATE_PER_S: f64 = 1.0;

impl Compiler {
    /// `cyclic q = Q omega = W [gain G] [max rate R] [lateral …] until …`: bounded at three
    /// times the cycles asked; `(gain, max_rate_per_s)` from [`Compiler::cyclic_servo`].
    pub(super) fn cyclic(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        (q, omega, lateral, stop): (&Scalar, &Scalar, &Option<Lateral>, &ast::Stop),
        (gain, max_rate_per_s): (f64, f64),
    ) -> Option<()> {
        let start_phi = *phi;
        stage.kind = StageKind::Cyclic;
        let amplitude = self.stress(env, "q", q)?;
        let w = self.positive_scalar(env, "omega", omega, OMEGA)?;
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
                    gain,
                    max_rate_per_s,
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

    /// The servo of a cyclic stage: its gain g (default [`DEFAULT_SERVO_GAIN`], in (0, 1]) and
    /// the cap on its axial strain rate (default [`CYCLIC_MAX_RATE_PER_S`]), each written once.
    pub(super) fn cyclic_servo(
        &mut self,
        env: &Env,
        gain: &[Scalar],
        max_rate: &[Scalar],
    ) -> Option<(f64, f64)> {
        for (what, clauses) in [("gain", gain), ("max rate", max_rate)] {
            if let Some(again) = clauses.get(1) {
                self.err_main(again.span(), format!("`{what}` is written twice"))
                    .hint = Some(format!("keep one `{what}` clause"));
                return None;
            }
        }
        let origin = self.main.clone();
        let g = match gain.first() {
            None => DEFAULT_SERVO_GAIN,
            Some(s) => {
                let (g, sv) = self.scalar_number(env, "gain", s, &origin, DIMLESS)?;
                if !(g > 0.0 && g <= 1.0) {
                    self.range_err("gain", &sv, g, "in (0, 1]");
                    return None;
                }
                g
            }
        };
        let cap = match max_rate.first() {
            None => CYCLIC_MAX_RATE_PER_S,
            Some(s) => self.positive_scalar(env, "max rate", s, STRAIN_RATE)?,
        };
        Some((g, cap))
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
