//! Second-order-work detectors (paper §3, Eqs. 1–2):
//! - `w2_micro`: the normalised micro work `w2_micro_norm = W2μ / Σ_c |δf^c||δl^c|` rises above
//!   `+w_tol` (jamming) / falls below `−w_tol` (unjamming),
//! - `w2_macro`: the same rule on `w2_macro_norm = W2 / Σ |dε||dσ| V`.
//!
//! NOTE: W2 belongs to the increment ending at its record, so its value sits at the midpoint of
//! the increment: the crossing is interpolated between midpoints `(x_{i−1} + x_i)/2` (coordinate
//! and time), not between records. Under constant volume `w2_macro = V dq dε_q` and so fires at
//! the peak of q; that is the criterion's behaviour, reported as it is.
//!
//! Owns: those two rules.

use super::crossing::midpoints;
use super::{DetectConfig, Placement, Sense, StageView, Transition};

/// Detector id of the micro form.
pub const ID_MICRO: &str = "w2_micro";
/// Detector id of the macro form.
pub const ID_MACRO: &str = "w2_macro";

/// Both second-order-work detectors of a stage.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Vec<Transition> {
    let rows = view.rows();
    let coords = midpoints(&view.coords);
    let times = midpoints(&view.times);
    let at = Placement {
        coords: &coords,
        times: &times,
    };
    let (threshold, sense) = match Sense::of(view.direction) {
        Sense::Above => (cfg.w_tol, Sense::Above),
        Sense::Below => (-cfg.w_tol, Sense::Below),
    };
    // NOTE: the first record of a stage has no increment inside the stage (increments never
    // span a stage boundary), whatever its column holds.
    let signal = |f: fn(&crate::criteria::series::SeriesRow) -> Option<f64>| -> Vec<Option<f64>> {
        rows.iter()
            .enumerate()
            .map(|(i, r)| if i == 0 { None } else { f(r) })
            .collect()
    };
    let micro = signal(|r| r.w2_micro_norm);
    let macro_ = signal(|r| r.w2_macro_norm);
    vec![
        view.threshold(ID_MICRO, &micro, threshold, sense, cfg.persist, at),
        view.threshold(ID_MACRO, &macro_, threshold, sense, cfg.persist, at),
    ]
}
