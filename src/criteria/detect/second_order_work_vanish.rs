//! Second-order-work *vanishing* detectors (an extension of the criteria spec's table; paper
//! §3 and §5.1: "the W2 = 0 condition is realized almost at the same time as C* drops below 6"):
//! - `w2_micro_vanish`: in an unjamming stage, the stiffness-like signal
//!   `s_i = |W2μ_i| / |Δε_i|²` of the increment ending at record i falls below
//!   `w2_vanish_frac` × its running maximum over the stage's stressed records, held for `persist`
//!   records,
//! - `w2_macro_vanish`: the same rule on the macro form `W2`.
//!
//! Owns: that rule.

use super::crossing::{first_held_crossing, midpoints};
use super::{DetectConfig, Direction, Placement, StageView, Transition};
use crate::criteria::series::SeriesRow;

/// Detector id of the micro form.
pub const ID_MICRO: &str = "w2_micro_vanish";
/// Detector id of the macro form.
pub const ID_MACRO: &str = "w2_macro_vanish";

/// `|W2| / |Δε|²` of each record's increment within the stage (`None` at the first record,
/// where the increment is not in the stage, without a W2 value, or for a zero increment).
pub fn stiffness_signal(rows: &[SeriesRow], w2: fn(&SeriesRow) -> Option<f64>) -> Vec<Option<f64>> {
    (0..rows.len())
        .map(|i| {
            if i == 0 {
                return None;
            }
            let (a, b) = (&rows[i - 1], &rows[i]);
            let de2 = (b.eps_v - a.eps_v).powi(2)
                + (b.eps_q - a.eps_q).powi(2)
                + (b.gamma - a.gamma).powi(2);
            let w = w2(b)?;
            (de2 > 0.0 && w.is_finite()).then(|| w.abs() / de2)
        })
        .collect()
}

/// Whether each record's signal is below `frac` × the running maximum over the stressed
/// records so far, and that threshold (`None` before a stressed record).
pub fn vanished(
    rows: &[SeriesRow],
    signal: &[Option<f64>],
    frac: f64,
    p_tol_pa: f64,
) -> (Vec<bool>, Vec<Option<f64>>) {
    let mut max = 0.0_f64;
    let mut holds = Vec::with_capacity(signal.len());
    let mut thresholds = Vec::with_capacity(signal.len());
    for (r, s) in rows.iter().zip(signal) {
        if let Some(s) = *s {
            if r.p >= p_tol_pa {
                max = max.max(s);
            }
        }
        let threshold = (max > 0.0).then_some(frac * max);
        holds.push(matches!((*s, threshold), (Some(s), Some(t)) if s < t));
        thresholds.push(threshold);
    }
    (holds, thresholds)
}

/// Fraction of the way from `a` to `b` at which a signal falling through decades meets
/// `threshold`, interpolated in the logarithm; `1` when either end is not positive.
fn log_fraction(a: Option<f64>, b: f64, threshold: f64) -> f64 {
    match a {
        Some(a) if a > 0.0 && b > 0.0 && a != b => {
            ((threshold.ln() - a.ln()) / (b.ln() - a.ln())).clamp(0.0, 1.0)
        }
        _ => 1.0,
    }
}

/// Both vanishing detectors of a stage.
///
/// Why a second rule: in an isotropic decompression W2μ does not change sign at unjamming (the
/// `w2_micro` sign rule, which needs W2μ < 0, never fires there); it *vanishes*:
/// W2μ = Σ_c δf^c·δl^c is the work of the contact-force increments, and once the contacts
/// open it is the noise of a few transient contacts, orders of magnitude below its jammed value.
///
/// - `|Δε_i|² = Δε_v² + Δε_q² + Δγ²` between records i − 1 and i. W2 is quadratic in the strain
///   increment, so `s` does not depend on how far apart the records are; under a stress-controlled
///   cycle it does not dip at the reversals, where both the stress and the strain increments
///   pass through zero.
/// - The running maximum `M_i = max_{j ≤ i} s_j` is taken over increments whose end record is
///   stressed (`p ≥ p_tol`); the condition at i is `s_i < w2_vanish_frac · M_i`.
/// - Unjamming stages only: in a jamming stage (one that starts with `p < p_tol`, e.g. a
///   decompression that starts unjammed) the rows are not fired, since there is nothing stressed
///   whose work could vanish.
/// - Like `w2_micro`, a value belongs to the increment ending at its record and sits at the
///   increment's midpoint; the crossing is interpolated in `ln s` (the signal spans decades)
///   between the midpoints.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Vec<Transition> {
    [
        (
            ID_MICRO,
            (|r: &SeriesRow| r.w2_micro) as fn(&SeriesRow) -> Option<f64>,
        ),
        (ID_MACRO, |r: &SeriesRow| r.w2_macro),
    ]
    .into_iter()
    .map(|(id, w2)| detect_one(view, cfg, id, w2))
    .collect()
}

fn detect_one(
    view: &StageView,
    cfg: &DetectConfig,
    id: &str,
    w2: fn(&SeriesRow) -> Option<f64>,
) -> Transition {
    if view.direction != Direction::Unjamming {
        return view.not_fired(id);
    }
    let rows = view.rows();
    let signal = stiffness_signal(rows, w2);
    let (holds, thresholds) = vanished(rows, &signal, cfg.w2_vanish_frac, cfg.p_tol_pa);
    let Some(c) = first_held_crossing(&holds, cfg.persist) else {
        return view.not_fired(id);
    };
    let (Some(s), Some(threshold)) = (signal[c.index], thresholds[c.index]) else {
        return view.not_fired(id);
    };
    let t = log_fraction(signal[c.index - 1], s, threshold);
    let coords = midpoints(&view.coords);
    let times = midpoints(&view.times);
    let at = Placement {
        coords: &coords,
        times: &times,
    };
    view.fired_at(id, c, t, at)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::detect::{test_row, StageSeries};
    use crate::program::StageKind;

    /// A decompression of records 1e-4 apart in φ (ε_v steps of −1e-4): a linear contact
    /// network of stiffness `k` (W2μ = k Δε², so s = k) loses its contacts at φ* between records
    /// 40 and 41: from record 41 on W2μ is noise of 1e-6 k Δε², and p drops to 1 Pa.
    fn decompression(start_p_pa: f64) -> Vec<SeriesRow> {
        let k = 3.0e4;
        let de = 1.0e-4;
        (0..80)
            .map(|i| {
                let mut r = test_row(2, "decompress", 0, 0.0);
                r.step = 100 * i as u64;
                r.time = 0.01 * i as f64;
                r.phi = 0.66 - 1e-4 * i as f64;
                r.eps_v = -de * i as f64;
                let jammed = i <= 40;
                r.p = if jammed {
                    start_p_pa * (1.0 - i as f64 / 41.0)
                } else {
                    1.0
                };
                let noise = if i % 2 == 0 { 1e-6 } else { -2e-6 };
                r.w2_micro = Some(if jammed {
                    k * de * de
                } else {
                    noise * k * de * de
                });
                r.w2_macro = r.w2_micro.map(|w| 0.5 * w);
                r
            })
            .collect()
    }

    fn run(rows: &[SeriesRow], cfg: &DetectConfig) -> Vec<Transition> {
        let stage = StageSeries {
            index: 2,
            kind: StageKind::Decompress,
            rows,
        };
        detect(&StageView::new(&stage, cfg), cfg)
    }

    #[test]
    fn the_work_vanishes_at_the_increment_where_the_contacts_open() {
        let rows = decompression(2e5);
        let cfg = DetectConfig::default();
        for t in run(&rows, &cfg) {
            assert!(t.fired, "{}", t.detector);
            assert_eq!(t.direction, Direction::Unjamming);
            // The first vanished increment ends at record 41: its midpoint is φ(40.5). The
            // log interpolation between s(40) = k and s(41) = 2e-6 k at 1e-3 k lands at
            // ln(1e-3)/ln(2e-6) = 0.527 of the way from the midpoint of increment 40
            // (φ(39.5)) to that of increment 41 (φ(40.5)).
            let t_frac = (1e-3f64).ln() / (2e-6f64).ln();
            let want = 0.66 - 1e-4 * (39.5 + t_frac);
            assert!(
                (t.value.unwrap() - want).abs() < 1e-12,
                "{} at {:?}, want {want}",
                t.detector,
                t.value
            );
            assert_eq!(t.step, Some(4100));
            assert!(!t.ambiguous);
        }
    }

    #[test]
    fn record_spacing_does_not_change_the_signal() {
        // Doubling the strain increment quadruples W2 (quadratic): s is the same k.
        let mut rows = decompression(2e5);
        rows[5].eps_v = rows[4].eps_v - 2e-4;
        rows[5].w2_micro = Some(3.0e4 * 4e-8);
        let s = stiffness_signal(&rows, |r| r.w2_micro);
        assert_eq!(s[0], None);
        assert!((s[5].unwrap() - 3.0e4).abs() < 1e-6 * 3.0e4);
        assert!((s[3].unwrap() - 3.0e4).abs() < 1e-6 * 3.0e4);
    }

    #[test]
    fn a_decompression_that_starts_unjammed_does_not_fire() {
        // Starts at p = 50 Pa < p_tol = 1 kPa: a jamming-direction stage; the vanishing rule
        // is for unjamming stages only, so not even its noisy first increments fire it.
        let mut rows = decompression(2e5);
        for r in &mut rows {
            r.p = 50.0;
        }
        let cfg = DetectConfig::default();
        for t in run(&rows, &cfg) {
            assert!(!t.fired, "{}", t.detector);
            assert_eq!(t.direction, Direction::Jamming);
        }
    }

    #[test]
    fn a_vanishing_held_to_the_stage_end_or_a_larger_fraction_changes_the_answer() {
        let rows = decompression(2e5);
        // Only two vanished records, at the end of the stage: fewer than persist = 3, but held
        // until the stage ends, so they count; broken by a record that has not vanished, not.
        let short = &rows[..43];
        let cfg = DetectConfig::default();
        assert!(run(short, &cfg)
            .iter()
            .all(|t| t.fired && t.step == Some(4100)));
        let mut broken = rows[..44].to_vec();
        broken[43].w2_micro = rows[40].w2_micro;
        broken[43].w2_macro = rows[40].w2_macro;
        assert!(run(&broken, &cfg).iter().all(|t| !t.fired));
        // A drop to 0.5 of the maximum (a real stiffness loss, not a vanishing) with
        // w2_vanish_frac = 1e-3 does not fire; with 0.6 it does, at the same increment.
        let mut halved = rows.clone();
        for r in halved.iter_mut().skip(41) {
            r.w2_micro = Some(0.5 * 3.0e4 * 1e-8);
            r.w2_macro = r.w2_micro.map(|w| 0.5 * w);
        }
        assert!(run(&halved, &cfg).iter().all(|t| !t.fired));
        let loose = DetectConfig {
            w2_vanish_frac: 0.6,
            ..DetectConfig::default()
        };
        let t = run(&halved, &loose);
        assert!(t.iter().all(|t| t.fired && t.step == Some(4100)));
    }
}
