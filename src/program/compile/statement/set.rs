//! `set …`: a change of the contact material during the path.

use super::*;

impl Compiler {
    /// `set key = value`: friction, kn, ks or damping, checked as in the material.
    pub(super) fn set(&mut self, env: &Env, stage: &mut Stage, entry: &ast::Entry) -> Option<()> {
        stage.kind = StageKind::Set;
        let key = entry.key.name.as_str();
        let val = Val {
            value: entry.value.clone(),
            origin: self.main.clone(),
        };
        stage.material_change = Some(match key {
            "friction" => MaterialChange::Friction {
                value: self.friction(env, &val)?,
            },
            "kn" => MaterialChange::Kn {
                n_per_m: self.set_kn(env, &val)?,
            },
            "ks" => MaterialChange::Ks {
                n_per_m: self.positive(env, "ks", &val, STIFFNESS)?,
            },
            "damping" => MaterialChange::Damping {
                damping: self.damping(env, &val)?,
            },
            other => {
                let s = closest(other, SET_KEYS.iter().copied());
                self.err_main(entry.key.span, format!("'set' cannot change '{other}'"));
                self.hint(match s {
                    Some(s) => {
                        format!("did you mean '{s}'? 'set' changes friction, kn, ks or damping")
                    }
                    None => "'set' changes friction, kn, ks or damping".into(),
                });
                return None;
            }
        });
        Some(())
    }

    /// `set kn = K`: positive, and the run's time step at most
    /// [`time_step::MAX_TIME_STEP_FRACTION`] `sqrt(m_min / K)` (the engine's check at the
    /// change).
    pub(super) fn set_kn(&mut self, env: &Env, val: &Val) -> Option<f64> {
        let kn = self.positive(env, "kn", val, STIFFNESS)?;
        let Some((m_min_kg, dt_s)) = self.time_step else {
            return Some(kn);
        };
        let bound_s = time_step::MAX_TIME_STEP_FRACTION * (m_min_kg / kn).sqrt();
        if dt_s > bound_s || kn < f64::MIN_POSITIVE {
            self.err(
                &val.origin,
                val.value.span(),
                format!(
                    "kn = {kn:e} N/m makes the run's time step {dt_s:.4e} s larger than {} \
                 sqrt(m_min/kn) = {bound_s:.4e} s",
                    time_step::MAX_TIME_STEP_FRACTION
                ),
            )
            .hint = Some(
                "start the run with the stiffest kn it will use (the time step is \
                          set from the material's kn), or use density scaling"
                    .into(),
            );
            return None;
        }
        Some(kn)
    }
}
