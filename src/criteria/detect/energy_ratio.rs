//! The energy-based detector `energy_ratio` (paper §2.5): in a decompression stage, the
//! crossing of its `e_kin / e_pot` branch with the branch of the last compression stage before
//! it, both taken as functions of φ.
//!
//! Owns: that rule and the branch interpolation.

use super::crossing::{crossing_fraction, lerp};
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

/// Index of the first `side` record after the last run of at least `persist` consecutive
/// `other` records (a run may start at the stage's first record); `None` without such a run.
pub fn after_last_held_run(side: &[bool], other: &[bool], persist: usize) -> Option<usize> {
    let persist = persist.max(1);
    let mut last_end = None;
    let mut run = 0;
    for (i, &o) in other.iter().enumerate() {
        run = if o { run + 1 } else { 0 };
        if run >= persist {
            last_end = Some(i);
        }
    }
    let e = last_end?;
    (e + 1..side.len()).find(|&i| side[i])
}

/// The decompression branch against the last compression before it (`None`: not fired).
///
/// The compression branch is interpolated linearly in `ln(e_kin/e_pot)` against φ (the ratio
/// spans decades) at each decompression record inside its φ range; `d = ln R_dec − ln R_comp`.
/// Records with a null or zero ratio (e_pot = 0 once unjammed), or outside the compression's φ
/// range, have no side; the rule below runs on the records that have one, in order.
///
/// NOTE (an extension of the spec's "first crossing", criteria spec "Detectors"): the reported
/// crossing is the *final* one, where the decompression branch goes over to the side it ends
/// on for good. Both branches are noisy in the jammed state: each rearrangement of the packing
/// releases a burst of kinetic energy, and in the quick GI runs `d` swings by ±2–5 (factors of
/// 10–100 in the ratio) over runs of several records from the very start of the decompression,
/// so the first held sign change fired 0.005–0.011 in φ before unjamming, at a burst. At
/// unjamming `d` jumps by about +10 and stays there. The rule:
/// - the end side is the sign of `d` held over the stage's last `persist` records (otherwise
///   not fired: the stage ends undecided);
/// - the crossing is the first end-side record after the last held run (`persist` records) of
///   the other side, interpolated linearly in φ where `d` passes through zero between it and
///   the record with a side before it; shorter blips of
///   the other side after it do not count (as in every held rule);
/// - without a held run of the other side there was no crossing (not fired);
/// - an earlier held run of the end side (the branches crossed before and came back) flags the
///   row ambiguous.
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
    // The records with a side (a ratio, inside the compression's φ range, d ≠ 0): unjammed
    // records often have none (e_pot = 0), so the rule runs on these alone.
    let valued: Vec<(usize, f64)> = d
        .iter()
        .enumerate()
        .filter_map(|(i, x)| x.filter(|x| *x != 0.0).map(|x| (i, x)))
        .collect();
    let persist = cfg.persist.max(1);
    if valued.len() < persist {
        return view.not_fired(ID);
    }
    let end_sign = valued[valued.len() - 1].1.signum();
    let same: Vec<bool> = valued.iter().map(|v| v.1.signum() == end_sign).collect();
    let other: Vec<bool> = same.iter().map(|s| !s).collect();
    if !same[valued.len() - persist..].iter().all(|&h| h) {
        return view.not_fired(ID);
    }
    let Some(k) = after_last_held_run(&same, &other, persist) else {
        return view.not_fired(ID);
    };
    let ambiguous = (0..k).any(|j| j + persist <= k && same[j..j + persist].iter().all(|&h| h));
    let ((a, da), (b, db)) = (valued[k - 1], valued[k]);
    let t = crossing_fraction(Some(da), Some(db), 0.0);
    let (coords, times) = (&view.coords, &view.times);
    Transition {
        fired: true,
        ambiguous,
        value: lerp(coords[a], coords[b], t).or(coords[b]),
        step: Some(view.rows()[b].step),
        time: lerp(times[a], times[b], t).or(times[b]),
        ..view.not_fired(ID)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::detect::{detect_run, split_stages, test_row, Direction};
    use crate::criteria::series::SeriesRow;

    /// A compression branch `ln R_c = −7 − 50 (φ − 0.66)` recorded from 0.64 to 0.67, then a
    /// decompression from 0.67 whose jammed part has the compression's ratio times bursts of
    /// kinetic energy (factors e^±2.5 over runs of 4–7 records, as in the quick GI runs), and
    /// which unjams at φ* = 0.65573: there `ln R_d` jumps to `ln R_c + 10` (free flight).
    fn gi_like(phi_star: f64) -> Vec<SeriesRow> {
        let ln_rc = |phi: f64| -7.0 - 50.0 * (phi - 0.66);
        let mut rows: Vec<SeriesRow> = (0..301)
            .map(|i| {
                let mut r = test_row(0, "compress", i, 0.64 + 1e-4 * i as f64);
                r.p = if r.phi > phi_star { 1e5 } else { 0.0 };
                r.energy_ratio = Some(ln_rc(r.phi).exp());
                r
            })
            .collect();
        // The bursts: d = −2.5 for records 1–14, +2.5 for 15–21, −2.5 from 22 to unjamming.
        for i in 0..200u64 {
            let phi = 0.67 - 1e-4 * i as f64;
            let mut r = test_row(1, "decompress", 301 + i, phi);
            let jammed = phi > phi_star;
            r.p = if jammed { 1e5 } else { 0.5 };
            let d = match i {
                _ if !jammed => 10.0,
                0 => 0.0,
                1..=14 => -2.5,
                15..=21 => 2.5,
                _ => -2.5,
            };
            // Once unjammed, every third record has no elastic energy: no ratio.
            r.energy_ratio = (jammed || i % 3 != 0).then(|| (ln_rc(phi) + d).exp());
            rows.push(r);
        }
        rows
    }

    fn energy_row(rows: &[SeriesRow]) -> Transition {
        let stages = split_stages(rows).unwrap();
        detect_run(&stages, &DetectConfig::default())
            .into_iter()
            .find(|t| t.stage == 1 && t.detector == ID)
            .unwrap()
    }

    #[test]
    fn a_burst_at_the_start_of_a_decompression_is_not_the_crossing() {
        // φ* falls between records 1e-4 apart: the last jammed record (d = −2.5) is at
        // 0.6558 and the first unjammed (d = +10) at 0.6557; d passes through zero 2.5/12.5 of
        // the way. The first held sign change (records 15–21, the burst at φ = 0.6685) was what
        // the first-crossing rule reported; it is earlier and flags the row ambiguous.
        let phi_star = 0.65573;
        let e = energy_row(&gi_like(phi_star));
        assert!(e.fired);
        assert_eq!(e.direction, Direction::Unjamming);
        let want = 0.6558 - 1e-4 * 2.5 / 12.5;
        assert!(
            (e.value.unwrap() - want).abs() < 1e-9,
            "{:?} want {want}",
            e.value
        );
        assert!(e.ambiguous);
    }

    #[test]
    fn a_stage_that_ends_undecided_or_never_crosses_does_not_fire() {
        let phi_star = 0.65573;
        // Cut in the middle of the burst (records 15–21 on the + side): the stage ends at
        // record 16, its last three records (14, 15, 16) are not on one side: undecided.
        let rows = gi_like(phi_star);
        let cut: Vec<SeriesRow> = rows[..301 + 17].to_vec();
        assert!(!energy_row(&cut).fired, "only two + records at the end");
        // A decompression entirely on one side of the compression branch: no crossing.
        let mut one_side = rows.clone();
        for r in one_side.iter_mut().filter(|r| r.stage == 1) {
            r.energy_ratio = r.energy_ratio.map(|e| e * (-3.0f64).exp());
        }
        for r in one_side.iter_mut().filter(|r| r.stage == 1 && r.p < 1.0) {
            r.energy_ratio = Some((-7.0 - 50.0 * (r.phi - 0.66) - 1.0f64).exp());
        }
        assert!(!energy_row(&one_side).fired);
    }
}
