//! Velocity-Verlet integration of the fluctuating velocities and spins.
//!
//! The equations are `ds/dt = H⁻¹ v'` (the affine motion is carried by H), `dv'/dt = F/m`,
//! `dω/dt = T/I`. A step is a half kick `v' += F Δt/2m` with the forces of the previous step,
//! a drift `s += H⁻¹ v' Δt` (and `u_na += v' Δt`), then — after the cell deformation and the
//! new contact forces — a second half kick. Velocity-dependent forces (dashpots, local damping,
//! drag) use the half-step velocities, as LAMMPS does.
//!
//! Owns: the per-particle update and the per-particle force assembly (CSR sums in a fixed
//! order, damping). May not touch: the cell or contact history.

use super::contact::store::ContactStore;
use super::damping::{self, Damping};
use super::particles::Particles;
use crate::math::{Matrix, Vector};
use rayon::prelude::*;

/// Below this many particles per task rayon keeps the work serial; results are the same.
const MIN_LEN: usize = 1024;

/// First half kick and drift.
pub fn kick_drift(p: &mut Particles, h_inv: &Matrix, dt_s: f64) {
    let half = 0.5 * dt_s;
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
    s.par_iter_mut()
        .zip(v.par_iter_mut())
        .zip(w.par_iter_mut())
        .zip(u_nonaffine.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_LEN)
        .for_each(|(k, (((s, v), w), u))| {
            *v += f[k] * (inv_m[k] * half);
            *w += t[k] * (inv_i[k] * half);
            *s += h_inv * (*v * dt_s);
            *u += *v * dt_s;
        });
}

/// Assembles each particle's force and torque from its contacts (ascending contact order),
/// applies damping and drag, then does the second half kick.
pub fn assemble_and_kick(
    p: &mut Particles,
    store: &ContactStore,
    damping: &Damping,
    kn_n_per_m: f64,
    dt_s: f64,
) {
    let half = 0.5 * dt_s;
    let Particles {
        v,
        w,
        f,
        t,
        f_contact,
        r,
        m,
        inv_m,
        inv_i,
        ..
    } = p;
    let contacts = &store.contacts;
    let start = &store.adjacency_start;
    let adj = &store.adjacency;
    v.par_iter_mut()
        .zip(w.par_iter_mut())
        .zip(f.par_iter_mut())
        .zip(t.par_iter_mut())
        .zip(f_contact.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_LEN)
        .for_each(|(k, ((((v, w), f), t), fc))| {
            let mut fe = Vector::zeros();
            let mut fv = Vector::zeros();
            let mut tq = Vector::zeros();
            for &e in &adj[start[k] as usize..start[k + 1] as usize] {
                let c = &contacts[(e >> 1) as usize];
                if !c.touching() {
                    continue;
                }
                let d = c.branch.norm();
                let n = c.branch / d;
                let el = n * c.fn_elastic + c.ft;
                // Torque of the tangential force at the contact point, lever r along ±n̂:
                // on i: (r_i n̂) × (−f_t), on j: (−r_j n̂) × f_t; both −r (n̂ × f_t).
                let nxft = n.cross(&c.ft);
                if e & 1 == 1 {
                    fe += el;
                    fv += c.f_viscous;
                    tq -= nxft * r[k];
                } else {
                    fe -= el;
                    fv -= c.f_viscous;
                    tq -= nxft * r[k];
                }
            }
            *fc = fe;
            let mut ft = damping::local(fe + fv, *v, damping.local_alpha);
            let mut tt = damping::local(tq, *w, damping.local_alpha);
            if damping.background_drag > 0.0 {
                let rate = damping.background_drag * (kn_n_per_m * inv_m[k]).sqrt();
                ft -= *v * (rate * m[k]);
                tt -= *w * (rate / inv_i[k]);
            }
            *f = ft;
            *t = tt;
            *v += ft * (inv_m[k] * half);
            *w += tt * (inv_i[k] * half);
        });
}
