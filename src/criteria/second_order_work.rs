//! Second-order work over an increment between two records: the micro form (paper Eq. 2) and
//! the macro form (Eq. 1), with their normalised forms for the detectors (paper §3).
//!
//! Owns: `w2_micro`, `w2_micro_norm`, `w2_macro`, `w2_macro_norm`. May not touch: the records.

use super::error::CriteriaError;
use crate::criteria::series::SeriesRow;
use crate::engine::record::Record;
use crate::math::{Image, Vector};

/// Micro second-order work of one increment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MicroWork {
    /// `W2μ = − Σ_c δf^c · δl^c + Σ_p δF^p · δu^p` (J), paper Eq. 2: both terms.
    pub w2: f64,
    /// `Σ_c |δf^c||δl^c|` (J), over the union of both records' contacts (a diagnostic:
    /// with the particle sum it bounds `|w2|`).
    pub contact_scale_j: f64,
    /// `Σ_p |δF^p||δu^p|` (J): the particle sum's Cauchy–Schwarz bound, so that
    /// `|w2| ≤ contact_scale_j + particle_scale_j` always. Reported, not used by `norm`.
    pub particle_scale_j: f64,
}

/// A contact keyed by its time-invariant pair image (see the module docs), with its force on j.
#[derive(Clone, Copy)]
struct KeyedContact {
    i: u32,
    j: u32,
    image: Image,
    force: Vector,
}

fn keyed_contacts(rec: &Record) -> Vec<KeyedContact> {
    let mut out: Vec<KeyedContact> = rec
        .contacts
        .iter()
        .map(|c| {
            let (wi, wj) = (rec.wraps[c.i as usize], rec.wraps[c.j as usize]);
            let mut u = [
                c.image[0] - wj[0] + wi[0],
                c.image[1] - wj[1] + wi[1],
                c.image[2] - wj[2] + wi[2],
            ];
            let (mut i, mut j, mut f) = (c.i, c.j, c.force);
            // Canonical orientation: i < j, or for a particle touching its own image the
            // lexicographically positive U. Flipping the pair flips both U and the force on j.
            if i > j || (i == j && u < [0; 3]) {
                std::mem::swap(&mut i, &mut j);
                u = [-u[0], -u[1], -u[2]];
                f = -f;
            }
            KeyedContact {
                i,
                j,
                image: u,
                force: f,
            }
        })
        .collect();
    out.sort_by_key(|c| (c.i, c.j, c.image));
    out
}

/// Unwrapped positions `X = x + H·w` of every particle.
fn unwrapped_positions(rec: &Record) -> Vec<Vector> {
    rec.positions
        .iter()
        .zip(&rec.wraps)
        .map(|(x, w)| x + rec.cell * Vector::new(w[0] as f64, w[1] as f64, w[2] as f64))
        .collect()
}

/// Branch `X_j − X_i + H·U` from unwrapped positions.
#[inline]
fn branch(unwrapped: &[Vector], cell: &crate::math::Matrix, i: u32, j: u32, u: Image) -> Vector {
    unwrapped[j as usize] - unwrapped[i as usize]
        + cell * Vector::new(u[0] as f64, u[1] as f64, u[2] as f64)
}

/// `W2μ` over the increment a → b (paper Eq. 2 with the spec's sign), over the union of the
/// contacts of a and b. Errors when the records do not hold the same particles.
///
/// Sign (criteria spec): `W2μ = − Σ_c δf^c · δl^c + Σ_p δF^p · δu^p`, with `f^c` the force on
/// j (the paper's Eq. 2 uses the force on p), so that loading a stable elastic packing gives
/// `W2μ > 0`.
///
/// Consistent image shifts. A contact `(i, j, image)` of a record has branch
/// `l = x_j + H·image − x_i` with wrapped positions `x`. Writing the unwrapped, time-continuous
/// positions `X = x + H·w` (w: the record's wrap counters), the same branch is
/// `l = X_j − X_i + H·U` with `U = image − w_j + w_i`, which does not change when a particle is
/// wrapped. Contacts of both records are keyed by `(i, j, U)`; the union of the keys is walked
/// in sorted order (deterministic), and each pair's branch is computed from the unwrapped
/// positions with the same U at both ends, so `δl` is never polluted by a wrap. A pair out of
/// contact at one end has zero force there.
///
/// Normaliser (criteria spec, `w2_micro_norm`, `w2_macro_norm`): the normalised second-order
/// work of Nicot and Darve, `W2 / (V |δσ| |δε|)`, with `|δσ|`, `|δε|` the Frobenius norms of the
/// increments of the contact stress tensor and of the cell strain tensor
/// ([`nicot_darve_scale_j`]). When `W2 = V δσ:δε` (an affine increment) it is the cosine of the
/// angle between δσ and δε. The contact sum `Σ_c |δf^c||δl^c|` is kept as a diagnostic only: it
/// adds up incoherently when contacts rearrange and is not a normaliser.
pub fn micro_second_order_work(a: &Record, b: &Record) -> Result<MicroWork, CriteriaError> {
    let n = a.positions.len();
    if b.positions.len() != n {
        return Err(CriteriaError::new(format!(
            "second-order work between records with {} and {} particles",
            n,
            b.positions.len()
        )));
    }
    let ka = keyed_contacts(a);
    let kb = keyed_contacts(b);
    let (xa, xb) = (unwrapped_positions(a), unwrapped_positions(b));
    let (mut w2, mut contact_scale) = (0.0, 0.0);
    let mut add = |i: u32, j: u32, u: Image, fa: Vector, fb: Vector| {
        let dl = branch(&xb, &b.cell, i, j, u) - branch(&xa, &a.cell, i, j, u);
        let df = fb - fa;
        w2 -= df.dot(&dl);
        contact_scale += df.norm() * dl.norm();
    };
    let (mut p, mut q) = (0, 0);
    while p < ka.len() || q < kb.len() {
        let order = match (ka.get(p), kb.get(q)) {
            (Some(x), Some(y)) => (x.i, x.j, x.image).cmp(&(y.i, y.j, y.image)),
            (Some(_), None) => std::cmp::Ordering::Less,
            _ => std::cmp::Ordering::Greater,
        };
        match order {
            std::cmp::Ordering::Less => {
                let x = ka[p];
                add(x.i, x.j, x.image, x.force, Vector::zeros());
                p += 1;
            }
            std::cmp::Ordering::Greater => {
                let y = kb[q];
                add(y.i, y.j, y.image, Vector::zeros(), y.force);
                q += 1;
            }
            std::cmp::Ordering::Equal => {
                let (x, y) = (ka[p], kb[q]);
                add(x.i, x.j, x.image, x.force, y.force);
                p += 1;
                q += 1;
            }
        }
    }
    let mut particle_scale = 0.0;
    for k in 0..n {
        let df = b.contact_force[k] - a.contact_force[k];
        let du = b.nonaffine_displacement[k] - a.nonaffine_displacement[k];
        w2 += df.dot(&du);
        particle_scale += df.norm() * du.norm();
    }
    Ok(MicroWork {
        w2,
        contact_scale_j: contact_scale,
        particle_scale_j: particle_scale,
    })
}

/// The Nicot–Darve scale `V |δσ| |δε|` (J) of the increment a → b: `V` the given volume (the
/// mean of both ends), `δσ` the increment of the contact stress tensor, `δε` that of the cell
/// strain (compression positive): `−ln F_ii` on the diagonal and `−(F_ij + F_ji)/2` off it,
/// `F = H_b H_a⁻¹`; Frobenius norms. `None` when the cell matrix of a is singular.
pub fn nicot_darve_scale_j(a: &Record, b: &Record, volume_m3: f64) -> Option<f64> {
    let f = b.cell * a.cell.try_inverse()?;
    let mut strain = crate::math::Matrix::zeros();
    for i in 0..3 {
        for j in 0..3 {
            strain[(i, j)] = if i == j {
                -f[(i, i)].ln()
            } else {
                -0.5 * (f[(i, j)] + f[(j, i)])
            };
        }
    }
    let ds = b.stress_contact - a.stress_contact;
    let scale = volume_m3 * ds.norm() * strain.norm();
    scale.is_finite().then_some(scale)
}

/// `w2 / scale`, `None` when the scale is 0 or unknown (nothing changed).
pub fn normalised(w2: f64, scale_j: Option<f64>) -> Option<f64> {
    scale_j.filter(|&s| s > 0.0).map(|s| w2 / s)
}

/// Macro second-order work of one increment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacroWork {
    /// `W2 = (dε_v dp + dε_q dq) V` (J), paper Eq. 1.
    pub w2: f64,
}

/// Macro second-order work between two rows of the same stage, `V` the cell volume over the
/// increment (the caller passes the mean of both ends). For axisymmetric strain increments
/// (`dε_x = dε_y`, no shear) it equals `V δσ:δε` exactly, whatever the stress.
pub fn macro_second_order_work(a: &SeriesRow, b: &SeriesRow, volume_m3: f64) -> MacroWork {
    let (dev, dp) = (b.eps_v - a.eps_v, b.p - a.p);
    let (deq, dq) = (b.eps_q - a.eps_q, b.q - a.q);
    MacroWork {
        w2: (dev * dp + deq * dq) * volume_m3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::testing::{build_record, Config};
    use crate::math::Matrix;

    /// Three spheres r = 1 mm on a line along x in a 1 cm cube, at x = 3, 4.9, 6.8 mm: two
    /// contacts (0, 1) and (1, 2), branch 1.9 mm, overlap 0.1 mm, f_n = 10 N.
    fn chain_of_three() -> Record {
        let cell = Matrix::identity() * 1e-2;
        let cfg = Config::new(
            cell,
            vec![
                Vector::new(3.0e-3, 5e-3, 5e-3),
                Vector::new(4.9e-3, 5e-3, 5e-3),
                Vector::new(6.8e-3, 5e-3, 5e-3),
            ],
            vec![1e-3; 3],
        );
        let rec = build_record(&cfg);
        assert_eq!(rec.contacts.len(), 2);
        assert!(rec.contacts.iter().all(|c| c.i < c.j));
        rec
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn two_contacts_by_hand_with_both_terms_and_their_bounds() {
        // Increment set by hand (the function takes forces and positions as given):
        //  contact (0,1): sphere 0 moves +10 µm along x, so δl¹ = (−1e-5, 0, 0) m, and
        //                 δf¹ = (2, 0, 0) N: −δf¹·δl¹ = 2e-5 J, |δf¹||δl¹| = 2e-5 J;
        //  contact (1,2): sphere 2 moves (−10, 20, 0) µm, δl² = (−1e-5, 2e-5, 0) m, and
        //                 δf² = (0, −3, 0) N: −δf²·δl² = 6e-5 J, |δf²||δl²| = 3√5·1e-5 J;
        //  particle 1:    δF = (0, 0.5, 0) N, δu = (0, 4e-6, 0) m: δF·δu = 2e-6 J.
        // W2μ = 8.2e-5 J (Eq. 2, both terms); contact sum (2 + 3√5)·1e-5 J.
        let a = chain_of_three();
        let mut b = a.clone();
        b.positions[0] += Vector::new(1e-5, 0.0, 0.0);
        b.positions[2] += Vector::new(-1e-5, 2e-5, 0.0);
        b.contacts[0].force += Vector::new(2.0, 0.0, 0.0);
        b.contacts[1].force += Vector::new(0.0, -3.0, 0.0);
        b.contact_force[1] += Vector::new(0.0, 0.5, 0.0);
        b.nonaffine_displacement[1] += Vector::new(0.0, 4e-6, 0.0);
        let w = micro_second_order_work(&a, &b).unwrap();
        let contacts = (2.0 + 3.0 * 5f64.sqrt()) * 1e-5;
        assert!(rel(w.w2, 8.2e-5) < 1e-9, "W2μ = {}", w.w2);
        assert!(rel(w.contact_scale_j, contacts) < 1e-9);
        assert!(rel(w.particle_scale_j, 2e-6) < 1e-9);

        // A particle term larger than the contact sum: δF·δu = 1e-4 J on particle 1 gives
        // W2μ = 1.8e-4 J.
        let mut c = b.clone();
        c.contact_force[1] = a.contact_force[1] + Vector::new(0.0, 25.0, 0.0);
        let w = micro_second_order_work(&a, &c).unwrap();
        assert!(rel(w.w2, 1.8e-4) < 1e-9, "W2μ = {}", w.w2);
        // Cauchy–Schwarz still bounds W2μ by both sums together.
        assert!(w.w2.abs() <= w.contact_scale_j + w.particle_scale_j);
    }

    #[test]
    fn only_particle_terms_change_gives_their_work() {
        // Contacts, forces and positions identical at both ends; only a particle's force
        // resultant and non-affine displacement change: δF·δu = 1.5 N · 2e-6 m = 3e-6 J, and
        // the contact sum is 0.
        let a = chain_of_three();
        let mut b = a.clone();
        b.contact_force[2] += Vector::new(1.5, 0.0, 0.0);
        b.nonaffine_displacement[2] += Vector::new(2e-6, 0.0, 0.0);
        let w = micro_second_order_work(&a, &b).unwrap();
        assert_eq!(w.contact_scale_j, 0.0);
        assert!(rel(w.w2, 3e-6) < 1e-9, "W2μ = {}", w.w2);
        assert!(rel(w.particle_scale_j, 3e-6) < 1e-9);
    }

    #[test]
    fn nicot_darve_scale_by_hand() {
        // Cell 1 cm → x shortened by 1e-4 (F_xx = 1 − 1e-4) and sheared by F_xz = 2e-4:
        // δε = diag(−ln(1 − 1e-4), 0, 0) with δε_xz = δε_zx = −1e-4, |δε|² = 1.0001e-8 + 2e-8.
        // δσ = diag(30, 0, 0) Pa with δσ_xz = δσ_zx = 20 Pa: |δσ|² = 900 + 800.
        let a = chain_of_three();
        let mut b = a.clone();
        let mut f = Matrix::identity();
        f[(0, 0)] = 1.0 - 1e-4;
        f[(0, 2)] = 2e-4;
        b.cell = f * a.cell;
        b.stress_contact[(0, 0)] += 30.0;
        b.stress_contact[(0, 2)] += 20.0;
        b.stress_contact[(2, 0)] += 20.0;
        let exx = -(1.0f64 - 1e-4).ln();
        let expected = 1e-6 * (1700.0f64).sqrt() * (exx * exx + 2e-8).sqrt();
        let got = nicot_darve_scale_j(&a, &b, 1e-6).unwrap();
        assert!(rel(got, expected) < 1e-9, "{got} vs {expected}");
        assert_eq!(normalised(1.0, Some(0.0)), None);
        assert_eq!(normalised(1.0, None), None);
        assert_eq!(normalised(1.0, Some(4.0)), Some(0.25));
    }
}
