//! `shear simple xz`: simple shear at constant volume.

use super::*;

impl Compiler {
    /// `shear simple xz rate R until …`: bounded in shear strain.
    pub(super) fn shear(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        (plane, rate, stop): (&ast::Ident, &Scalar, &ast::Stop),
    ) -> Option<()> {
        let start_phi = *phi;
        stage.kind = StageKind::Shear;
        if plane.name != "xz" {
            self.err_main(
                plane.span,
                format!(
                    "simple shear in the '{}' plane is not available",
                    plane.name
                ),
            )
            .hint = Some(
                "write 'shear simple xz' (velocity gradient ∂v_x/∂z; z is the axial direction)"
                    .into(),
            );
            return None;
        }
        let r = self.strain_rate(env, rate)?;
        stage.control = CellControl {
            axes: [AxisControl::Fixed; 3],
            shear_xz_rate_per_s: r,
        };
        let cond = self.stop_ctx(
            env,
            stop,
            StageKind::Shear,
            start_phi,
            StageContext::ConstantVolume,
            None,
        )?;
        let bound = eps_target(&cond, "gamma_stage").map_or(1.0, |e| 3.0 * e.abs());
        stage.max_bound = Some(MaxBound {
            quantity: "gamma_stage".into(),
            value: bound,
            max_steps: MAX_STEPS,
        });
        stage.stop = Some(cond);
        Some(())
    }
}
