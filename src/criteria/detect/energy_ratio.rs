//! The energy-based detector `energy_ratio` (paper §2.5): in a decompression stage, the first
//! crossing of its `e_kin / e_pot` branch with the branch of the last compression stage before
//! it, both taken as functions of φ.
//!
//! The compression branch is interpolated linearly in `ln(e_kin/e_pot)` against φ (the ratio
//! spans decades) at each decompression record inside its φ range; the crossing is where the
//! difference of the logarithms changes sign, held for `persist` records, interpolated linearly
//! in φ. Records with a null or zero ratio have no logarithm and count as not crossed. A second
//! held sign change (back, or again) flags the row ambiguous.
//!
//! Owns: that rule and the branch interpolation.

use super::crossing::{crossing_fraction, first_held_crossing, held_run_starts};
use super::{DetectConfig, StageSeries, StageView, Transition};

/// Detector id.
pub const ID: &str = "energy_ratio";

/// One branch of `ln(e_kin/e_pot)` against φ, sorted in φ.
#[derive(Clone, Debug)]
pub struct Branch {
    points: Vec<(f64, f64)>,
}

impl Branch {
    /// The branch of a stage: `(φ, ln ratio)` of every record with a positive finite ratio.
    pub fn of(stage: &StageSeries) -> Branch {
        let mut points: Vec<(f64, f64)> = stage
            .rows
            .iter()
            .filter_map(|r| match r.energy_ratio {
                Some(e) if e > 0.0 && e.is_finite() && r.phi.is_finite() => Some((r.phi, e.ln())),
                _ => None,
            })
            .collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        Branch { points }
    }

    /// `ln ratio` at φ, linearly interpolated; `None` outside the branch's φ range.
    pub fn ln_ratio_at(&self, phi: f64) -> Option<f64> {
        let pts = &self.points;
        if pts.len() < 2 || phi < pts[0].0 || phi > pts[pts.len() - 1].0 {
            return None;
        }
        let k = pts.partition_point(|p| p.0 < phi).clamp(1, pts.len() - 1);
        let (a, b) = (pts[k - 1], pts[k]);
        if b.0 == a.0 {
            return Some(b.1);
        }
        Some(a.1 + (phi - a.0) / (b.0 - a.0) * (b.1 - a.1))
    }
}

/// The decompression branch against the last compression before it (`None`: not fired).
pub fn detect(
    view: &StageView,
    compression: Option<&StageSeries>,
    cfg: &DetectConfig,
) -> Transition {
    let Some(compression) = compression else {
        return view.not_fired(ID);
    };
    let branch = Branch::of(compression);
    let d: Vec<Option<f64>> = view
        .rows()
        .iter()
        .map(|r| match r.energy_ratio {
            Some(e) if e > 0.0 && e.is_finite() => Some(e.ln() - branch.ln_ratio_at(r.phi)?),
            _ => None,
        })
        .collect();
    let Some(start_sign) = d.iter().flatten().find(|x| **x != 0.0).map(|x| x.signum()) else {
        return view.not_fired(ID);
    };
    let away: Vec<bool> = d
        .iter()
        .map(|x| x.is_some_and(|x| x != 0.0 && x.signum() != start_sign))
        .collect();
    let back: Vec<bool> = d
        .iter()
        .map(|x| x.is_some_and(|x| x != 0.0 && x.signum() == start_sign))
        .collect();
    let Some(mut c) = first_held_crossing(&away, cfg.persist) else {
        return view.not_fired(ID);
    };
    let crosses_back = held_run_starts(&back, cfg.persist)
        .into_iter()
        .any(|i| i > c.index);
    c.ambiguous |= crosses_back;
    let t = crossing_fraction(d[c.index - 1], d[c.index], 0.0);
    view.fired_at(ID, c, t, view.at_records())
}
