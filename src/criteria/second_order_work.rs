//! Second-order work over an increment between two records: the micro form (paper Eq. 2) and
//! the macro form (Eq. 1), with their normalised forms for the detectors (paper §3).
//!
//! Owns: `w2_micro`, `w2_micro_norm`, `w2_macro`, `w2_macro_norm`. May not touch: the records.
//!
//! Sign (criteria spec): `W2μ = − Σ_c δf^c · δl^c + Σ_p δF^p · δu^p`, with `f^c` the force on
//! j (the paper's Eq. 2 uses the force on p), so that loading a stable elastic packing gives
//! `W2μ > 0`.
//!
//! Consistent image shifts. A contact `(i, j, image)` of a record has branch
//! `l = x_j + H·image − x_i` with wrapped positions `x`. Writing the unwrapped, time-continuous
//! positions `X = x + H·w` (w: the record's wrap counters), the same branch is
//! `l = X_j − X_i + H·U` with `U = image − w_j + w_i`, which does not change when a particle is
//! wrapped. Contacts of both records are keyed by `(i, j, U)`; the union of the keys is walked
//! in sorted order (deterministic), and each pair's branch is computed from the unwrapped
//! positions with the same U at both ends, so `δl` is never polluted by a wrap. A pair out of
//! contact at one end has zero force there.

use super::error::CriteriaError;
use crate::criteria::series::SeriesRow;
use crate::engine::record::Record;
use crate::math::{Image, Vector};

/// Micro second-order work of one increment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MicroWork {
    /// `W2μ` (J).
    pub w2: f64,
    /// `W2μ / (Σ_c |δf^c||δl^c| + Σ_p |δF^p||δu^p|)`, in [−1, 1] by Cauchy–Schwarz; `None`
    /// when nothing changed. NOTE: the spec writes only the contact sum in the denominator;
    /// the particle sum is added so that the bound holds also away from equilibrium (in a
    /// quasi-static packing `F^p ≈ 0` and both agree).
    pub norm: Option<f64>,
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
    let (mut w2, mut scale) = (0.0, 0.0);
    let mut add = |i: u32, j: u32, u: Image, fa: Vector, fb: Vector| {
        let dl = branch(&xb, &b.cell, i, j, u) - branch(&xa, &a.cell, i, j, u);
        let df = fb - fa;
        w2 -= df.dot(&dl);
        scale += df.norm() * dl.norm();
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
    for k in 0..n {
        let df = b.contact_force[k] - a.contact_force[k];
        let du = b.nonaffine_displacement[k] - a.nonaffine_displacement[k];
        w2 += df.dot(&du);
        scale += df.norm() * du.norm();
    }
    Ok(MicroWork {
        w2,
        norm: (scale > 0.0).then(|| w2 / scale),
    })
}

/// Macro second-order work of one increment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacroWork {
    /// `W2 = (dε_v dp + dε_q dq) V` (J), paper Eq. 1.
    pub w2: f64,
    /// `W2 / ((|dε_v||dp| + |dε_q||dq|) V)`, in [−1, 1]; `None` when nothing changed.
    pub norm: Option<f64>,
}

/// Macro second-order work between two rows of the same stage, `V` the cell volume over the
/// increment (the caller passes the mean of both ends). For axisymmetric strain increments
/// (`dε_x = dε_y`, no shear) it equals `V δσ:δε` exactly, whatever the stress.
pub fn macro_second_order_work(a: &SeriesRow, b: &SeriesRow, volume_m3: f64) -> MacroWork {
    let (dev, dp) = (b.eps_v - a.eps_v, b.p - a.p);
    let (deq, dq) = (b.eps_q - a.eps_q, b.q - a.q);
    let w2 = (dev * dp + deq * dq) * volume_m3;
    let scale = (dev.abs() * dp.abs() + deq.abs() * dq.abs()) * volume_m3;
    MacroWork {
        w2,
        norm: (scale > 0.0).then(|| w2 / scale),
    }
}
