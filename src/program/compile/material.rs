//! The `material` block: contact stiffnesses, friction, damping, time step, density scaling
//! and the overlap guard.

use super::*;

impl Compiler {
    pub(super) fn material(
        &mut self,
        env: &Env,
        block: Option<&ast::Block>,
    ) -> Option<MaterialSpec> {
        if let Some(b) = block {
            self.unknown_keys(b, MATERIAL_KEYS, "material");
        }
        let kn = match self.key_value(env, block, "kn") {
            Some(v) => self.positive(env, "kn", &v, STIFFNESS)?,
            None => {
                let span = block.map_or(Span::default(), |b| b.span);
                self.err_main(span, "the material does not say 'kn'").hint =
                    Some("add 'kn = 1e8 N/m' (the normal contact stiffness)".into());
                return None;
            }
        };
        let ks = match self.key_value(env, block, "ks") {
            Some(v) => self.positive(env, "ks", &v, STIFFNESS)?,
            None => kn,
        };
        let friction = match self.key_value(env, block, "friction") {
            Some(v) => self.friction(env, &v)?,
            None => 0.0,
        };
        let damping = match self.key_value(env, block, "damping") {
            Some(v) => self.damping(env, &v)?,
            None => Damping {
                local: 0.1,
                viscous: 0.0,
                background: 0.0,
            },
        };
        let timestep = match self.key_value(env, block, "timestep") {
            Some(v) => self.timestep(env, &v)?,
            None => Timestep::Auto { fraction: 0.2 },
        };
        let density_scale = match self.key_value(env, block, "density_scale") {
            Some(v) => self.positive(env, "density_scale", &v, DIMLESS)?,
            None => 1.0,
        };
        let max_overlap = match self.key_value(env, block, "max_overlap") {
            Some(v) => Some(self.max_overlap(env, &v)?),
            None => None,
        };
        Some(MaterialSpec {
            kn_n_per_m: kn,
            ks_n_per_m: ks,
            friction,
            damping,
            timestep,
            density_scale,
            max_overlap,
        })
    }

    /// `max_overlap = 10 %`: the strict overlap guard, a fraction of the smaller radius up to
    /// the engine's runaway bound.
    pub(super) fn max_overlap(&mut self, env: &Env, v: &Val) -> Option<f64> {
        let (x, _, sv) = self.number_of(env, "max_overlap", v, DIMLESS)?;
        let bound = crate::engine::stability::RUNAWAY_OVERLAP_RATIO;
        if !(x > 0.0 && x <= bound) {
            let what = format!(
                "a fraction of the smaller radius in (0, {} %], e.g. 10 %",
                100.0 * bound
            );
            self.range_err("max_overlap", &sv, x, &what);
            return None;
        }
        Some(x)
    }

    pub(super) fn friction(&mut self, env: &Env, v: &Val) -> Option<f64> {
        let (x, _, sv) = self.number_of(env, "friction", v, DIMLESS)?;
        if x < 0.0 {
            self.range_err("friction", &sv, x, "zero or positive");
            return None;
        }
        Some(x)
    }

    pub(super) fn damping(&mut self, env: &Env, val: &Val) -> Option<Damping> {
        let v = self.resolve(env, val)?;
        let origin = v.origin.clone();
        let mut d = Damping {
            local: 0.0,
            viscous: 0.0,
            background: 0.0,
        };
        let terms: Vec<(Option<ast::Ident>, Scalar)> = match &v.value {
            Value::Tagged { terms, .. } => terms
                .iter()
                .map(|t| (Some(t.tag.clone()), t.value.clone()))
                .collect(),
            Value::Scalar(s) => vec![(None, s.clone())],
            other => {
                self.err(
                    &origin,
                    other.span(),
                    "damping expects terms such as 'local 0.1' or 'local 0.1, background 0.01'",
                );
                return None;
            }
        };
        for (tag, s) in terms {
            let (x, sv) = self.scalar_number(env, "damping", &s, &origin, DIMLESS)?;
            if !(0.0..1.0).contains(&x) {
                self.range_err("damping", &sv, x, "in [0, 1)");
                return None;
            }
            let name = tag.as_ref().map_or("local", |t| t.name.as_str());
            let slot = match name {
                "local" => &mut d.local,
                "viscous" => &mut d.viscous,
                "background" => &mut d.background,
                other => {
                    let s = closest(other, ["local", "viscous", "background"]);
                    let span = tag.as_ref().map_or(sv.scalar.span(), |t| t.span);
                    self.err(&origin, span, format!("unknown damping term '{other}'"));
                    self.hint(match s {
                        Some(s) => format!(
                            "did you mean '{s}'? damping terms are local, viscous and background"
                        ),
                        None => "damping terms are local, viscous and background".into(),
                    });
                    return None;
                }
            };
            *slot = x;
        }
        Some(d)
    }

    pub(super) fn timestep(&mut self, env: &Env, val: &Val) -> Option<Timestep> {
        let v = self.resolve(env, val)?;
        let origin = v.origin.clone();
        match &v.value {
            Value::Word(w) if w.name == "auto" => Some(Timestep::Auto { fraction: 0.2 }),
            Value::Tagged { terms, .. } if terms.len() == 1 && terms[0].tag.name == "auto" => {
                let (x, sv) =
                    self.scalar_number(env, "timestep", &terms[0].value, &origin, DIMLESS)?;
                if !(x > 0.0 && x <= time_step::MAX_TIME_STEP_FRACTION) {
                    let what = format!(
                        "a fraction of the critical time step in (0, {}]",
                        time_step::MAX_TIME_STEP_FRACTION
                    );
                    self.range_err("timestep", &sv, x, &what);
                    return None;
                }
                Some(Timestep::Auto { fraction: x })
            }
            Value::Scalar(s) => {
                let (x, sv) = self.scalar_number(env, "timestep", s, &origin, TIME)?;
                if x <= 0.0 {
                    self.range_err("timestep", &sv, x, "positive");
                    return None;
                }
                Some(Timestep::Fixed { seconds: x })
            }
            other => {
                self.err(&origin, other.span(), "timestep expects 'auto 0.2' (a fraction of the critical step) or a time such as '1e-9 s'");
                None
            }
        }
    }
}
