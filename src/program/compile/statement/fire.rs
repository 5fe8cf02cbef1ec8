//! `minimize` and `find phi_J`: the FIRE settings, and the friction they may not run with.

use super::*;

impl Compiler {
    /// `minimize [ftol = F] [max N steps]`: FIRE to a local minimum of the potential energy.
    pub(super) fn minimize(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        st: &ast::Statement,
        (ftol, repeated): (&Option<Scalar>, &Option<Span>),
    ) -> Option<()> {
        stage.kind = StageKind::Minimize;
        self.fire_repeated(*repeated)?;
        stage.fire = Some(self.fire_spec(env, st, ftol.as_ref(), None)?);
        Some(())
    }

    /// `find phi_J [p = P] [tol = T] [ftol = F]`: the jamming point by FIRE minimisations.
    pub(super) fn find_phi_j(
        &mut self,
        env: &Env,
        stage: &mut Stage,
        phi: &mut Option<f64>,
        st: &ast::Statement,
        (p, tol, ftol, repeated): (
            &Option<Scalar>,
            &Option<Scalar>,
            &Option<Scalar>,
            &Option<Span>,
        ),
    ) -> Option<()> {
        stage.kind = StageKind::FindPhiJ;
        self.fire_repeated(*repeated)?;
        stage.fire = Some(self.fire_spec(env, st, ftol.as_ref(), Some((p, tol)))?);
        *phi = None;
        Some(())
    }

    /// The FIRE settings of `minimize` (`find` `None`) or `find phi_J` (its `p` and `tol`):
    /// positive dimensionless numbers, defaults from the engine, and a bound in steps only.
    pub(super) fn fire_spec(
        &mut self,
        env: &Env,
        st: &ast::Statement,
        ftol: Option<&Scalar>,
        find: Option<(&Option<Scalar>, &Option<Scalar>)>,
    ) -> Option<FireSpec> {
        use crate::engine::{fire, phi_j};
        let max_steps = match &st.max {
            None => fire::DEFAULT_MAX_STEPS,
            Some((s, true)) => {
                let origin = self.main.clone();
                let sv = self.resolve_scalar(env, s, &origin)?;
                let x = self.number("max", &sv, DIMLESS)?;
                self.integer("max", &sv, x, 1.0, MAX_STEPS as f64)?
            }
            Some((s, false)) => {
                self.err_main(
                    s.span(),
                    "a minimisation is bounded in FIRE steps, not in time",
                )
                .hint = Some("write 'max 100000 steps'".into());
                return None;
            }
        };
        let mut spec = FireSpec {
            ftol: self.fire_number(env, "ftol", ftol, fire::DEFAULT_FTOL)?,
            max_steps,
            p_target: None,
            phi_tol: None,
        };
        if let Some((p, tol)) = find {
            spec.p_target =
                Some(self.fire_number(env, "p", p.as_ref(), phi_j::DEFAULT_P_TARGET)?);
            let t = self.fire_number(env, "tol", tol.as_ref(), phi_j::DEFAULT_TOL)?;
            if t >= phi_j::FIRST_STEP {
                let sv = tol.as_ref().map(|s| s.span()).unwrap_or(st.keyword);
                self.err_main(
                    sv,
                    format!(
                        "'tol' must be below the first step δφ = {}",
                        phi_j::FIRST_STEP
                    ),
                )
                .hint = Some("write e.g. 'tol = 1e-6'".into());
                return None;
            }
            spec.phi_tol = Some(t);
        }
        Some(spec)
    }

    /// A setting of `minimize` or `find phi_J` written twice: an error at the second.
    pub(super) fn fire_repeated(&mut self, repeated: Option<Span>) -> Option<()> {
        let Some(span) = repeated else {
            return Some(());
        };
        self.err_main(span, "this setting is written twice in the statement")
            .hint = Some("keep one 'p = …', 'tol = …' and 'ftol = …' each".into());
        None
    }

    /// A positive dimensionless setting of `minimize` or `find phi_J`, or its default.
    pub(super) fn fire_number(
        &mut self,
        env: &Env,
        key: &str,
        s: Option<&Scalar>,
        default: f64,
    ) -> Option<f64> {
        let Some(s) = s else {
            return Some(default);
        };
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, key, s, &origin, DIMLESS)?;
        if !(x.is_finite() && x > 0.0) {
            self.range_err(key, &sv, x, "positive");
            if key == "p" {
                self.hint("p is the dimensionless pressure p⟨d⟩/k_n: write e.g. 'p = 1e-6'");
            }
            return None;
        }
        Some(x)
    }

    /// `minimize` and `find phi_J` where the friction in force at that point of the path (the
    /// material's, then each `set friction`) is not zero: FIRE minimises a potential energy,
    /// which Coulomb friction does not have.
    pub(in crate::program::compile) fn check_fire_friction(
        &mut self,
        statements: &[ast::Statement],
        stages: &[Stage],
        mut friction: f64,
    ) {
        for stage in stages {
            if let Some(MaterialChange::Friction { value }) = stage.material_change {
                friction = value;
            }
            if stage.fire.is_none() || friction == 0.0 {
                continue;
            }
            let Some(st) = statements
                .iter()
                .find(|st| st.span.start == stage.span.start)
            else {
                continue;
            };
            self.err_main(
                st.keyword,
                format!(
                    "'{}' minimises a potential energy, which a frictional packing (friction = \
                     {friction}) does not have",
                    if stage.kind == StageKind::FindPhiJ {
                        "find phi_J"
                    } else {
                        "minimize"
                    }
                ),
            )
            .hint =
                Some("put 'set friction = 0' before it (or friction = 0 in the material)".into());
        }
    }
}
