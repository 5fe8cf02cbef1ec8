//! The non-rattler detector `nonrattler_0.83`: the fraction of particles with at least four
//! contacts, `f_NR = N_4 / N`, crosses 0.83 (Bi et al., paper §2.4).
//!
//! Owns: that one rule.

use super::{DetectConfig, StageView, Transition};

/// Detector id.
pub const ID: &str = "nonrattler_0.83";

/// The critical non-rattler fraction of Bi et al.
pub const F_NR_CRITICAL: f64 = 0.83;

/// `f_NR` crosses 0.83, held for `persist` records.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let f: Vec<Option<f64>> = view
        .rows()
        .iter()
        .map(|r| Some(r.nonrattler_fraction))
        .collect();
    view.threshold_at_records(ID, &f, F_NR_CRITICAL, cfg.persist)
}
