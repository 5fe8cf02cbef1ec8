//! The stress reference detector `stress`: p rises above / falls below `p_tol` ("nil stress",
//! the stress–strain column of the paper's Table 3 for GI–GIV, §2.2–2.3).
//!
//! Owns: that one rule. It is also what the `jammed` / `unjammed` stop conditions mean.

use super::{DetectConfig, StageView, Transition};

/// Detector id.
pub const ID: &str = "stress";

/// The mean stress p crosses `p_tol`, held for `persist` records, interpolated linearly in p.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let p: Vec<Option<f64>> = view.rows().iter().map(|r| Some(r.p)).collect();
    view.threshold_at_records(ID, &p, cfg.p_tol_pa, cfg.persist)
}
