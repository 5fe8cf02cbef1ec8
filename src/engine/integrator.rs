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

/// Below this many particles per task rayon keeps the work serial; results are the same.
const MIN_LEN: usize = 1024;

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
/// since the last neighbour build (`h_next` the cell after this step's deformation, `s_ref`
/// and `h_ref` the state of the build), reduced by a maximum (exact in any order).
pub fn kick_drift(
    p: &mut Particles,
    h_inv: &Matrix,
    dt_s: f64,
    h_next: &Matrix,
    s_ref: &[Vector],
    h_ref: &Matrix,
) -> Drift {
    let half = 0.5 * dt_s;
    let with_ref = s_ref.len() == p.len();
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
    let (max_displacement2, finite) = s
        .par_iter_mut()
        .zip(v.par_iter_mut())
        .zip(w.par_iter_mut())
        .zip(u_nonaffine.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_LEN)
        .map(|(k, (((s, v), w), u))| {
            *v += f[k] * (inv_m[k] * half);
            *w += t[k] * (inv_i[k] * half);
            *s += h_inv * (*v * dt_s);
            *u += *v * dt_s;
            // Squared: the square root of the maximum is the maximum of the roots, exactly.
            let d2 = if with_ref {
                (h_next * *s - h_ref * s_ref[k]).norm_squared()
            } else {
                0.0
            };
            (d2, s.iter().all(|x| x.is_finite()))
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
    let sums = &store.particle_sums;
    let (elastic, viscous, torque) = (&sums.elastic, &sums.viscous, &sums.torque);
    v.par_iter_mut()
        .zip(w.par_iter_mut())
        .zip(f.par_iter_mut())
        .zip(t.par_iter_mut())
        .zip(f_contact.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_LEN)
        .map(|(k, ((((v, w), f), t), fc))| {
            let fe = elastic[k];
            *fc = fe;
            let mut ft = damping::local(fe + viscous[k], *v, damping.local_alpha);
            let mut tt = damping::local(torque[k], *w, damping.local_alpha);
            if damping.background_drag > 0.0 {
                let rate = damping.background_drag * (kn_n_per_m * inv_m[k]).sqrt();
                ft -= *v * (rate * m[k]);
                tt -= *w * (rate / inv_i[k]);
            }
            *f = ft;
            *t = tt;
            *v += ft * (inv_m[k] * half);
            *w += tt * (inv_i[k] * half);
            v.iter().all(|x| x.is_finite()) && f.iter().all(|x| x.is_finite())
        })
        .reduce(|| true, |a, b| a && b)
}
