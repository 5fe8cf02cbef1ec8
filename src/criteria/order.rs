//! Global bond-orientational order of the contact network: Steinhardt's Q6 (Steinhardt,
//! Nelson & Ronchetti 1983), the check that a monodisperse sample has not crystallised.
//!
//! Owns: `order_q6 = sqrt(4π/13 Σ_m |q̄_6m|²)` with `q̄_6m` the mean of `Y_6m(n̂^c)` over all
//! contact bonds n̂^c = l^c/|l^c|. May not touch: the record.
//! Reference values (Steinhardt et al. 1983, Table I): FCC 0.5745, HCP 0.4848, simple cubic
//! 0.3536; an
//! isotropic random network ≈ 1/sqrt(N_c) → 0.

use crate::engine::record::ContactRecord;

/// Coefficients (z⁰ … z⁶) of the Legendre polynomial `P_6(z) = (231z⁶ − 315z⁴ + 105z² − 5)/16`.
const P6: [f64; 7] = [
    -5.0 / 16.0,
    0.0,
    105.0 / 16.0,
    0.0,
    -315.0 / 16.0,
    0.0,
    231.0 / 16.0,
];

/// `d^m P_6 / dz^m` as coefficients (z⁰ … z⁶) for m = 0 … 6, and the normalisation
/// `N_6m = sqrt(13/(4π) (6−m)!/(6+m)!)`, so that `Y_6m(n̂) = N_6m (x + iy)^m P_6^{(m)}(z)` up to
/// the Condon–Shortley sign (irrelevant for |q̄_6m|).
fn harmonic_tables() -> ([[f64; 7]; 7], [f64; 7]) {
    let mut derivs = [[0.0; 7]; 7];
    derivs[0] = P6;
    for m in 1..7 {
        for k in 1..7 {
            derivs[m][k - 1] = derivs[m - 1][k] * k as f64;
        }
    }
    let factorial = |n: u32| (1..=n).map(|v| v as f64).product::<f64>();
    let mut norm = [0.0; 7];
    for (m, nm) in norm.iter_mut().enumerate() {
        let m = m as u32;
        *nm = (13.0 / (4.0 * std::f64::consts::PI) * factorial(6 - m) / factorial(6 + m)).sqrt();
    }
    (derivs, norm)
}

/// Global Steinhardt Q6 over the contact bonds; `None` with no contact.
pub fn bond_order_q6(contacts: &[ContactRecord]) -> Option<f64> {
    let (derivs, norm) = harmonic_tables();
    let mut sum_re = [0.0f64; 7];
    let mut sum_im = [0.0f64; 7];
    let mut bonds = 0usize;
    for c in contacts {
        let len = c.branch.norm();
        if len.is_nan() || len <= 0.0 {
            continue;
        }
        let n = c.branch / len;
        let (x, y, z) = (n.x, n.y, n.z);
        // Powers of z for the polynomial, powers of (x + iy) for e^{imφ} sin^m θ.
        let mut zp = [1.0; 7];
        for k in 1..7 {
            zp[k] = zp[k - 1] * z;
        }
        let (mut wr, mut wi) = (1.0, 0.0);
        for m in 0..7 {
            let poly: f64 = (0..7 - m).map(|k| derivs[m][k] * zp[k]).sum();
            let a = norm[m] * poly;
            sum_re[m] += a * wr;
            sum_im[m] += a * wi;
            let (nr, ni) = (wr * x - wi * y, wr * y + wi * x);
            wr = nr;
            wi = ni;
        }
        bonds += 1;
    }
    if bonds == 0 {
        return None;
    }
    let nb = bonds as f64;
    // |q̄_6,−m| = |q̄_6m|: count m > 0 twice.
    let mut s = (sum_re[0] / nb).powi(2) + (sum_im[0] / nb).powi(2);
    for m in 1..7 {
        s += 2.0 * ((sum_re[m] / nb).powi(2) + (sum_im[m] / nb).powi(2));
    }
    Some((4.0 * std::f64::consts::PI / 13.0 * s).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vector;

    fn bond(v: Vector) -> ContactRecord {
        ContactRecord {
            i: 0,
            j: 1,
            image: [0; 3],
            branch: v,
            overlap_m: 0.0,
            normal_force_n: 0.0,
            tangential_force: Vector::zeros(),
            force: Vector::zeros(),
            sliding: false,
        }
    }

    #[test]
    fn single_bond_has_unit_q6() {
        // One direction: Σ_m |Y_6m|² = 13/4π by the addition theorem, so Q6 = 1, whatever it is.
        for v in [Vector::z(), Vector::new(0.3, -0.4, 0.86)] {
            let q6 = bond_order_q6(&[bond(v)]).unwrap();
            assert!((q6 - 1.0).abs() < 1e-12, "{q6}");
        }
    }

    #[test]
    fn simple_cubic_shell() {
        // The six ±x, ±y, ±z bonds (three distinct axes): Q6 = sqrt(4π/13 Σ|q̄|²) = 0.35355
        // (Steinhardt et al. 1983, Table I: sc 0.353).
        let bonds = [Vector::x(), Vector::y(), Vector::z()].map(bond);
        let q6 = bond_order_q6(&bonds).unwrap();
        assert!((q6 - 0.353553).abs() < 1e-5, "{q6}");
    }
}
