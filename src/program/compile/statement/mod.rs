//! The path's statements, one [`Stage`] each: the dispatch over statement kinds, and what they
//! share (rates, stresses, lateral controls, a written `max`).

mod cyclic;
mod fire;
mod isotropic;
mod relax;
mod save;
mod set;
mod shear;
mod triaxial;

use super::*;

/// Step cap of every stage.
pub(super) const MAX_STEPS: u64 = 100_000_000;

/// A generous bound on the volumetric strain of any isotropic stage: from a very loose random
/// packing (φ = 0.35) to the densest (0.74), times 3.
pub(super) const GENERIC_MAX_EPS_V: f64 = 3.0 * 0.747_214_401_830_221; // 3 ln(0.74/0.35)

impl Compiler {
    /// One statement as a stage; `phi` is the solid fraction the path has reached (when it is
    /// known) and becomes the one after the stage; `saves` gathers the run's save labels.
    pub(super) fn stage(
        &mut self,
        env: &Env,
        st: &ast::Statement,
        phi: &mut Option<f64>,
        saves: &mut Saves,
    ) -> Option<Stage> {
        let mut stage = Stage {
            kind: StageKind::Relax,
            control: CellControl::fixed(),
            stop: None,
            max_bound: None,
            p_target_pa: None,
            material_change: None,
            save_label: None,
            fire: None,
            span: self.source_span(st.span),
        };
        let s = &mut stage;
        match &st.kind {
            StatementKind::Compress { rate, stop } => {
                self.compress(env, s, phi, (rate, stop, true))
            }
            StatementKind::Decompress { rate, stop } => {
                self.compress(env, s, phi, (rate, stop, false))
            }
            StatementKind::Relax { stop, max } => self.relax(env, s, phi, (stop, max)),
            StatementKind::Quench => {
                s.kind = StageKind::Quench;
                Some(())
            }
            StatementKind::Consolidate { target, rate } => {
                self.consolidate(env, s, phi, (target, rate))
            }
            StatementKind::Triaxial {
                extension,
                rate,
                lateral,
                stop,
            } => self.triaxial(env, s, phi, (extension, rate, lateral, stop)),
            StatementKind::Cyclic {
                q,
                omega,
                gain,
                max_rate,
                lateral,
                stop,
            } => {
                let servo = self.cyclic_servo(env, gain, max_rate)?;
                self.cyclic(env, s, phi, (q, omega, lateral, stop), servo)
            }
            StatementKind::Shear { plane, rate, stop } => {
                self.shear(env, s, phi, (plane, rate, stop))
            }
            StatementKind::Set(entry) => self.set(env, s, entry),
            StatementKind::Save(label) => self.save(s, label, *phi, saves),
            StatementKind::Minimize { ftol, repeated } => {
                self.minimize(env, s, st, (ftol, repeated))
            }
            StatementKind::FindPhiJ {
                p,
                tol,
                ftol,
                repeated,
            } => self.find_phi_j(env, s, phi, st, (p, tol, ftol, repeated)),
        }?;
        if let (Some(m), Some(default)) = (&st.max, stage.max_bound.clone()) {
            stage.max_bound = Some(self.written_max(env, m, default)?);
        }
        Some(stage)
    }

    pub(super) fn rate(
        &mut self,
        env: &Env,
        s: Option<&Scalar>,
        sign: f64,
        what: &str,
    ) -> Option<AxisControl> {
        let Some(s) = s else {
            return Some(AxisControl::StrainRate { rate_per_s: sign });
        };
        let origin = self.main.clone();
        let sv = self.resolve_scalar(env, s, &origin)?;
        let x = self.number("rate", &sv, RATE)?;
        if x <= 0.0 {
            self.range_err("rate", &sv, x, "positive");
            self.hint(format!("the direction is in the statement: '{what}'; use 'compress' or 'decompress' rather than a negative rate"));
            return None;
        }
        let is_velocity = matches!(&sv.scalar, Scalar::Quantity(q) if q.unit.as_ref().is_some_and(|u| units::lookup(&u.name).is_some_and(|u| u.dimension == Dimension::Velocity)));
        Some(if is_velocity {
            AxisControl::Velocity {
                velocity_m_per_s: sign * x,
            }
        } else {
            AxisControl::StrainRate {
                rate_per_s: sign * x,
            }
        })
    }

    pub(super) fn strain_rate(&mut self, env: &Env, s: &Scalar) -> Option<f64> {
        self.positive_scalar(env, "rate", s, STRAIN_RATE)
    }

    pub(super) fn stress(&mut self, env: &Env, key: &str, s: &Scalar) -> Option<f64> {
        self.positive_scalar(env, key, s, STRESS)
    }

    pub(super) fn lateral(&mut self, env: &Env, l: &Lateral) -> Option<AxisControl> {
        Some(match l {
            Lateral::ConstantVolume(_) => AxisControl::ConstantVolume,
            Lateral::MeanHeld(_) => AxisControl::HoldMeanStress {
                max_rate_per_s: 1.0,
            },
            Lateral::Pressure(s, _) => AxisControl::StressServo {
                target_pa: self.stress(env, "p", s)?,
                max_rate_per_s: 1.0,
            },
        })
    }

    /// A written `max N steps` (the stage's step bound, its strain bound kept) or `max T` (a
    /// time bound in place of the stage's default one).
    pub(super) fn written_max(
        &mut self,
        env: &Env,
        (s, in_steps): &(Scalar, bool),
        default: MaxBound,
    ) -> Option<MaxBound> {
        let origin = self.main.clone();
        let sv = self.resolve_scalar(env, s, &origin)?;
        if *in_steps {
            let x = self.number("max", &sv, DIMLESS)?;
            let n = self.integer("max", &sv, x, 1.0, MAX_STEPS as f64)?;
            return Some(if default.quantity == "steps_stage" {
                MaxBound {
                    quantity: "steps_stage".into(),
                    value: n as f64,
                    max_steps: n,
                }
            } else {
                MaxBound {
                    max_steps: n,
                    ..default
                }
            });
        }
        let x = self.number("max", &sv, TIME)?;
        if x <= 0.0 {
            self.range_err("max", &sv, x, "positive");
            return None;
        }
        Some(MaxBound {
            quantity: "time_stage".into(),
            value: x,
            max_steps: MAX_STEPS,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::compile::tests::*;

    #[test]
    fn every_state_ended_stage_takes_a_written_max() {
        let run = ok(
            "consolidate to p = 100 kPa max 1e5 steps; compress rate 1/s until \
                      jammed max 0.5 s; relax max 2000 steps; shear simple xz rate 1/s until \
                      gamma = 10% max 300 steps;",
        );
        let b: Vec<_> = run
            .stages
            .iter()
            .map(|s| s.max_bound.clone().unwrap())
            .collect();
        // Steps: the step bound, the strain bound kept.
        assert_eq!(
            (b[0].quantity.as_str(), b[0].max_steps),
            ("eps_v_stage", 100_000)
        );
        assert_eq!(b[0].value, GENERIC_MAX_EPS_V);
        // A time: in place of the strain bound.
        assert_eq!((b[1].quantity.as_str(), b[1].value), ("time_stage", 0.5));
        assert_eq!(
            (b[2].quantity.as_str(), b[2].max_steps),
            ("steps_stage", 2000)
        );
        assert_eq!(
            (b[3].quantity.as_str(), b[3].max_steps),
            ("gamma_stage", 300)
        );
        let d = err("consolidate to p = 100 kPa max -3 s;");
        assert!(
            d.message.contains("'max' must be positive"),
            "{}",
            d.message
        );
    }
}
