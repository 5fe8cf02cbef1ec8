//! Hooks of the bench crate on the engine (feature `bench-hooks`, off by default): a lone
//! force pass or neighbour build, the reach ladder switched off, LAMMPS's conventions of the
//! contact law, the particle masses and the dashpot's part of the pair stress.
//!
//! Owns: nothing of the state; no hook changes a number of a `.jam` run.
//! May not touch: the step's phases beyond calling them as a step does.

use super::{Conventions, Engine, EngineError};
use crate::math::{Matrix, Vector};

impl Engine {
    /// One contact force pass on the current state, without integrating
    /// (`cargo bench -p jam-bench`). It advances the tangential histories as a step would.
    pub fn bench_force_pass(&mut self) {
        self.settle_before_change();
        self.compute_contact_forces();
    }

    /// One neighbour-list build on the current state (`cargo bench -p jam-bench`).
    pub fn bench_neighbor_rebuild(&mut self) -> Result<(), EngineError> {
        self.settle_before_change();
        self.neighbors
            .rebuild(&mut self.particles, &self.cell, &mut self.store)
    }

    /// With `false`, every step's force pass screens every listed pair, as a pass outside a
    /// step does, instead of only those the reach ladder keeps (`contact::store`). The numbers
    /// are the same either way (`tests/it/engine/invariance.rs`).
    pub fn set_reach_ladder(&mut self, on: bool) {
        self.reach_ladder = on;
    }

    /// Switches the contact law to LAMMPS's `gran/hooke/history` conventions (history
    /// projected without keeping its magnitude, Coulomb cap on the total normal force, no
    /// affine part in the contact velocity) or back to jam's, for side-by-side runs with
    /// LAMMPS. Not part of the language and not saved in checkpoints.
    pub fn set_conventions(&mut self, conventions: Conventions) {
        self.settle_before_change();
        self.conventions = conventions;
    }

    /// The particle masses (kg), in the engine's internal (spatial) order.
    pub fn masses_kg(&self) -> &[f64] {
        &self.particles.m
    }

    /// The normal dashpot's part of the pair stress, `(1/V) Σ_c f_v^c ⊗ l^c` over the touching
    /// contacts ([`dashpot_term`]), from the engine's own arrays in the store's order: what
    /// LAMMPS's `compute pressure NULL pair` costs at a thermo line. The engine must be settled.
    pub fn dashpot_stress_pa(&self, gamma_n_per_s: f64, affine: bool) -> Matrix {
        self.assert_settled("dashpot stress");
        let h = self.cell.h;
        let p = &self.particles;
        let mut s = Matrix::zeros();
        for c in self.store.contacts.iter().filter(|c| c.touching()) {
            let (i, j) = (c.i as usize, c.j as usize);
            s += dashpot_term(
                c.geometry(&h, &p.s, &p.r).branch,
                p.v[j] - p.v[i],
                (p.m[i], p.m[j]),
                gamma_n_per_s,
                affine.then_some(&self.cell.l),
            );
        }
        s / self.cell.volume_m3()
    }
}

/// One touching contact's `f_v ⊗ l`: branch `l` from i to j, relative velocity
/// `v_rel = v_j − v_i`, the affine part `L l` added where `velocity_gradient` is given, dashpot
/// force on j `f_v = −m_eff γ_n (v_rel · n̂) n̂`, `m_eff = m_i m_j / (m_i + m_j)`.
#[inline]
pub fn dashpot_term(
    l: Vector,
    mut v_rel: Vector,
    (mi, mj): (f64, f64),
    gamma_n_per_s: f64,
    velocity_gradient: Option<&Matrix>,
) -> Matrix {
    if let Some(grad) = velocity_gradient {
        v_rel += grad * l;
    }
    let n = l / l.norm();
    let f_v = n * (-(mi * mj / (mi + mj)) * gamma_n_per_s * v_rel.dot(&n));
    f_v * l.transpose()
}
