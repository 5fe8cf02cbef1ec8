//! The elastic-energy detector `epot_zero`: e_pot rises above / falls below 1e-6 of its
//! maximum over the stage (paper Figs. 8 and 13: the elastic energy vanishes below jamming).
//!
//! Owns: that one rule.

use super::{DetectConfig, StageView, Transition};

/// Detector id.
pub const ID: &str = "epot_zero";

/// The threshold, as a fraction of the stage's largest e_pot.
pub const RELATIVE_THRESHOLD: f64 = 1e-6;

/// e_pot crosses `1e-6 × max(e_pot)` of the stage, held for `persist` records. A stage whose
/// elastic energy is zero throughout does not fire.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let rows = view.rows();
    let max = rows.iter().map(|r| r.e_pot).fold(0.0_f64, f64::max);
    if max <= 0.0 || !max.is_finite() {
        return view.not_fired(ID);
    }
    let e: Vec<Option<f64>> = rows.iter().map(|r| Some(r.e_pot)).collect();
    view.threshold_at_records(ID, &e, RELATIVE_THRESHOLD * max, cfg.persist)
}
