//! One run: its sample, material, record, dump and detect settings, its stages, and the checks
//! that need the whole run (time step, strain per step, counters of load cycles).

use super::*;

impl Compiler {
    /// One run of the sweep: the sample, material and settings with its values, then the
    /// path's stages, then the checks that need them all.
    pub(super) fn run(
        &mut self,
        env: &Env,
        it: &Items,
        id: String,
        depends_on: Option<Dependency>,
        start_phi: Option<f64>,
    ) -> Option<(Run, Saves)> {
        let ((sample_src, _), (statements, _)) = (it.sample?, it.path?);
        let (sample, phi0) = self.sample(env, sample_src, start_phi)?;
        let material = self.material(env, it.material)?;
        let record = self.record(env, it.record)?;
        let dump = match it.dump {
            Some(d) => Some(self.dump(env, d)?),
            None => None,
        };
        let detect = self.detect(env, it.detect)?;
        self.time_step = self.check_time_step(env, it, &sample, &material);
        let mut stages = Vec::new();
        let mut saves = Saves::new();
        let mut phi = phi0;
        for st in statements {
            let before = self.errors.len();
            let stage = self.stage(env, st, &mut phi, &mut saves);
            if let Some(stage) = stage {
                if self.errors.len() == before {
                    stages.push(stage);
                }
            }
        }
        if let Some((_, dt_s)) = self.time_step.take() {
            self.check_strain_per_step(env, it, &stages, dt_s);
        }
        self.check_fire_friction(statements, &stages, material.friction);
        self.check_cycle_counters(it, record, &dump, &stages);
        if statements.is_empty() {
            if let Some((_, span)) = it.path {
                self.err_main(span, "the path is empty").hint =
                    Some("add a statement such as 'compress rate 5/s until jammed;'".into());
            }
        }
        Some((
            Run {
                id,
                sample,
                material,
                stages,
                record,
                dump,
                detect,
                depends_on,
            },
            saves,
        ))
    }

    /// `record every … cycles` and `dump every … cycles` count load cycles: a path without a
    /// cyclic stage has none.
    fn check_cycle_counters(
        &mut self,
        it: &Items,
        record: RecordRule,
        dump: &Option<DumpRule>,
        stages: &[Stage],
    ) {
        if let (RecordRule::Cycles { .. }, Some(decl)) = (record, it.record) {
            if !stages.iter().any(|s| s.kind == StageKind::Cyclic) {
                self.err_main(decl.span, "'record every … cycles' counts load cycles, but no stage of the path is cyclic")
                    .hint = Some("record every … steps, phi, strain or a time instead".into());
            }
        }
        if let (
            Some(DumpRule {
                every: RecordRule::Cycles { .. },
                ..
            }),
            Some(decl),
        ) = (dump, it.dump)
        {
            if !stages.iter().any(|s| s.kind == StageKind::Cyclic) {
                self.err_main(
                    decl.span,
                    "'dump every … cycles' counts load cycles, but no stage of the path is cyclic",
                )
                .hint = Some("dump every … steps, phi, strain or a time instead".into());
            }
        }
    }

    /// The engine's time-step rule where it can be known before the run (a generated sample):
    /// `t_c = sqrt(m_min / k_n)` must be a usable number and a fixed `Δt` at most
    /// [`time_step::MAX_TIME_STEP_FRACTION`] of it. Returns `(m_min, Δt)`.
    pub(super) fn check_time_step(
        &mut self,
        env: &Env,
        it: &Items,
        sample: &SampleSpec,
        m: &MaterialSpec,
    ) -> Option<(f64, f64)> {
        let m_min_kg = time_step::min_mass_kg(sample, m)?;
        let t_c_s = (m_min_kg / m.kn_n_per_m).sqrt();
        if !(t_c_s.is_finite() && t_c_s > 0.0 && m.kn_n_per_m >= f64::MIN_POSITIVE) {
            self.err_at_key(
                env,
                it.material,
                "kn",
                format!(
                    "kn = {:e} N/m with the lightest sphere ({m_min_kg:.3e} kg) gives no usable \
                 time step (sqrt(m_min/kn) = {t_c_s:e} s)",
                    m.kn_n_per_m
                ),
            )
            .hint = Some("a contact stiffness is typically 1e4 to 1e9 N/m".into());
            return None;
        }
        let dt_s = time_step::time_step_s(m.timestep, t_c_s);
        let bound_s = time_step::MAX_TIME_STEP_FRACTION * t_c_s;
        if dt_s > bound_s {
            self.err_at_key(
                env,
                it.material,
                "timestep",
                format!(
                    "the time step {dt_s:.4e} s exceeds {} sqrt(m_min/kn) = {bound_s:.4e} s, \
                 which the integration does not resolve",
                    time_step::MAX_TIME_STEP_FRACTION
                ),
            )
            .hint = Some("use 'timestep = auto 0.2', a softer kn or density scaling".into());
            return None;
        }
        Some((m_min_kg, dt_s))
    }

    /// The strain a rate-controlled stage applies per step, `rate × Δt`, must stay below
    /// [`time_step::MAX_STRAIN_PER_STEP`]; reported at `kn`, which sets Δt.
    pub(super) fn check_strain_per_step(
        &mut self,
        env: &Env,
        it: &Items,
        stages: &[Stage],
        dt_s: f64,
    ) {
        let Some((k, rate)) = time_step::fastest_rate_per_s(stages) else {
            return;
        };
        let strain = rate * dt_s;
        if strain.is_finite() && strain <= time_step::MAX_STRAIN_PER_STEP {
            return;
        }
        self.err_at_key(
            env,
            it.material,
            "kn",
            format!(
                "the time step {dt_s:.4e} s makes stage {k} ({} at {rate} /s) strain the cell by \
             {strain:.3e} per step, above {} (the contacts are not resolved)",
                stages[k].kind.name(),
                time_step::MAX_STRAIN_PER_STEP
            ),
        )
        .hint = Some("stiffen kn (typically 1e4 to 1e9 N/m) or lower the rate".into());
    }

    /// An error at the value of `key` of `block` (or at the block when the key has its
    /// default).
    pub(super) fn err_at_key(
        &mut self,
        env: &Env,
        block: Option<&ast::Block>,
        key: &str,
        msg: String,
    ) -> &mut Diagnostic {
        match self.key_value(env, block, key) {
            Some(v) => {
                let origin = v.origin.clone();
                self.err(&origin, v.value.span(), msg)
            }
            None => self.err_main(block.map_or(Span::default(), |b| b.span), msg),
        }
    }
}
