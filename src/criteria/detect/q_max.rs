//! The maximum-deviator detector `q_max`, GV's reference in Table 3 (criteria spec): in a
//! shearing stage, where the shear stress is largest, provided that it later falls below half of
//! that maximum — a peak followed by a collapse, as in static liquefaction (GV, paper §5.5,
//! peak at ε_a = 1.718 %). It is the "peak deviator stress" of an undrained test as it is read
//! off the curve.
//!
//! Owns: that rule. The shear stress is [`super::q_peak::shear_stress_pa`].

use super::crossing::lerp;
use super::q_peak::shear_stress_pa;
use super::{DetectConfig, StageView, Transition};

/// Detector id.
pub const ID: &str = "q_max";

/// The largest shear stress of the stage, when a collapse to below half of it follows.
///
/// Why beside `q_peak`: the spec's `q_peak` is the *first* held decrease of q. On a smooth curve
/// the two coincide; on a small sample's curve, whose q after its first yield runs along a noisy
/// plateau before it collapses, `q_peak` fires at the start of the plateau and `q_max` at its
/// top (docs/reproduction.md, "What agrees, and each remaining difference").
///
/// Placement: the vertex of the parabola through the largest record and its two neighbours, in
/// the stage coordinate, clamped to their interval (for a parabolic peak, the vertex exactly);
/// the time is interpolated linearly in the coordinate. Not fired when the maximum is not above
/// `q_tol` or the shear stress never falls below half of it afterwards (a curve that hardens to
/// the end of the stage, or a peak without a collapse). Ambiguous when another hump comes
/// within `q_tol` of the top: a record at least `max − q_tol` beyond a record below it, on
/// either side of the largest (a plateau with rivals for its top; a smooth peak has none).
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let rows = view.rows();
    let kind = view.stage.kind;
    let s: Vec<f64> = rows.iter().map(|r| shear_stress_pa(kind, r)).collect();
    // The first of equal maxima, over the finite values.
    let mut best: Option<usize> = None;
    for (i, &x) in s.iter().enumerate() {
        if x.is_finite() && best.is_none_or(|b| x > s[b]) {
            best = Some(i);
        }
    }
    let Some(k) = best else {
        return view.not_fired(ID);
    };
    let max = s[k];
    if !(max > cfg.q_tol_pa && s[k + 1..].iter().any(|&x| x < 0.5 * max)) {
        return view.not_fired(ID);
    }
    let near_top = max - cfg.q_tol_pa;
    let ambiguous = rival(s[..k].iter().rev(), near_top) || rival(s[k + 1..].iter(), near_top);
    let (value, time) = vertex(&view.coords, &view.times, &s, k);
    Transition {
        fired: true,
        ambiguous,
        value,
        step: Some(rows[k].step),
        time,
        ..view.not_fired(ID)
    }
}

/// Whether, walking away from the top along `side`, the shear stress comes back to `near_top`
/// after it has been below it.
fn rival<'a>(side: impl Iterator<Item = &'a f64>, near_top: f64) -> bool {
    let mut dipped = false;
    for &x in side {
        dipped |= x < near_top;
        if dipped && x >= near_top {
            return true;
        }
    }
    false
}

/// The vertex of the parabola through entries `k − 1`, `k`, `k + 1` of `(x, y)`, clamped to
/// `[x_{k−1}, x_{k+1}]`, and the time there, linear in x between the entries; entry k itself
/// at the ends of the stage, without a coordinate beside it, or where the three are collinear.
fn vertex(x: &[Option<f64>], t: &[Option<f64>], y: &[f64], k: usize) -> (Option<f64>, Option<f64>) {
    let own = (x[k], t[k]);
    if k == 0 || k + 1 >= y.len() {
        return own;
    }
    let (Some(xa), Some(xk), Some(xb)) = (x[k - 1], x[k], x[k + 1]) else {
        return own;
    };
    let (ya, yk, yb) = (y[k - 1], y[k], y[k + 1]);
    let (da, db) = (xk - xa, xk - xb);
    let den = da * (yk - yb) - db * (yk - ya);
    if !(den != 0.0 && den.is_finite()) {
        return own;
    }
    let xv = xk - 0.5 * (da * da * (yk - yb) - db * db * (yk - ya)) / den;
    let (lo, hi) = (xa.min(xb), xa.max(xb));
    let xv = xv.clamp(lo, hi);
    // The time, linear in x on the side of k where the vertex lies.
    let (x1, t1) = if (xv - xk) * (xa - xk) > 0.0 {
        (xa, t[k - 1])
    } else {
        (xb, t[k + 1])
    };
    let time = if x1 != xk {
        lerp(t[k], t1, (xv - xk) / (x1 - xk))
    } else {
        None
    };
    (Some(xv), time.or(t[k]))
}
