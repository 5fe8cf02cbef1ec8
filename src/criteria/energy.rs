//! Kinetic and elastic energies and their ratio (paper §2.5, Figs. 7, 8, 12, 13).
//!
//! Owns: `e_kin` of the velocity fluctuations (translation + rotation, solid spheres
//! `I = (2/5) m r²`), `e_pot = Σ_c (f_n²/2k_n + |f_t|²/2k_s)` and `energy_ratio = e_kin/e_pot`.
//! Damping and drag store no energy and do not enter. May not touch: the record.

use super::error::CriteriaError;
use crate::engine::record::ContactRecord;
use crate::math::Vector;

/// Kinetic energy of the fluctuations `Σ_p (½ m v'² + ½ (2/5) m r² ω²)` (J).
pub fn kinetic_energy(
    masses: &[f64],
    radii: &[f64],
    velocities: &[Vector],
    spins: &[Vector],
) -> f64 {
    let mut e = 0.0;
    for k in 0..masses.len() {
        let m = masses[k];
        let inertia = 0.4 * m * radii[k] * radii[k];
        e += 0.5 * m * velocities[k].norm_squared() + 0.5 * inertia * spins[k].norm_squared();
    }
    e
}

/// Elastic energy stored in the linear springs `Σ_c (f_n²/2k_n + |f_t|²/2k_s)` (J). With
/// `k_s = 0` a contact must carry no tangential force (else it is an error: the energy would be
/// infinite).
pub fn elastic_energy(
    contacts: &[ContactRecord],
    kn_n_per_m: f64,
    ks_n_per_m: f64,
) -> Result<f64, CriteriaError> {
    if contacts.is_empty() {
        return Ok(0.0);
    }
    if kn_n_per_m.is_nan() || kn_n_per_m <= 0.0 {
        return Err(CriteriaError::new(format!(
            "normal stiffness kn_n_per_m must be positive with contacts present, got {kn_n_per_m}"
        )));
    }
    let mut e = 0.0;
    for c in contacts {
        e += 0.5 * c.normal_force_n * c.normal_force_n / kn_n_per_m;
        let ft2 = c.tangential_force.norm_squared();
        if ft2 > 0.0 {
            if ks_n_per_m.is_nan() || ks_n_per_m <= 0.0 {
                return Err(CriteriaError::new(format!(
                    "contact ({}, {}) carries a tangential force but ks_n_per_m = {ks_n_per_m}",
                    c.i, c.j
                )));
            }
            e += 0.5 * ft2 / ks_n_per_m;
        }
    }
    Ok(e)
}

/// `E_k / E_p`, null when `e_pot = 0` [2.5].
pub fn energy_ratio(e_kin: f64, e_pot: f64) -> Option<f64> {
    (e_pot > 0.0).then(|| e_kin / e_pot)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rolling_sphere_energy() {
        // A sphere rolling without slipping, v = ω r: E = ½ m v² (1 + 2/5) = 0.7 m v².
        let (m, r, v) = (2.0e-3, 1.0e-3, 0.3);
        let e = kinetic_energy(
            &[m],
            &[r],
            &[Vector::new(v, 0.0, 0.0)],
            &[Vector::new(0.0, v / r, 0.0)],
        );
        assert!((e - 0.7 * m * v * v).abs() < 1e-18);
    }

    #[test]
    fn ratio_is_null_without_elastic_energy() {
        assert_eq!(energy_ratio(1.0, 0.0), None);
        assert_eq!(energy_ratio(1.0, 4.0), Some(0.25));
    }
}
