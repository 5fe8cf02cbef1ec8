//! The particles as struct-of-arrays, one vector per attribute, one index per particle.
//!
//! Positions are fractional coordinates `s` (`x = H s`), so that the affine motion of every
//! particle, and wrapping in a tilted cell, is carried exactly by the cell matrix H. Between two
//! neighbour-list builds `s` is not wrapped (the list's image shifts stay valid); at each build
//! it is wrapped back into `[0, 1)³` and the wrap counters are updated.
//!
//! Owns: per-particle state. May not touch: the cell or the contacts.

use crate::math::{Image, Vector};
use serde::{Deserialize, Serialize};

/// Per-particle state (SI units).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Fractional coordinates s (`x = H s`), unwrapped since the last neighbour build.
    pub s: Vec<Vector>,
    /// Wraps applied so far: the continuous position is `H (s + wraps)`.
    pub wraps: Vec<Image>,
    /// Velocity fluctuation v' about the affine field `L x` (m/s).
    pub v: Vec<Vector>,
    /// Angular velocity ω (rad/s).
    pub w: Vec<Vector>,
    /// Total force used by the integrator: contact + damping + drag (N).
    pub f: Vec<Vector>,
    /// Total torque (N m).
    pub t: Vec<Vector>,
    /// Resultant of the elastic contact forces only (N).
    pub f_contact: Vec<Vector>,
    /// Radius r (m).
    pub r: Vec<f64>,
    /// Mass m after density scaling (kg).
    pub m: Vec<f64>,
    /// 1/m (1/kg).
    pub inv_m: Vec<f64>,
    /// 1/I with `I = 2/5 m r²` (1/(kg m²)).
    pub inv_i: Vec<f64>,
    /// Non-affine displacement `∫ v' dt` since the run start (m).
    pub u_nonaffine: Vec<Vector>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.r.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.r.is_empty()
    }

    /// Moment of inertia of particle k, `I = 2/5 m r²`.
    pub fn inertia(&self, k: usize) -> f64 {
        0.4 * self.m[k] * self.r[k] * self.r[k]
    }
}

impl Particles {
    /// Reorders every attribute so that new index `k` holds what old index `new_to_old[k]`
    /// held (`new_to_old` a permutation of `0..n`).
    pub fn permute(&mut self, new_to_old: &[u32]) {
        fn apply<T: Copy>(a: &mut Vec<T>, new_to_old: &[u32]) {
            let permuted: Vec<T> = new_to_old.iter().map(|&o| a[o as usize]).collect();
            *a = permuted;
        }
        let Particles {
            s,
            wraps,
            v,
            w,
            f,
            t,
            f_contact,
            r,
            m,
            inv_m,
            inv_i,
            u_nonaffine,
        } = self;
        for a in [s, v, w, f, t, f_contact, u_nonaffine] {
            apply(a, new_to_old);
        }
        apply(wraps, new_to_old);
        for a in [r, m, inv_m, inv_i] {
            apply(a, new_to_old);
        }
    }
}
