//! Stress invariants and logarithmic strains of the cell (criteria spec, "Conventions"; paper
//! §2.2 and §2.3, Eq. 1).
//!
//! Owns: `p`, `q`, the six components of σ, and `ε_v`, `ε_a`, `ε_q`, `γ` from a reference cell.
//! May not touch: the record (read only). Stress and strain are positive in compression.

use super::error::CriteriaError;
use crate::engine::record::ContactRecord;
use crate::math::Matrix;

/// The stress columns of a row: mean stress, deviator and the six independent components (Pa).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StressColumns {
    /// Mean stress `p = tr(σ)/3` (Pa).
    pub p: f64,
    /// Axial deviator `q = σ_zz − (σ_xx + σ_yy)/2` (Pa), axial direction z.
    pub q: f64,
    /// `[σ_xx, σ_yy, σ_zz, σ_xy, σ_yz, σ_xz]` (Pa).
    pub sigma: [f64; 6],
}

/// The stress columns of a (symmetric) stress tensor, compression positive.
pub fn stress_columns(sigma: &Matrix) -> StressColumns {
    let (xx, yy, zz) = (sigma[(0, 0)], sigma[(1, 1)], sigma[(2, 2)]);
    // NOTE: the off-diagonal parts are symmetrised here as well, in case a caller passes the
    // raw (non-symmetric) Love–Weber sum.
    let xy = 0.5 * (sigma[(0, 1)] + sigma[(1, 0)]);
    let yz = 0.5 * (sigma[(1, 2)] + sigma[(2, 1)]);
    let xz = 0.5 * (sigma[(0, 2)] + sigma[(2, 0)]);
    StressColumns {
        p: (xx + yy + zz) / 3.0,
        q: zz - 0.5 * (xx + yy),
        sigma: [xx, yy, zz, xy, yz, xz],
    }
}

/// Love–Weber contact stress `σ_ij = (1/V) Σ_c f_i^c l_j^c`, symmetrised (paper §2.3), Pa,
/// compression positive with the record's convention (`f^c` is the force on j, `l^c` points
/// from i to j, so `f^c · l^c > 0` in compression).
pub fn love_weber_stress(contacts: &[ContactRecord], volume_m3: f64) -> Matrix {
    let mut s = Matrix::zeros();
    for c in contacts {
        s += c.force * c.branch.transpose();
    }
    let s = 0.5 * (s + s.transpose());
    s / volume_m3
}

/// Logarithmic strains of a cell against a reference cell (compression positive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strains {
    /// Volumetric strain `ε_v = ε_x + ε_y + ε_z`.
    pub eps_v: f64,
    /// Axial strain `ε_a = ε_z`.
    pub eps_a: f64,
    /// Deviatoric strain `ε_q = (2/3)(ε_z − (ε_x + ε_y)/2)`, conjugate to q.
    pub eps_q: f64,
    /// Simple shear `γ = H_xz/H_zz − H0_xz/H0_zz`: the change of the xz tilt of the cell.
    pub gamma: f64,
}

/// Strains `ε_i = −ln(L_i / L_i0)` with `L_i = H_ii` (the diagonal of the cell matrix, which
/// for the upper-triangular cells of the engine is the cell height along i), and the simple
/// shear γ from the xz tilt. Errors when a diagonal entry is not positive.
pub fn strains(cell: &Matrix, reference: &Matrix) -> Result<Strains, CriteriaError> {
    let mut eps = [0.0; 3];
    for (k, e) in eps.iter_mut().enumerate() {
        let (l, l0) = (cell[(k, k)], reference[(k, k)]);
        if !(l > 0.0 && l0 > 0.0 && l.is_finite() && l0.is_finite()) {
            return Err(CriteriaError::new(format!(
                "cell diagonal H[({k},{k})] must be positive and finite, got {l} (reference {l0})"
            )));
        }
        *e = -(l / l0).ln();
    }
    let [ex, ey, ez] = eps;
    Ok(Strains {
        eps_v: ex + ey + ez,
        eps_a: ez,
        eps_q: 2.0 / 3.0 * (ez - 0.5 * (ex + ey)),
        gamma: cell[(0, 2)] / cell[(2, 2)] - reference[(0, 2)] / reference[(2, 2)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isotropic_stress_has_no_deviator() {
        let s = stress_columns(&(Matrix::identity() * 2.5e4));
        assert_eq!(s.p, 2.5e4);
        assert_eq!(s.q, 0.0);
    }

    #[test]
    fn triaxial_stress_invariants_by_hand() {
        // σ = diag(100, 100, 400) kPa: p = 200 kPa, q = 300 kPa.
        let s = stress_columns(&Matrix::from_diagonal(&crate::math::Vector::new(
            1e5, 1e5, 4e5,
        )));
        assert!((s.p - 2e5).abs() < 1e-9);
        assert!((s.q - 3e5).abs() < 1e-9);
    }

    #[test]
    fn isochoric_triaxial_strain() {
        // L_z shrinks by e^{-a}, L_x and L_y grow by e^{a/2}: ε_v = 0, ε_a = a, ε_q = a.
        let a = 0.03_f64;
        let h0 = Matrix::identity() * 2e-2;
        let mut h = h0;
        h[(2, 2)] *= (-a).exp();
        h[(0, 0)] *= (0.5 * a).exp();
        h[(1, 1)] *= (0.5 * a).exp();
        let e = strains(&h, &h0).unwrap();
        assert!(e.eps_v.abs() < 1e-15);
        assert!((e.eps_a - a).abs() < 1e-15);
        assert!((e.eps_q - a).abs() < 1e-15);
        assert_eq!(e.gamma, 0.0);
    }

    #[test]
    fn simple_shear_gamma_is_tilt_change() {
        let h0 = Matrix::identity();
        let mut h = h0;
        h[(0, 2)] = 0.25;
        let e = strains(&h, &h0).unwrap();
        assert_eq!(e.gamma, 0.25);
        assert_eq!(e.eps_v, 0.0);
    }

    #[test]
    fn degenerate_cell_is_an_error() {
        let mut h = Matrix::identity();
        h[(1, 1)] = 0.0;
        let err = strains(&h, &Matrix::identity()).unwrap_err();
        assert!(err.message.contains("H[(1,1)]"), "{err}");
    }
}
