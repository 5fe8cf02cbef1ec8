//! The inertial number of the imposed deformation, `I = |ε̇| d_50 sqrt(ρ s / p)` (GDR MiDi 2004;
//! criteria spec): the check that a stage is quasi-static (`I ≲ 1e-3`).
//!
//! Owns: the measured strain rate from the cell's velocity gradient, the mass-median diameter,
//! the scaled density and I. May not touch: the record.

use super::error::CriteriaError;
use crate::math::Matrix;
use crate::program::StageKind;

/// Which strain rate measures the deformation of a stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RateMeasure {
    /// `|ε̇_v| = |tr D|`: isotropic stages (compress, decompress, relax).
    Volumetric,
    /// `ε̇_q = sqrt(2/3 ė:ė)`, ė the deviator of D: shearing stages. For an isochoric triaxial
    /// rate it equals `|ε̇_a|`; for simple shear at rate γ̇ it is `γ̇/√3`.
    Deviatoric,
}

impl RateMeasure {
    /// The measure for a stage kind: volumetric for `compress`, `decompress`, `relax` and
    /// `consolidate`, deviatoric for every other (shearing) kind.
    pub fn for_stage_kind(kind: StageKind) -> Self {
        match kind {
            StageKind::Compress
            | StageKind::Decompress
            | StageKind::Relax
            | StageKind::Consolidate => Self::Volumetric,
            _ => Self::Deviatoric,
        }
    }
}

/// The strain rate magnitude (1/s) from the velocity gradient `L` (`dH/dt = L H`), with the
/// rate of deformation `D = (L + Lᵀ)/2` (the sign is irrelevant for a magnitude).
pub fn strain_rate_per_s(velocity_gradient: &Matrix, measure: RateMeasure) -> f64 {
    let d = 0.5 * (velocity_gradient + velocity_gradient.transpose());
    match measure {
        RateMeasure::Volumetric => d.trace().abs(),
        RateMeasure::Deviatoric => {
            let dev = d - Matrix::identity() * (d.trace() / 3.0);
            (2.0 / 3.0 * dev.component_mul(&dev).sum()).sqrt()
        }
    }
}

/// Mass-median diameter `d_50` (m): the diameter at which the cumulative mass of the particles
/// sorted by size first reaches half of the total. Errors on an empty or massless sample.
pub fn mass_median_diameter_m(radii: &[f64], masses: &[f64]) -> Result<f64, CriteriaError> {
    if radii.is_empty() || radii.len() != masses.len() {
        return Err(CriteriaError::new(format!(
            "mass-median diameter needs as many masses as radii (got {} radii, {} masses, at least 1)",
            radii.len(),
            masses.len()
        )));
    }
    let total: f64 = masses.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return Err(CriteriaError::new(
            "mass-median diameter of a massless sample",
        ));
    }
    let mut order: Vec<usize> = (0..radii.len()).collect();
    order.sort_by(|&a, &b| radii[a].total_cmp(&radii[b]).then(a.cmp(&b)));
    let mut cumulative = 0.0;
    for &k in &order {
        cumulative += masses[k];
        if cumulative >= 0.5 * total {
            return Ok(2.0 * radii[k]);
        }
    }
    Ok(2.0 * radii[order[order.len() - 1]])
}

/// The density after mass scaling `ρ s = Σ m / Σ (4/3)π r³` (kg/m³), read from the masses.
pub fn scaled_density_kg_per_m3(radii: &[f64], masses: &[f64]) -> f64 {
    let volume: f64 = radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    masses.iter().sum::<f64>() / volume
}

/// `I = |ε̇| d_50 sqrt(ρ s / p)`; `None` when `p < p_tol` (or p is not positive).
pub fn inertial_number(
    rate_per_s: f64,
    d50_m: f64,
    scaled_density_kg_per_m3: f64,
    p_pa: f64,
    p_tol_pa: f64,
) -> Option<f64> {
    if p_pa.is_nan() || p_pa < p_tol_pa || p_pa <= 0.0 {
        return None;
    }
    Some(rate_per_s * d50_m * (scaled_density_kg_per_m3 / p_pa).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isochoric_triaxial_rate() {
        // ε̇_z = −r, ε̇_x = ε̇_y = r/2 (extension rate sign irrelevant): ε̇_q = r.
        let r = 0.02;
        let l = Matrix::from_diagonal(&crate::math::Vector::new(0.5 * r, 0.5 * r, -r));
        assert!((strain_rate_per_s(&l, RateMeasure::Deviatoric) - r).abs() < 1e-15);
        assert!(strain_rate_per_s(&l, RateMeasure::Volumetric).abs() < 1e-15);
    }

    #[test]
    fn simple_shear_rate() {
        let mut l = Matrix::zeros();
        l[(0, 2)] = 0.3;
        let e = strain_rate_per_s(&l, RateMeasure::Deviatoric);
        assert!((e - 0.3 / 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn inertial_number_by_hand() {
        // ε̇ = 1/s, d = 1 mm, ρ s = 2500 kg/m³, p = 100 kPa: I = 1e-3 sqrt(0.025) = 1.5811e-4.
        let i = inertial_number(1.0, 1e-3, 2500.0, 1e5, 1.0).unwrap();
        assert!((i - 1.0e-3 * 0.025f64.sqrt()).abs() < 1e-18);
        assert_eq!(inertial_number(1.0, 1e-3, 2500.0, 0.5, 1.0), None);
    }

    #[test]
    fn mass_median_of_bidisperse() {
        // One big sphere (r = 2, mass 8) and four small (r = 1, mass 1 each): half the mass is
        // in the big one, so d50 = 4 (cumulative 4 of 12 after the small, 12 after the big).
        let d =
            mass_median_diameter_m(&[1.0, 1.0, 2.0, 1.0, 1.0], &[1.0, 1.0, 8.0, 1.0, 1.0]).unwrap();
        assert_eq!(d, 4.0);
        assert!(mass_median_diameter_m(&[], &[]).is_err());
    }
}
