//! The check that the micro and macro second-order work agree, for Table 3's constant-volume
//! stages (GIII, GIV, GV): there `dε_v = 0`, so Eq. 1 is exactly `W2 = V dq dε_q`, and the
//! paper's claim that W2μ (Eq. 2) evolves like it is measured by the Pearson correlation of
//! the two over the stage's increments.
//!
//! Owns: that statistic. May not touch: how either form is computed (series columns).

use crate::criteria::series::SeriesRow;

/// Largest `|ε_v|` since the stage start for which a stage counts as constant-volume.
pub const CONSTANT_VOLUME_TOL: f64 = 1e-6;

/// The correlation of `w2_micro` with `w2_macro = V dq dε_q` over one stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct W2Correlation {
    /// Pearson correlation coefficient.
    pub r: f64,
    /// Increments it was taken over.
    pub increments: usize,
}

/// The correlation over the increments of stage `stage` of `rows` that have both forms;
/// `None` when the stage is not at constant volume (`|ε_v_stage| > CONSTANT_VOLUME_TOL` at
/// some record), has fewer than 3 such increments, or either form is constant.
pub fn constant_volume_correlation(rows: &[SeriesRow], stage: u32) -> Option<W2Correlation> {
    let mine: Vec<&SeriesRow> = rows.iter().filter(|r| r.stage == stage).collect();
    if mine
        .iter()
        .any(|r| r.eps_v_stage.abs() > CONSTANT_VOLUME_TOL)
    {
        return None;
    }
    // NOTE: the first record of a stage has no increment inside it.
    let pairs: Vec<(f64, f64)> = mine
        .iter()
        .skip(1)
        .filter_map(|r| Some((r.w2_micro?, r.w2_macro?)))
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .collect();
    pearson(&pairs).map(|r| W2Correlation {
        r,
        increments: pairs.len(),
    })
}

/// Pearson's r of the pairs; `None` with fewer than 3 or a constant side.
fn pearson(pairs: &[(f64, f64)]) -> Option<f64> {
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len() as f64;
    let (mx, my) = pairs
        .iter()
        .fold((0.0, 0.0), |(x, y), (a, b)| (x + a / n, y + b / n));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in pairs {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::testing::quiet_row;

    fn stage(w2: &[(f64, f64)], eps_v: f64) -> Vec<SeriesRow> {
        let mut rows = vec![quiet_row(1, "triaxial", 0, 0.0, 0.6)];
        for (i, &(m, a)) in w2.iter().enumerate() {
            let mut r = quiet_row(1, "triaxial", i as u64 + 1, 0.0, 0.6);
            (r.w2_micro, r.w2_macro, r.eps_v_stage) = (Some(m), Some(a), eps_v);
            rows.push(r);
        }
        rows
    }

    #[test]
    fn proportional_forms_correlate_fully_and_opposite_ones_negatively() {
        let w: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 2.0 * i as f64 + 1.0)).collect();
        let c = constant_volume_correlation(&stage(&w, 0.0), 1).unwrap();
        assert!((c.r - 1.0).abs() < 1e-12 && c.increments == 10, "{c:?}");
        let w: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, -(i as f64))).collect();
        assert!((constant_volume_correlation(&stage(&w, 0.0), 1).unwrap().r + 1.0).abs() < 1e-12);
        // (1,1), (2,3), (3,2): r = 0.5 by hand.
        let c = constant_volume_correlation(&stage(&[(1.0, 1.0), (2.0, 3.0), (3.0, 2.0)], 0.0), 1);
        assert!((c.unwrap().r - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_stage_that_changes_volume_or_has_too_little_is_not_checked() {
        let w: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, i as f64)).collect();
        assert_eq!(constant_volume_correlation(&stage(&w, 1e-3), 1), None);
        assert_eq!(constant_volume_correlation(&stage(&w[..2], 0.0), 1), None);
        assert_eq!(constant_volume_correlation(&stage(&w, 0.0), 7), None);
    }
}
