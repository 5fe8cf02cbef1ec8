//! The peak-deviator detector `q_peak`, the reference for static liquefaction (GV, paper §5.5):
//! in a shearing stage, the first held record with `dq/dε_a < 0` after `q > q_tol` (GV reaches
//! its peak at ε_a = 1.718 %, §5.5).
//!
//! The shear stress is `|q|` in triaxial stages (extension makes q negative) and `|σ_xz|` in
//! simple shear, where the spec's q does not measure the applied shear; the slope is taken
//! against the magnitude of the stage coordinate. NOTE: a slope belongs to the increment between
//! two records, so it sits at the increment's midpoint, and the zero of the slope is interpolated
//! between midpoints: for a parabolic peak this is the vertex exactly.
//!
//! Owns: that rule and the shear stress measure of the shearing detectors.

use super::crossing::{crossing_fraction, first_held_crossing, midpoints};
use super::{DetectConfig, Placement, StageKind, StageView, Transition};
use crate::criteria::series::SeriesRow;

/// Detector id.
pub const ID: &str = "q_peak";

/// The shear stress a shearing detector compares with `q_tol` (Pa): `|q|` for triaxial
/// stages, `|σ_xz|` for simple shear.
pub fn shear_stress_pa(kind: StageKind, row: &SeriesRow) -> f64 {
    match kind {
        StageKind::Shear => row.sigma_xz.abs(),
        _ => row.q.abs(),
    }
}

/// The first held decrease of the shear stress after it exceeded `q_tol`.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let rows = view.rows();
    let kind = view.stage.kind;
    let s: Vec<f64> = rows.iter().map(|r| shear_stress_pa(kind, r)).collect();
    let slope: Vec<Option<f64>> = (0..rows.len())
        .map(|i| {
            if i == 0 {
                return None;
            }
            let (a, b) = (view.coords[i - 1]?, view.coords[i]?);
            let dx = b.abs() - a.abs();
            (dx != 0.0).then(|| (s[i] - s[i - 1]) / dx)
        })
        .collect();
    let mut armed = false;
    let holds: Vec<bool> = (0..rows.len())
        .map(|i| {
            // NOTE: armed by a record before this one, so the decrease comes after q > q_tol.
            let h = armed && slope[i].is_some_and(|d| d < 0.0);
            armed |= s[i] > cfg.q_tol_pa;
            h
        })
        .collect();
    match first_held_crossing(&holds, cfg.persist) {
        Some(c) => {
            let t = crossing_fraction(slope[c.index - 1], slope[c.index], 0.0);
            let coords = midpoints(&view.coords);
            let times = midpoints(&view.times);
            view.fired_at(
                ID,
                c,
                t,
                Placement {
                    coords: &coords,
                    times: &times,
                },
            )
        }
        None => view.not_fired(ID),
    }
}
