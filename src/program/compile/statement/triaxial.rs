//! `triaxial`: an axial strain rate with lateral stress, mean stress or volume held.

use super::*;

impl Compiler {
    /// `triaxial [extension] rate R lateral … until …`: bounded in axial strain.
    pub(super) fn triaxial(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        (extension, rate, lateral, stop): (&bool, &Scalar, &Lateral, &ast::Stop),
    ) -> Option<()> {
        let start_phi = *phi;
        stage.kind = StageKind::Triaxial;
        let r = self.strain_rate(env, rate)?;
        let axial = AxisControl::StrainRate {
            rate_per_s: if *extension { -r } else { r },
        };
        let side = self.lateral(env, lateral)?;
        stage.control = CellControl {
            axes: [side, side, axial],
            shear_xz_rate_per_s: 0.0,
        };
        let constant_volume = matches!(lateral, Lateral::ConstantVolume(_));
        let kind_ctx = if constant_volume {
            StageContext::ConstantVolume
        } else {
            StageContext::Free
        };
        let cond = self.stop_ctx(
            env,
            stop,
            StageKind::Triaxial,
            start_phi,
            kind_ctx,
            Some(!extension),
        )?;
        let bound = eps_target(&cond, "eps_a_stage").map_or(0.5, |e| 3.0 * e.abs());
        stage.max_bound = Some(MaxBound {
            quantity: "eps_a_stage".into(),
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
    fn triaxial_controls_and_directions() {
        let r = ok("triaxial extension rate 0.5/s lateral p = 50 kPa until eps_a < -2%;");
        let c = r.stages[0].control;
        assert_eq!(c.axes[2], AxisControl::StrainRate { rate_per_s: -0.5 });
        assert_eq!(
            c.axes[0],
            AxisControl::StressServo {
                target_pa: 5e4,
                max_rate_per_s: 1.0
            }
        );
        let d = err("triaxial extension rate 0.5/s constant volume until eps_a = 2%;");
        assert!(d.message.contains("never be reached"), "{}", d.message);
        let r = ok("shear simple xz rate 0.1/s until gamma = 20%;");
        assert_eq!(r.stages[0].control.shear_xz_rate_per_s, 0.1);
        assert_eq!(r.stages[0].max_bound.clone().unwrap().value, 3.0 * 0.2);
    }
}
