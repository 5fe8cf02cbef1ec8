//! Coordination numbers of the contact network and the isostatic reference (paper §2.1, §5.2,
//! Eq. 4).
//!
//! Owns: the per-particle contact counts `z_i`, `C^r`, `C*`, `Z_m` in the paper's and in
//! Thornton's form, the sliding fraction `f_s` and `Z_iso`. May not touch: the record.

use crate::engine::contact::linear_spring::SLIDING_TOLERANCE;
use crate::engine::record::ContactRecord;

/// Contact count `z_i` of every particle. A contact of a particle with its own periodic image
/// counts twice for it (it touches the image on two sides).
pub fn contact_counts(n_particles: usize, contacts: &[ContactRecord]) -> Vec<u32> {
    let mut z = vec![0u32; n_particles];
    for c in contacts {
        z[c.i as usize] += 1;
        z[c.j as usize] += 1;
    }
    z
}

/// The coordination columns of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coordination {
    /// `C^r = 2 N_c / N` [2.1].
    pub coord_cr: f64,
    /// `C* = M_4 / N_4` [2.1] (Imole et al.); 0 when no particle has 4 contacts.
    pub coord_star: f64,
    /// `Z_m = 2 (N_c − N_p^1) / (N_p − N_p^1 − N_p^0)` as the paper writes it [2.1]; `None` when
    /// the denominator is 0; clamped at 0 (the numerator is negative when most contacts are
    /// dimers, e.g. ten isolated dimers and one triangle).
    pub coord_mech: Option<f64>,
    /// Thornton's (2000) `(2 N_c − N_p^1) / (N_p − N_p^1 − N_p^0)`, never negative; same null rule.
    pub coord_mech_thornton: Option<f64>,
}

/// Coordination numbers from the contact counts `z_i` (see [`contact_counts`]).
pub fn coordination(counts: &[u32]) -> Coordination {
    let n = counts.len();
    let twice_nc: u64 = counts.iter().map(|&z| z as u64).sum();
    let nc = twice_nc as f64 / 2.0;
    let n0 = counts.iter().filter(|&&z| z == 0).count();
    let n1 = counts.iter().filter(|&&z| z == 1).count();
    let n4 = counts.iter().filter(|&&z| z >= 4).count();
    let m4: u64 = counts.iter().filter(|&&z| z >= 4).map(|&z| z as u64).sum();
    let denominator = n - n1 - n0;
    let (mech, thornton) = if denominator == 0 {
        (None, None)
    } else {
        let d = denominator as f64;
        (
            Some((2.0 * (nc - n1 as f64) / d).max(0.0)),
            Some((twice_nc as f64 - n1 as f64) / d),
        )
    };
    Coordination {
        coord_cr: if n == 0 {
            0.0
        } else {
            twice_nc as f64 / n as f64
        },
        coord_star: if n4 == 0 { 0.0 } else { m4 as f64 / n4 as f64 },
        coord_mech: mech,
        coord_mech_thornton: thornton,
    }
}

/// Whether a contact's tangential force sits on the Coulomb limit: the integrator's cap flag,
/// or `|f_t| ≥ (1 − ε) μ f_n`, ε the integrator's own [`SLIDING_TOLERANCE`] (10⁻⁹, the spec's),
/// for a contact whose flag was lost.
#[inline]
pub fn is_sliding(c: &ContactRecord, friction: f64) -> bool {
    c.sliding
        || (c.normal_force_n > 0.0
            && c.tangential_force.norm() >= (1.0 - SLIDING_TOLERANCE) * friction * c.normal_force_n)
}

/// Sliding fraction `f_s`: the share of the contacts on the Coulomb limit. With `μ = 0` every
/// contact counts as sliding, so `f_s = 1` (even with no contact); with `μ > 0` and no contact,
/// `f_s = 0`.
pub fn sliding_fraction(contacts: &[ContactRecord], friction: f64) -> f64 {
    if friction == 0.0 {
        return 1.0;
    }
    if contacts.is_empty() {
        return 0.0;
    }
    let sliding = contacts.iter().filter(|c| is_sliding(c, friction)).count();
    sliding as f64 / contacts.len() as f64
}

/// Isostatic coordination number of a 3D frictional packing, `Z_iso = 12 / (3 − f_s)` (Huang
/// et al., paper Eq. 4): 4 with no sliding, 6 when every contact slides (frictionless).
pub fn isostatic_coordination(sliding_fraction: f64) -> f64 {
    12.0 / (3.0 - sliding_fraction)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedral_star_by_hand() {
        // Counts: one particle with 4 contacts, 4 leaves with 1 each: N_c = 4.
        let z = [4, 1, 1, 1, 1];
        let c = coordination(&z);
        assert_eq!(c.coord_cr, 8.0 / 5.0);
        assert_eq!(c.coord_star, 4.0);
        // Z_m = 2(4 − 4)/(5 − 4 − 0) = 0, Thornton = (8 − 4)/1 = 4.
        assert_eq!(c.coord_mech, Some(0.0));
        assert_eq!(c.coord_mech_thornton, Some(4.0));
    }

    #[test]
    fn paper_form_is_clamped_at_zero() {
        // Ten dimers (20 particles with one contact) and one triangle (3 with two): N_c = 13,
        // 2 (13 − 20)/3 < 0 → 0; Thornton (26 − 20)/3 = 2.
        let mut z = vec![1u32; 20];
        z.extend([2, 2, 2]);
        let c = coordination(&z);
        assert_eq!(c.coord_mech, Some(0.0));
        assert_eq!(c.coord_mech_thornton, Some(2.0));
    }

    #[test]
    fn only_dimers_and_loners_give_null() {
        let c = coordination(&[1, 1, 0]);
        assert_eq!(c.coord_mech, None);
        assert_eq!(c.coord_mech_thornton, None);
        assert_eq!(c.coord_star, 0.0);
    }

    #[test]
    fn isostatic_limits() {
        assert_eq!(isostatic_coordination(0.0), 4.0);
        assert_eq!(isostatic_coordination(1.0), 6.0);
        assert_eq!(isostatic_coordination(0.5), 4.8);
    }
}
