//! The yield-stress detector `yield_stress` (paper §2.2): in a shearing stage, the shear stress
//! rises above `q_tol` together with p above `p_tol` (jamming), or falls below `q_tol` together
//! with p below `p_tol` (unjamming).
//!
//! The shear stress is that of [`super::q_peak::shear_stress_pa`]. The crossing point is where
//! the later of the two stresses crosses its threshold between the two records (each
//! interpolated linearly).
//!
//! Owns: that rule.

use super::crossing::{crossing_fraction, first_held_crossing};
use super::q_peak::shear_stress_pa;
use super::{DetectConfig, Sense, StageView, Transition};

/// Detector id.
pub const ID: &str = "yield_stress";

/// Shear stress and mean stress both past their thresholds, held for `persist` records.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let rows = view.rows();
    let kind = view.stage.kind;
    let sense = Sense::of(view.direction);
    let q: Vec<f64> = rows.iter().map(|r| shear_stress_pa(kind, r)).collect();
    let p: Vec<f64> = rows.iter().map(|r| r.p).collect();
    let past_q = |i: usize| sense.holds(q[i], cfg.q_tol_pa);
    let past_p = |i: usize| sense.holds(p[i], cfg.p_tol_pa);
    let holds: Vec<bool> = (0..rows.len()).map(|i| past_q(i) && past_p(i)).collect();
    match first_held_crossing(&holds, cfg.persist) {
        Some(c) => {
            let i = c.index;
            let mut t: f64 = 0.0;
            if !past_q(i - 1) {
                t = t.max(crossing_fraction(Some(q[i - 1]), Some(q[i]), cfg.q_tol_pa));
            }
            if !past_p(i - 1) {
                t = t.max(crossing_fraction(Some(p[i - 1]), Some(p[i]), cfg.p_tol_pa));
            }
            view.fired_at(ID, c, t, view.at_records())
        }
        None => view.not_fired(ID),
    }
}
