//! The pressure-fit detector `pressure_fit` (Göncü et al., paper §2.3): in an isotropic stage,
//! φ_c of the fit `P / (C* φ) = P_ref ln(φ / φ_c)` to the jammed records (`p ≥ p_tol`), with
//! the normalised pressure `P = p r_0 / k_n`.
//!
//! The fit is linear least squares of `y = P / (C* φ)` on `x = ln φ`: `y = a x + b` with
//! `a = P_ref` and `b = −P_ref ln φ_c`, so `φ_c = exp(−b / a)`. φ_c does not depend on the scale
//! `r_0 / k_n` (only P_ref does). The row has no step or time: the fit is of the whole stage.
//!
//! Owns: the fit and that rule.

use super::{DetectConfig, PressureScale, StageView, Transition};
use crate::criteria::series::SeriesRow;

/// Detector id.
pub const ID: &str = "pressure_fit";

/// The fitted Göncü law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoncuFit {
    /// Critical solid fraction φ_c.
    pub phi_c: f64,
    /// The fitting parameter P_ref (in units of P: dimensionless with a scale, Pa without).
    pub p_ref: f64,
    /// Number of records fitted.
    pub n_points: usize,
}

/// Fits `P/(C* φ) = P_ref ln(φ/φ_c)` to the jammed records (`p ≥ p_tol`, `C* > 0`, `φ > 0`).
/// Errors when fewer than three records qualify, their φ are all equal, or the fitted P_ref is
/// not positive (pressure not rising with φ).
pub fn fit(
    rows: &[SeriesRow],
    p_tol_pa: f64,
    scale: Option<PressureScale>,
) -> Result<GoncuFit, String> {
    let factor = scale.map_or(1.0, |s| s.r0_m / s.kn_n_per_m);
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.p >= p_tol_pa && r.coord_star > 0.0 && r.phi > 0.0)
        .map(|r| (r.phi.ln(), r.p * factor / (r.coord_star * r.phi)))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let n = pts.len();
    if n < 3 {
        return Err(format!(
            "pressure fit needs at least 3 jammed records, found {n}"
        ));
    }
    // NOTE: centred sums, so that ln φ ≈ −0.4 ± 0.01 does not cancel catastrophically.
    let mean_x = pts.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let mean_y = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mean_x).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mean_x) * (p.1 - mean_y)).sum();
    if sxx == 0.0 {
        return Err("pressure fit: all jammed records have the same φ".into());
    }
    let a = sxy / sxx;
    if a <= 0.0 || !a.is_finite() {
        return Err(format!(
            "pressure fit: P_ref = {a} is not positive (pressure does not rise with φ)"
        ));
    }
    // y = a (x − mean_x) + mean_y = a (x − ln φ_c)  ⇒  ln φ_c = mean_x − mean_y / a.
    let phi_c = (mean_x - mean_y / a).exp();
    Ok(GoncuFit {
        phi_c,
        p_ref: a,
        n_points: n,
    })
}

/// φ_c of the Göncü fit of the stage; not fired when the fit cannot be made.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    match fit(view.rows(), cfg.p_tol_pa, cfg.pressure_scale) {
        Ok(f) => Transition {
            fired: true,
            value: Some(f.phi_c),
            ..view.not_fired(ID)
        },
        Err(_) => view.not_fired(ID),
    }
}
