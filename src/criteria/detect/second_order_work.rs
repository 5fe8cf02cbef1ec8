//! Second-order-work detectors by the sign of W2 (paper §3, Eqs. 1–2; criteria spec):
//! - `w2_micro`: unjamming, W2μ drops below zero and stays; jamming (a stage that starts with
//!   W2μ ≡ 0 because nothing touches), W2μ rises above zero and stays,
//! - `w2_macro`: the same rule on the macro form `W2 = (dε_v dp + dε_q dq) V`.
//!
//! Owns: that rule and its defaults. May not touch: how W2 is computed.

use super::crossing::{crossing_fraction, midpoints, HeldCrossing};
use super::{DetectConfig, Direction, Placement, StageKind, StageView, Transition};
use crate::criteria::series::SeriesRow;

/// Detector id of the micro form.
pub const ID_MICRO: &str = "w2_micro";
/// Detector id of the macro form.
pub const ID_MACRO: &str = "w2_macro";

/// Default `w2_hold` in φ and strain stages: 1e-3 (0.1 % strain, or 0.001 in φ).
pub const DEFAULT_HOLD: f64 = 1e-3;
/// Default `w2_hold` in cyclic stages: 0.05 cycles.
pub const DEFAULT_HOLD_CYCLES: f64 = 0.05;
/// Default `w2_noise`: increments below 0.1 × the stage's median `|δσ|` are noise.
pub const DEFAULT_NOISE: f64 = 0.1;

/// Both second-order-work detectors of a stage.
///
/// "Stays" is measured in the stage coordinate, not in records: the sign must hold over
/// `w2_hold` of it (a φ, a strain, or `w2_hold` in cycles for a cyclic stage). Only
/// significant increments count either way: an increment whose `|δσ|` (Frobenius norm of the
/// increment of the stress tensor) is below `w2_noise` × the stage's median `|δσ|` — a stress
/// reversal in a cyclic stage, the noise of a flowing sample — neither confirms nor breaks a
/// held sign. The reported point is the first increment of the first held run, interpolated
/// at the zero of W2 between it and the increment before it; more held runs make it
/// ambiguous.
///
/// NOTE: W2 belongs to the increment ending at its record, so its value sits at the midpoint of
/// the increment. Under constant volume `w2_macro = V dq dε_q` and so fires at the peak of q;
/// that is the criterion's behaviour, reported as it is.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Vec<Transition> {
    let rows = view.rows();
    let significant = significant_increments(rows, cfg.w2_noise);
    let hold = hold_extent(view.stage.kind, cfg);
    let micro: Vec<Option<f64>> = increments(rows, |r| r.w2_micro);
    let macro_: Vec<Option<f64>> = increments(rows, |r| r.w2_macro);
    vec![
        sign_rule(view, ID_MICRO, &micro, &significant, hold),
        sign_rule(view, ID_MACRO, &macro_, &significant, hold),
    ]
}

/// `w2_hold` in the units of the stage's coordinate: φ, `eps_a_stage` in %, γ, or cycles.
pub fn hold_extent(kind: StageKind, cfg: &DetectConfig) -> f64 {
    match kind {
        StageKind::Cyclic => cfg.w2_hold_cycles,
        StageKind::Triaxial => 100.0 * cfg.w2_hold,
        _ => cfg.w2_hold,
    }
}

/// The column's value for each increment ending at a record; `None` at the stage's first
/// record (increments never span a stage boundary, whatever its column holds).
fn increments(rows: &[SeriesRow], f: fn(&SeriesRow) -> Option<f64>) -> Vec<Option<f64>> {
    rows.iter()
        .enumerate()
        .map(|(i, r)| if i == 0 { None } else { f(r) })
        .collect()
}

/// `|δσ|` between two rows: the Frobenius norm of the increment of the symmetric stress
/// tensor (Pa).
pub fn stress_increment_pa(a: &SeriesRow, b: &SeriesRow) -> f64 {
    let d = |x: f64, y: f64| y - x;
    let diag = [
        d(a.sigma_xx, b.sigma_xx),
        d(a.sigma_yy, b.sigma_yy),
        d(a.sigma_zz, b.sigma_zz),
    ];
    let off = [
        d(a.sigma_xy, b.sigma_xy),
        d(a.sigma_yz, b.sigma_yz),
        d(a.sigma_xz, b.sigma_xz),
    ];
    (diag.iter().map(|x| x * x).sum::<f64>() + 2.0 * off.iter().map(|x| x * x).sum::<f64>()).sqrt()
}

/// For each record, whether the increment ending there is significant: `|δσ| > 0` and at
/// least `noise` × the median `|δσ|` of the stage's increments. Entry 0 is false.
pub fn significant_increments(rows: &[SeriesRow], noise: f64) -> Vec<bool> {
    let ds: Vec<f64> = (1..rows.len())
        .map(|i| stress_increment_pa(&rows[i - 1], &rows[i]))
        .collect();
    let mut sorted: Vec<f64> = ds.iter().copied().filter(|x| x.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let median = match sorted.len() {
        0 => 0.0,
        n if n % 2 == 1 => sorted[n / 2],
        n => 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]),
    };
    std::iter::once(false)
        .chain(ds.iter().map(|&x| x > 0.0 && x >= noise * median))
        .collect()
}

/// The sign rule on one W2 column: runs of significant increments with the stage's sign
/// (negative when unjamming, positive when jamming), insignificant ones skipped; a run is
/// held when its significant increments span at least `hold` of the coordinate (midpoints).
fn sign_rule(
    view: &StageView,
    id: &str,
    w2: &[Option<f64>],
    significant: &[bool],
    hold: f64,
) -> Transition {
    let mid = midpoints(&view.coords);
    let wanted = |w: f64| match view.direction {
        Direction::Unjamming => w < 0.0,
        Direction::Jamming => w > 0.0,
    };
    let mut held: Vec<usize> = Vec::new();
    let mut run: Option<(usize, f64)> = None; // first increment of the run, its coordinate
    for i in 1..w2.len() {
        let (Some(w), true) = (w2[i], significant[i]) else {
            continue;
        };
        if !wanted(w) {
            run = None;
            continue;
        }
        let Some(x) = mid[i] else { continue };
        let (start, x0) = *run.get_or_insert((i, x));
        if (x - x0).abs() >= hold && held.last() != Some(&start) {
            held.push(start);
        }
    }
    let Some(&index) = held.first() else {
        return view.not_fired(id);
    };
    let times = midpoints(&view.times);
    let t = crossing_fraction(w2[index - 1], w2[index], 0.0);
    let c = HeldCrossing {
        index,
        ambiguous: held.len() > 1,
    };
    let at = Placement {
        coords: &mid,
        times: &times,
    };
    view.fired_at(id, c, t, at)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::detect::{split_stages, test_row};
    use std::f64::consts::PI;

    /// One stage of `kind` whose record i sits at coordinate `x[i]` (φ, ε_a in %, or cycles),
    /// with the axisymmetric stress (p, q) and the W2 of the increment ending there (both
    /// forms the same). Stressed records carry a static network (`energy_ratio` 1e-6).
    fn stage(kind: &str, x: &[f64], p: &[f64], q: &[f64], w2: &[f64]) -> Vec<SeriesRow> {
        (0..x.len())
            .map(|i| {
                let mut r = test_row(0, kind, 100 * i as u64, 0.62);
                match kind {
                    "triaxial" => r.eps_a_stage = x[i] / 100.0,
                    "cyclic" => r.cycle = Some(x[i]),
                    _ => r.phi = x[i],
                }
                (r.p, r.q) = (p[i], q[i]);
                r.sigma_zz = p[i] + 2.0 * q[i] / 3.0;
                r.sigma_xx = p[i] - q[i] / 3.0;
                r.sigma_yy = r.sigma_xx;
                r.w2_micro = (i > 0).then_some(w2[i]);
                r.w2_macro = r.w2_micro;
                if p[i] > 0.0 {
                    r.e_pot = 1.0;
                    r.energy_ratio = Some(1e-6);
                }
                r
            })
            .collect()
    }

    fn micro(rows: &[SeriesRow], cfg: &DetectConfig) -> Transition {
        let stages = split_stages(rows).unwrap();
        let view = StageView::new(&stages[0], cfg);
        detect(&view, cfg).remove(0)
    }

    /// A triaxial stage at ε_a = 0, 0.01, … % (n records) under p = 50 kPa, q rising by 1 kPa
    /// per record: every increment equally significant.
    fn triaxial(n: usize, w2: impl Fn(f64) -> f64) -> Vec<SeriesRow> {
        let x: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
        let q: Vec<f64> = (0..n).map(|i| 1e3 * i as f64).collect();
        let w: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 {
                    0.0
                } else {
                    w2(0.5 * (x[i - 1] + x[i]))
                }
            })
            .collect();
        stage("triaxial", &x, &vec![5e4; n], &q, &w)
    }

    #[test]
    fn a_stable_cycle_whose_sign_flips_only_at_reversals_does_not_fire() {
        // q = q_a sin 2πc and ε_q = (q_a/E) sin(2πc − δ), δ = 0.25 rad of hysteresis: W2 =
        // V dq dε_q < 0 only within δ/2π = 0.040 cycles after each reversal, where q turns.
        // Four cycles recorded every 0.005 cycles.
        let (qa, delta) = (1e4, 0.25);
        let n = 801;
        let c: Vec<f64> = (0..n).map(|i| 0.005 * i as f64).collect();
        let q: Vec<f64> = c.iter().map(|c| qa * (2.0 * PI * c).sin()).collect();
        let e: Vec<f64> = c
            .iter()
            .map(|c| 1e-4 * (2.0 * PI * c - delta).sin())
            .collect();
        let w2: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 {
                    0.0
                } else {
                    1e-6 * (q[i] - q[i - 1]) * (e[i] - e[i - 1])
                }
            })
            .collect();
        let rows = stage("cyclic", &c, &vec![5e4; n], &q, &w2);
        assert!(w2.iter().any(|&w| w < 0.0));
        let cfg = DetectConfig::default();
        assert!(!micro(&rows, &cfg).fired);
        // The hold is what tells the reversals from a run-out: held over a tenth of it, the
        // same series fires at its first reversal.
        let short = DetectConfig {
            w2_hold_cycles: 0.005,
            ..cfg
        };
        let t = micro(&rows, &short);
        assert!(t.fired && t.ambiguous, "{t:?}");
        assert!((t.value.unwrap() - 0.25).abs() < 0.01, "{t:?}");
    }

    #[test]
    fn a_true_sign_change_held_over_w2_hold_fires_at_its_zero() {
        // W2 = K (x* − m) on the increment with midpoint m: positive, then negative for good
        // from x* = 1.234 % on; the zero is interpolated between midpoints.
        let x_star = 1.234;
        let rows = triaxial(301, |m| 1e-6 * (x_star - m));
        let t = micro(&rows, &DetectConfig::default());
        assert!(t.fired && !t.ambiguous, "{t:?}");
        assert!((t.value.unwrap() - x_star).abs() < 1e-9, "{:?}", t.value);
        assert_eq!(t.step, Some(12400));
    }

    #[test]
    fn a_flow_with_a_noisy_sign_fires_only_where_the_sign_holds() {
        // Positive to 1 %, then a sign that flips in runs of 1 to 5 increments (shorter than
        // w2_hold = 0.1 % = 10 increments) up to 2 %, then negative for good. One increment
        // inside the held run has the wrong sign but a stress increment of 1 % of the median:
        // noise, it neither breaks nor confirms the run.
        let pattern = [
            -1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 1.0,
        ];
        let sign = |m: f64| -> f64 {
            if m < 1.0 || (1.99..2.0).contains(&m) {
                1.0
            } else if m < 2.0 {
                pattern[((m - 1.0) / 0.01) as usize % pattern.len()]
            } else {
                -1.0
            }
        };
        let mut rows = triaxial(401, |m| 1e-6 * sign(m));
        // Increment ending at record 206 (midpoint 2.055 %): positive, |δσ| 10 Pa.
        for r in &mut rows[206..] {
            r.q -= 990.0;
            r.sigma_zz -= 2.0 * 990.0 / 3.0;
            r.sigma_xx += 990.0 / 3.0;
            r.sigma_yy = r.sigma_xx;
        }
        rows[206].w2_micro = Some(1e-6);
        let t = micro(&rows, &DetectConfig::default());
        assert!(t.fired, "{t:?}");
        // The held run starts at the increment with midpoint 2.005 %, after a positive one at
        // 1.995 %: the zero is half-way, at 2.0 %.
        assert!((t.value.unwrap() - 2.0).abs() < 1e-9, "{:?}", t.value);
        assert!(!t.ambiguous);
        // Counted as significant, the wrong-signed increment breaks the run, which restarts
        // after it (2.065 %) and the same series still fires, later.
        let strict = DetectConfig {
            w2_noise: 0.0,
            ..DetectConfig::default()
        };
        let t = micro(&rows, &strict);
        assert!((t.value.unwrap() - 2.06).abs() < 1e-9, "{:?}", t.value);
    }

    #[test]
    fn shear_jamming_from_no_work_to_positive_fires() {
        // Nothing touches until ε_a = 1.5 %: p = q = 0, W2 ≡ 0. Then the network forms: p, q
        // and W2 = K (m − 1.5) rise.
        let n = 301;
        let x: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
        let up = |x: f64| (x - 1.5).max(0.0);
        let p: Vec<f64> = x.iter().map(|&x| 1e5 * up(x)).collect();
        let q: Vec<f64> = x.iter().map(|&x| 5e4 * up(x)).collect();
        let w2: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 {
                    0.0
                } else {
                    1e-6 * up(0.5 * (x[i - 1] + x[i]))
                }
            })
            .collect();
        let rows = stage("triaxial", &x, &p, &q, &w2);
        let cfg = DetectConfig::default();
        assert_eq!(
            StageView::new(&split_stages(&rows).unwrap()[0], &cfg).direction,
            Direction::Jamming
        );
        let t = micro(&rows, &cfg);
        assert!(t.fired && !t.ambiguous, "{t:?}");
        // Between the last increment without work (midpoint 1.495 %) and the first with it.
        let v = t.value.unwrap();
        assert!((1.495 - 1e-9..=1.505).contains(&v), "{v}");
    }
}
