//! The path's statements, one [`Stage`] each: the dispatch over statement kinds, and what they
//! share (rates, stresses, lateral controls, a written `max`).

mod fire;
mod set;

use super::*;

/// Step cap of every stage.
pub(super) const MAX_STEPS: u64 = 100_000_000;

/// A generous bound on the volumetric strain of any isotropic stage: from a very loose random
/// packing (φ = 0.35) to the densest (0.74), times 3.
pub(super) const GENERIC_MAX_EPS_V: f64 = 3.0 * 0.747_214_401_830_221; // 3 ln(0.74/0.35)

const RELAX_MAX_STEPS: f64 = 2.0e6;
/// `relax`'s default static state: the unbalanced-force ratio `⟨|F^p|⟩/⟨|f^c|⟩` of the
/// load-bearing network below this (rattlers carry no force; see `docs/engine.md`,
/// "Settling"). A vibration of energy `E_k` about equilibrium leaves resultants of order
/// `sqrt(E_k / E_el)` of the contact forces: 1e-4 matches `energy_ratio < 1e-8`.
const RELAX_UNBALANCED_FORCE: f64 = 1e-4;
/// `consolidate`'s static state, as [`RELAX_UNBALANCED_FORCE`]: 1e-3 matches
/// `energy_ratio < 1e-6`.
const CONSOLIDATE_UNBALANCED_FORCE: f64 = 1e-3;

impl Compiler {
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
        let start_phi = *phi;
        match &st.kind {
            StatementKind::Compress { rate, stop } | StatementKind::Decompress { rate, stop } => {
                let compress = matches!(st.kind, StatementKind::Compress { .. });
                let (kind, sign, word) = if compress {
                    (StageKind::Compress, 1.0, "compress")
                } else {
                    (StageKind::Decompress, -1.0, "decompress")
                };
                stage.kind = kind;
                stage.control =
                    CellControl::isotropic(self.rate(env, rate.as_ref(), sign, word)?);
                let cond = self.stop(env, stop, kind, start_phi)?;
                let target = phi_target(&cond);
                let bound = match (target, start_phi) {
                    (Some(t), Some(s)) => 3.0 * (t / s).ln().abs(),
                    _ => eps_target(&cond, "eps_v_stage")
                        .map_or(GENERIC_MAX_EPS_V, |e| 3.0 * e.abs()),
                };
                stage.max_bound = Some(MaxBound {
                    quantity: "eps_v_stage".into(),
                    value: bound,
                    max_steps: MAX_STEPS,
                });
                *phi = only_phi_target(&cond);
                stage.stop = Some(cond);
            }
            StatementKind::Relax { stop, max } => {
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
            }
            StatementKind::Quench => stage.kind = StageKind::Quench,
            StatementKind::Consolidate { target, rate } => {
                stage.kind = StageKind::Consolidate;
                let p = match target.atoms.as_slice() {
                    [ast::StopAtom::Compare {
                        quantity,
                        abs: false,
                        op: CmpOp::Reach,
                        value,
                        ..
                    }] if quantity.name == "p" => self.stress(env, "p", value)?,
                    _ => {
                        self.err_main(target.span, "consolidate takes a mean stress target")
                            .hint = Some("write 'consolidate to p = 100 kPa'".into());
                        return None;
                    }
                };
                let cap = match rate {
                    Some(r) => self.strain_rate(env, r)?,
                    None => 1.0,
                };
                stage.control = CellControl::isotropic(AxisControl::StressServo {
                    target_pa: p,
                    max_rate_per_s: cap,
                });
                stage.p_target_pa = Some(p);
                stage.stop = Some(StopCondition {
                    any: vec![stage::StopAtom::Settled {
                        p_target_pa: p,
                        rel_tol: 0.01,
                        unbalanced_force_below: CONSOLIDATE_UNBALANCED_FORCE,
                    }],
                });
                stage.max_bound = Some(MaxBound {
                    quantity: "eps_v_stage".into(),
                    value: GENERIC_MAX_EPS_V,
                    max_steps: MAX_STEPS,
                });
                *phi = None;
            }
            StatementKind::Triaxial {
                extension,
                rate,
                lateral,
                stop,
            } => {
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
            }
            StatementKind::Cyclic {
                q,
                omega,
                lateral,
                stop,
            } => {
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
            }
            StatementKind::Shear { plane, rate, stop } => {
                stage.kind = StageKind::Shear;
                if plane.name != "xz" {
                    self.err_main(plane.span, format!("simple shear in the '{}' plane is not available", plane.name))
                        .hint = Some("write 'shear simple xz' (velocity gradient ∂v_x/∂z; z is the axial direction)".into());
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
            }
            StatementKind::Set(entry) => {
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
                            Some(s) => format!(
                                "did you mean '{s}'? 'set' changes friction, kn, ks or damping"
                            ),
                            None => "'set' changes friction, kn, ks or damping".into(),
                        });
                        return None;
                    }
                });
            }
            StatementKind::Save(label) => {
                stage.kind = StageKind::Save;
                if label.value.trim().is_empty() {
                    self.err_main(label.span, "a save label cannot be empty")
                        .hint = Some("write e.g. 'save \"phi_0.6164\"'".into());
                    return None;
                }
                if saves.contains_key(&label.value) {
                    self.err_main(
                        label.span,
                        format!("the label \"{}\" is saved twice", label.value),
                    )
                    .hint = Some("give each save its own label".into());
                    return None;
                }
                saves.insert(label.value.clone(), *phi);
                stage.save_label = Some(label.value.clone());
            }
            StatementKind::Minimize { ftol, repeated } => {
                stage.kind = StageKind::Minimize;
                self.fire_repeated(*repeated)?;
                stage.fire = Some(self.fire_spec(env, st, ftol.as_ref(), None)?);
            }
            StatementKind::FindPhiJ {
                p,
                tol,
                ftol,
                repeated,
            } => {
                stage.kind = StageKind::FindPhiJ;
                self.fire_repeated(*repeated)?;
                stage.fire = Some(self.fire_spec(env, st, ftol.as_ref(), Some((p, tol)))?);
                *phi = None;
            }
        }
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
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, "rate", s, &origin, STRAIN_RATE)?;
        if x <= 0.0 {
            self.range_err("rate", &sv, x, "positive");
            return None;
        }
        Some(x)
    }

    pub(super) fn stress(&mut self, env: &Env, key: &str, s: &Scalar) -> Option<f64> {
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, key, s, &origin, STRESS)?;
        if x <= 0.0 {
            self.range_err(key, &sv, x, "positive");
            return None;
        }
        Some(x)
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

    #[test]
    fn max_bound_is_three_times_the_needed_volumetric_strain() {
        let run = ok("compress rate 2/s to phi = 0.6;");
        let m = run.stages[0].max_bound.clone().unwrap();
        // φ ∝ 1/V, so reaching 0.6 from 0.5 needs |ε_v| = ln(0.6/0.5) = 0.18232.
        assert_eq!(m.quantity, "eps_v_stage");
        assert!((m.value - 3.0 * (1.2f64).ln()).abs() < 1e-15);
        assert_eq!(m.max_steps, MAX_STEPS);
    }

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
