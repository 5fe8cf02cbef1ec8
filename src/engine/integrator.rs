//! Velocity-Verlet integration of the fluctuating velocities and spins.
//!
//! The equations are `ds/dt = H⁻¹ v'` (the affine motion is carried by H), `dv'/dt = F/m`,
//! `dω/dt = T/I`. A step is a half kick `v' += F Δt/2m` with the forces of the previous step,
//! a drift `s += H⁻¹ v' Δt` (and `u_na += v' Δt`), then — after the cell deformation and the
//! new contact forces — a second half kick. Velocity-dependent forces (dashpots, local damping,
//! drag) use the half-step velocities, as LAMMPS does.
//!
//! Owns: the per-particle update and the per-particle force assembly (damping, drag; the
//! contact sums come from the store in a fixed order). May not touch: the cell or contact history.

use super::contact::store::ContactStore;
use super::damping::{self, Damping};
use super::particles::Particles;
use crate::math::{Matrix, Vector};
use rayon::prelude::*;

/// Particles per parallel task (each a plain loop over its slices); results are the same on
/// any number of threads.
const CHUNK: usize = 1024;

/// At least this many chunks per rayon task (scheduling only; results are the same).
const MIN_CHUNKS_PER_TASK: usize = 4;

/// A branch-free test that every number of a pass is finite: it sums `0 x`, which is 0 for a
/// finite x and NaN for an infinite or NaN one (and NaN stays NaN in a sum; the product
/// cannot overflow as a sum of the coordinates could). The per-number `is_finite` it
/// replaces was two compares and a branch per coordinate.
#[derive(Clone, Copy, Debug, Default)]
struct NotFinite(f64);

impl NotFinite {
    #[inline(always)]
    fn add(&mut self, x: &Vector) {
        self.0 += (0.0 * x.x + 0.0 * x.y) + 0.0 * x.z;
    }

    /// Every number added was finite.
    #[inline(always)]
    fn none(self) -> bool {
        self.0 == 0.0
    }
}

/// What the drift reports for the neighbour list and the stability check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// Largest `|H' s − H_b s_b|` over the particles (m): the displacement since the last
    /// neighbour build, with `H'` the cell after this step's deformation. Infinite when the
    /// reference state does not match the particles.
    pub max_displacement_m: f64,
    /// Every new s is finite.
    pub finite: bool,
}

/// First half kick and drift. Also measures, in the same pass, each particle's displacement
/// since the last neighbour build (`h_next` the cell after this step's deformation, `x_ref`
/// the positions `H_ref s_ref` of the build), reduced by a maximum (exact in any order).
pub fn kick_drift(
    p: &mut Particles,
    h_inv: &Matrix,
    dt_s: f64,
    h_next: &Matrix,
    x_ref: &[Vector],
) -> Drift {
    let half = 0.5 * dt_s;
    let with_ref = x_ref.len() == p.len();
    let Particles {
        s,
        v,
        w,
        f,
        t,
        inv_m,
        inv_i,
        u_nonaffine,
        ..
    } = p;
    let n = s.len();
    let (f, t, inv_m, inv_i) = (&f[..n], &t[..n], &inv_m[..n], &inv_i[..n]);
    let x_ref = if with_ref { &x_ref[..n] } else { &[][..] };
    let (max_displacement2, finite) = s
        .par_chunks_mut(CHUNK)
        .zip(v.par_chunks_mut(CHUNK))
        .zip(w.par_chunks_mut(CHUNK))
        .zip(u_nonaffine.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(MIN_CHUNKS_PER_TASK)
        .map(|(b, (((s, v), w), u))| {
            let first = b * CHUNK;
            let len = s.len();
            let (v, w, u) = (&mut v[..len], &mut w[..len], &mut u[..len]);
            let (f, t) = (&f[first..first + len], &t[first..first + len]);
            let (inv_m, inv_i) = (&inv_m[first..first + len], &inv_i[first..first + len]);
            let mut max_d2 = 0.0f64;
            let mut not_finite = NotFinite::default();
            for k in 0..len {
                v[k] += f[k] * (inv_m[k] * half);
                w[k] += t[k] * (inv_i[k] * half);
                s[k] += h_inv * (v[k] * dt_s);
                u[k] += v[k] * dt_s;
                // Squared: the square root of the maximum is the maximum of the roots, exactly.
                if with_ref {
                    let d2 = (h_next * s[k] - x_ref[first + k]).norm_squared();
                    // A compare, not `f64::max`, whose NaN rule is a chain of four dependent
                    // instructions per particle; a NaN here comes from a non-finite s, which
                    // `not_finite` reports.
                    if d2 > max_d2 {
                        max_d2 = d2;
                    }
                }
                not_finite.add(&s[k]);
            }
            (max_d2, not_finite.none())
        })
        .reduce(|| (0.0, true), |a, b| (a.0.max(b.0), a.1 && b.1));
    Drift {
        max_displacement_m: if with_ref {
            max_displacement2.sqrt()
        } else {
            f64::INFINITY
        },
        finite,
    }
}

/// Takes each particle's contact force and torque (summed by the force pass in ascending
/// contact order, [`ContactStore::particle_sums`]), applies damping and drag, then does the
/// second half kick. Returns whether every new force and velocity is finite.
pub fn assemble_and_kick(
    p: &mut Particles,
    store: &ContactStore,
    damping: &Damping,
    kn_n_per_m: f64,
    dt_s: f64,
) -> bool {
    let half = 0.5 * dt_s;
    let Particles {
        v,
        w,
        f,
        t,
        f_contact,
        m,
        inv_m,
        inv_i,
        ..
    } = p;
    let n = v.len();
    let sums = &store.particle_sums;
    let (elastic, viscous, torque) = (&sums.elastic[..n], &sums.viscous[..n], &sums.torque[..n]);
    let (m, inv_m, inv_i) = (&m[..n], &inv_m[..n], &inv_i[..n]);
    v.par_chunks_mut(CHUNK)
        .zip(w.par_chunks_mut(CHUNK))
        .zip(f.par_chunks_mut(CHUNK))
        .zip(t.par_chunks_mut(CHUNK))
        .zip(f_contact.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(MIN_CHUNKS_PER_TASK)
        .map(|(b, ((((v, w), f), t), fc))| {
            let first = b * CHUNK;
            let len = v.len();
            let (w, f, t, fc) = (&mut w[..len], &mut f[..len], &mut t[..len], &mut fc[..len]);
            let range = first..first + len;
            let (elastic, viscous, torque) = (
                &elastic[range.clone()],
                &viscous[range.clone()],
                &torque[range.clone()],
            );
            let (m, inv_m, inv_i) = (&m[range.clone()], &inv_m[range.clone()], &inv_i[range]);
            let mut not_finite = NotFinite::default();
            for k in 0..len {
                let fe = elastic[k];
                fc[k] = fe;
                let mut ft = damping::local(fe + viscous[k], v[k], damping.local_alpha);
                let mut tt = damping::local(torque[k], w[k], damping.local_alpha);
                if damping.background_drag > 0.0 {
                    let rate = damping.background_drag * (kn_n_per_m * inv_m[k]).sqrt();
                    ft -= v[k] * (rate * m[k]);
                    tt -= w[k] * (rate / inv_i[k]);
                }
                f[k] = ft;
                t[k] = tt;
                v[k] += ft * (inv_m[k] * half);
                w[k] += tt * (inv_i[k] * half);
                not_finite.add(&v[k]);
                not_finite.add(&ft);
            }
            not_finite.none()
        })
        .reduce(|| true, |a, b| a && b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_finite_flags_infinities_and_nans_only() {
        let mut ok = NotFinite::default();
        for x in [
            0.0,
            -0.0,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            -1.5e300,
        ] {
            ok.add(&Vector::new(x, -x, 1.0));
        }
        assert!(ok.none());
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            for axis in 0..3 {
                let mut t = ok;
                let mut x = Vector::new(1.0, 2.0, 3.0);
                x[axis] = bad;
                t.add(&x);
                // Finite numbers after it do not hide it.
                t.add(&Vector::new(1.0, -1.0, f64::MAX));
                assert!(!t.none(), "{bad} on axis {axis} not flagged");
            }
        }
    }
}
