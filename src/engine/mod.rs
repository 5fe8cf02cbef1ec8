//! The DEM engine: a periodic cell of frictional polydisperse spheres under affine deformation,
//! with strain and stress servos.
//!
//! Owns: the cell, the particle arrays, the contact store, forces, the integrator, servos,
//! checkpoints and the read-only [`record::Record`] it hands to the criteria.
//! May not touch: the language, the criteria, the outputs. It knows nothing of `.jam` files.
//!
//! An [`Engine`] is built from a [`sample::Packing`], a [`material::Material`] and
//! [`params::EngineParams`]; a stage sets a [`control::CellControl`] and calls
//! [`Engine::step`], reading [`Engine::observables`] each step for its stop conditions and
//! [`Engine::record`] at each record (or [`Engine::advance`], with [`Engine::settle`] before
//! what reads velocities). See `docs/engine.md` for the laws and conventions.

mod adjust;
pub mod balance;
#[cfg(feature = "bench-hooks")]
pub mod bench_hooks;
pub mod cell;
pub mod checkpoint;
pub mod contact;
pub mod control;
pub mod damping;
pub mod error;
pub mod fire;
pub mod integrator;
pub mod material;
pub mod neighbors;
mod ordering;
pub mod params;
pub mod particles;
pub mod phi_j;
pub mod record;
pub mod sample;
pub mod servo;
pub mod stability;
#[cfg(any(test, feature = "testing"))]
mod test_hooks;
#[cfg(any(test, feature = "testing"))]
pub mod testing;

use crate::math::{Matrix, Vector};
use cell::Cell;
pub use contact::linear_spring::Conventions;
use contact::linear_spring::LinearSpring;
use contact::store::{Contact, ContactStore, ContactSums, ForceInputs, Reach};
pub use control::{AxisControl, CellControl};
pub use damping::Damping;
pub use error::EngineError;
pub use material::Material;
use neighbors::Neighbors;
pub use params::{EngineParams, TimeStep};
use particles::Particles;
use rayon::prelude::*;
use record::{ContactRecord, Record};
use sample::Packing;
use servo::{Deformation, ServoInputs};
use std::sync::OnceLock;

/// Cheap per-step observables for stop conditions (no allocation, no contact list).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observables {
    /// Steps since the start of the run.
    pub step: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// Solid fraction φ = Σ (4/3)π r³ / V.
    pub phi: f64,
    /// Contact (Love–Weber) stress σ (Pa), symmetric, compression positive.
    pub stress_pa: Matrix,
    /// Mean stress `p = tr σ / 3` (Pa).
    pub p_pa: f64,
    /// Deviator `q = σ_zz − (σ_xx + σ_yy)/2` (Pa).
    pub q_pa: f64,
    /// Compressive log strains `ε_a = −ln(H_aa/H_aa,0)` since the run start.
    pub strains: [f64; 3],
    /// Volumetric strain `ε_v = ε_x + ε_y + ε_z` = −ln(V/V_0) for a triangular H.
    pub eps_v: f64,
    /// Shear strain γ (xz) since the run start.
    pub gamma: f64,
    /// Number of touching contacts.
    pub n_contacts: usize,
    /// Kinetic energy of the fluctuations, translation + rotation (J).
    pub e_kin_j: f64,
    /// Elastic energy (J).
    pub e_pot_j: f64,
    /// Deviator target of a cyclic control (Pa), if one runs.
    pub q_target_pa: Option<f64>,
}

/// The simulation state and its step.
#[derive(Clone, Debug)]
pub struct Engine {
    cell: Cell,
    particles: Particles,
    store: ContactStore,
    neighbors: Neighbors,
    material: Material,
    params: EngineParams,
    control: CellControl,
    control_start_s: f64,
    deformation: Deformation,
    /// Integral of each stress-controlled axis's error since the control started (Pa·steps),
    /// the servo's integral term ([`servo::deformation_pi`]).
    servo_integral_pa_steps: [f64; 3],
    dt_s: f64,
    step: u64,
    time_s: f64,
    sums: ContactSums,
    solid_volume_m3: f64,
    dashpot_rate_per_s: Option<f64>,
    /// For each internal index, the particle's index in the packing the engine was built
    /// from (the particles are kept in a spatial order, [`ordering`]).
    ids: Vec<u32>,
    conventions: Conventions,
    /// The last step's second half kick is still to do ([`Engine::advance`]): velocities and
    /// spins are those of the half step, the stored forces are stale. Not state: a settled
    /// engine is what [`Engine::step`] leaves, and what is saved and recorded.
    kick_pending: bool,
    /// The force pass of a step reads only the pairs that may touch (the store's reach
    /// ladder). Not state: it changes no number (`Engine::set_reach_ladder`, a bench hook).
    reach_ladder: bool,
    /// Every step's force pass sums the elastic stress, energy and stiffness (the default).
    /// `false`: only the pass of a step whose servo reads the stress does; the others leave
    /// them to be formed when read ([`Engine::set_elastic_sums_every_step`]). Not state: it
    /// changes no number.
    elastic_sums_every_step: bool,
    /// `Some` when the last pass left its elastic sums (`Σ f ⊗ l`, the energy, `Σ k_n |l|²`)
    /// to be formed when read (`sums` holds zeros for them): those sums, once a read has
    /// formed them (`ContactStore::elastic_sums`).
    elastic_sums_left: Option<OnceLock<(Matrix, f64, f64)>>,
    /// The overlap check ([`stability`]): the runaway bound or the user's `max_overlap`.
    /// Not state: it changes no number.
    overlap_limit: stability::OverlapLimit,
    /// The energy at the start of the current runaway window. Not state.
    energy_window: stability::EnergyWindow,
}

/// What a step hands its force pass for the reach ladder besides the build's coordinates
/// ([`Reach`]).
#[derive(Clone, Copy, Debug)]
struct Ladder {
    approach_max_m: f64,
    strain_term_m: f64,
    beyond_allowance: bool,
}

impl Engine {
    /// Builds the engine state from a packing: fractional coordinates, masses (density scaled),
    /// the time step, the neighbour list and the initial forces. Errors on bad input, a cell
    /// narrower than 4 largest diameters, or a time step too large for the stiffness.
    pub fn new(
        packing: &Packing,
        material: Material,
        params: EngineParams,
    ) -> Result<Engine, EngineError> {
        material.validate()?;
        params.validate()?;
        let n = packing.radii.len();
        if n < 2 {
            return Err(EngineError::InvalidInput(format!(
                "a packing needs at least 2 particles, got {n}"
            )));
        }
        if n > contact::store::MAX_PARTICLES {
            return Err(EngineError::InvalidInput(format!(
                "a packing of {n} particles is beyond the engine's {} (the contact store \
                 indexes particles in 27 bits); split the sample or use fewer particles",
                contact::store::MAX_PARTICLES
            )));
        }
        if packing.positions.len() != n || packing.density_kg_per_m3.len() != n {
            return Err(EngineError::InvalidInput(format!(
                "packing arrays disagree: {} positions, {} radii, {} densities",
                packing.positions.len(),
                n,
                packing.density_kg_per_m3.len()
            )));
        }
        if let Some(v) = &packing.velocities {
            if v.len() != n || v.iter().any(|x| x.iter().any(|c| !c.is_finite())) {
                return Err(EngineError::InvalidInput(
                    "packing velocities must be finite, one per particle".into(),
                ));
            }
        }
        for k in 0..n {
            let (r, rho) = (packing.radii[k], packing.density_kg_per_m3[k]);
            if !(r.is_finite() && r > 0.0 && rho.is_finite() && rho > 0.0) {
                return Err(EngineError::InvalidInput(format!(
                    "particle {k}: radius {r} m and density {rho} kg/m3 must be positive"
                )));
            }
            if packing.positions[k].iter().any(|x| !x.is_finite()) {
                return Err(EngineError::InvalidInput(format!(
                    "particle {k} has a non-finite position"
                )));
            }
        }
        let cell = Cell::new(packing.cell)?;
        let h_inv = cell.inverse();
        let mut p = Particles::default();
        for k in 0..n {
            let r = packing.radii[k];
            let m = params.density_scale * packing.density_kg_per_m3[k] * 4.0 / 3.0
                * std::f64::consts::PI
                * r
                * r
                * r;
            p.s.push(h_inv * packing.positions[k]);
            p.wraps.push([0; 3]);
            p.v.push(
                packing
                    .velocities
                    .as_ref()
                    .map_or(Vector::zeros(), |v| v[k]),
            );
            p.w.push(Vector::zeros());
            p.f.push(Vector::zeros());
            p.t.push(Vector::zeros());
            p.f_contact.push(Vector::zeros());
            p.r.push(r);
            p.m.push(m);
            p.inv_m.push(1.0 / m);
            p.inv_i.push(1.0 / (0.4 * m * r * r));
            p.u_nonaffine.push(Vector::zeros());
        }
        let m_min = p.m.iter().cloned().fold(f64::INFINITY, f64::min);
        let dt_s = params.resolve_time_step(m_min, material.kn_n_per_m)?;
        let d_max = 2.0 * p.r.iter().cloned().fold(0.0, f64::max);
        let d_min = 2.0 * p.r.iter().cloned().fold(f64::INFINITY, f64::min);
        cell.check_size(d_max)?;
        let solid_volume_m3 =
            p.r.iter()
                .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
                .sum();
        let mut e = Engine {
            cell,
            particles: p,
            store: ContactStore::default(),
            neighbors: Neighbors::new(params.skin_fraction * d_min, d_max),
            material,
            params,
            control: CellControl::hold(),
            control_start_s: 0.0,
            servo_integral_pa_steps: [0.0; 3],
            deformation: Deformation {
                factors: [1.0; 3],
                l_xz_per_s: 0.0,
                q_target_pa: None,
            },
            dt_s,
            step: 0,
            time_s: 0.0,
            sums: ContactSums::default(),
            solid_volume_m3,
            dashpot_rate_per_s: None,
            ids: (0..n as u32).collect(),
            conventions: Conventions::Jam,
            kick_pending: false,
            reach_ladder: true,
            elastic_sums_every_step: true,
            elastic_sums_left: None,
            overlap_limit: stability::OverlapLimit::default(),
            energy_window: stability::EnergyWindow::default(),
        };
        e.neighbors
            .rebuild(&mut e.particles, &e.cell, &mut e.store)?;
        // After the cell's size check of the build: a cell too small has overlapping images.
        stability::check_input(packing)?;
        e.reorder_particles();
        e.compute_contact_forces();
        // Forces at t = 0 for the first half kick (a zero-length kick).
        integrator::assemble_and_kick(
            &mut e.particles,
            &e.store,
            &e.params.damping,
            e.material.kn_n_per_m,
            0.0,
        );
        e.choose_deformation();
        Ok(e)
    }

    /// One time step, as a list of phases (velocity Verlet around the force evaluation). It
    /// leaves the engine settled: velocities, spins and forces of the full step.
    pub fn step(&mut self) -> Result<(), EngineError> {
        let drift_finite = self.advance_phases()?;
        let kick_finite = self.second_half_kick();
        self.check_stability(drift_finite && kick_finite)
    }

    /// One time step that leaves its second half kick pending, to be done in the same pass as
    /// the next step's first half kick (one pass over the particles instead of two; the same
    /// numbers bit for bit as [`Engine::step`]). Until [`Engine::settle`] (or the next
    /// `step`), only the cell, the contact stress and sums, φ and the counters may be read:
    /// [`Engine::record`], [`Engine::observables`], [`Engine::kinetic_energy_j`] and
    /// [`Engine::checkpoint`] refuse an unsettled engine, and every setter of what the kick
    /// uses (damping, stiffness, friction, conventions, dashpot rate, velocities) settles
    /// first. A non-finite force or velocity of the pending kick is reported by the call that
    /// does it.
    pub fn advance(&mut self) -> Result<(), EngineError> {
        let finite = self.advance_phases()?;
        self.kick_pending = true;
        self.check_stability(finite)
    }

    /// Does the pending second half kick of [`Engine::advance`], if any.
    pub fn settle(&mut self) -> Result<(), EngineError> {
        if !self.kick_pending {
            return Ok(());
        }
        let finite = self.second_half_kick();
        stability::check(finite, 0.0, self.overlap_limit, self.step)
    }

    /// The checks after a step ([`stability`]): non-finite numbers and the overlap every step,
    /// the kinetic energy's growth at the end of each window (the velocities of a pending kick
    /// are those of the half step, close enough for a factor of a thousand). NOTE: the elastic
    /// energy is left out so that the check never forms the elastic sums a pass left to their
    /// reads; an unstable integration grows both.
    fn check_stability(&mut self, finite: bool) -> Result<(), EngineError> {
        stability::check(
            finite,
            self.sums.max_overlap_ratio,
            self.overlap_limit,
            self.step,
        )?;
        if !self.energy_window.due(self.step) {
            return Ok(());
        }
        let p = &self.particles;
        let e_kin_j: f64 = (0..p.len()).map(|k| kinetic_energy_of(p, k)).sum();
        let r_min_m = p.r.iter().copied().fold(f64::INFINITY, f64::min);
        let floor_j = stability::energy_floor_j(p.len(), self.material.kn_n_per_m, r_min_m);
        self.energy_window.check(e_kin_j, floor_j, self.step)
    }

    /// Makes the overlap check strict: a step whose largest `δ / min(r_i, r_j)` passes
    /// `ratio` stops the run (`material { max_overlap = … }`); `None`: the runaway bound
    /// [`stability::RUNAWAY_OVERLAP_RATIO`].
    pub fn set_overlap_limit(&mut self, ratio: Option<f64>) -> Result<(), EngineError> {
        self.overlap_limit = match ratio {
            None => stability::OverlapLimit::default(),
            Some(r) if r.is_finite() && r > 0.0 && r <= stability::RUNAWAY_OVERLAP_RATIO => {
                stability::OverlapLimit {
                    ratio: r,
                    user: true,
                }
            }
            Some(r) => {
                return Err(EngineError::InvalidInput(format!(
                    "max_overlap must be in (0, {} %], got {} %",
                    100.0 * stability::RUNAWAY_OVERLAP_RATIO,
                    100.0 * r
                )))
            }
        };
        Ok(())
    }

    /// The largest overlap `δ / min(r_i, r_j)` of the last force pass.
    pub fn max_overlap_ratio(&self) -> f64 {
        self.sums.max_overlap_ratio
    }

    /// The phases of a step up to the contact forces and the servo; returns whether every
    /// number of the drift (and of a pending kick done in its pass) is finite.
    fn advance_phases(&mut self) -> Result<bool, EngineError> {
        self.retire_elastic_sums();
        let dt = self.dt_s;
        // The cell after this step's deformation, with the rate the servos chose:
        // H ← (I + Δt L) H (the drift measures displacements against it).
        let mut next = self.cell.clone();
        next.deform(self.deformation.factors, self.deformation.l_xz_per_s, dt);
        // Integrate (first half): the last step's second half kick if it was deferred, then
        // kick with the last forces, drift s by H⁻¹ v' Δt.
        // The force pass's records `[H' s, r]`, which the drift forms where it measures the
        // displacements (out of the store for the pass, which reads the store's sums).
        let mut positions = self.store.take_positions();
        // The last pass's contact sums, which a deferred kick reads and leaves zero.
        let deferred = self.kick_pending;
        let mut sums = self.store.take_particle_sums(self.particles.len());
        let kick = if deferred {
            integrator::Kick::Deferred {
                damping: &self.params.damping,
                kn_n_per_m: self.material.kn_n_per_m,
            }
        } else {
            integrator::Kick::Stored
        };
        let drift = integrator::kick_drift(
            &mut self.particles,
            kick,
            &mut sums,
            &self.cell.inverse(),
            dt,
            &next.h,
            integrator::BuildRef {
                s_ref: &self.neighbors.s_ref,
                allowance_m: self.store.ladder_allowances_m(),
            },
            &mut positions,
        );
        self.store.put_positions(positions);
        self.store.put_particle_sums(sums, deferred);
        self.kick_pending = false;
        // Deform the cell.
        self.cell = next;
        self.cell.check_size(self.neighbors.d_max_m)?;
        // Neighbours: rebuild the Verlet list if a pair may have come within reach.
        // Every few builds, put the particles back in spatial order (memory locality).
        let rebuilt = self.neighbors.update_after_drift(
            drift.max_displacement_m,
            &mut self.particles,
            &self.cell,
            &mut self.store,
        )?;
        if rebuilt && self.neighbors.builds % ordering::REORDER_EVERY == 1 {
            self.reorder_particles();
        }
        // Contact forces, in parallel into the store, reductions in fixed order (from the
        // drift's records, unless a rebuild wrapped or reordered the particles since).
        let ladder = self
            .neighbors
            .approach_max_m()
            .filter(|_| self.reach_ladder)
            .map(|approach_max_m| Ladder {
                approach_max_m,
                strain_term_m: self.neighbors.strain_term_m(&self.cell),
                beyond_allowance: drift.beyond_allowance || rebuilt,
            });
        // The elastic sums in the pass when the servo reads them (or every step, the default).
        let elastic_sums = self.elastic_sums_every_step || self.control.reads_stress();
        self.compute_contact_forces_with(drift.positions_written && !rebuilt, ladder, elastic_sums);
        self.step += 1;
        self.time_s += dt;
        // Servo: choose the deformation of the next step from the new stress.
        self.servo_integral_pa_steps = self.choose_deformation();
        Ok(drift.finite)
    }

    /// Integrate (second half): per-particle sums in fixed order, damping, kick. Returns
    /// whether every new force and velocity is finite.
    fn second_half_kick(&mut self) -> bool {
        self.kick_pending = false;
        integrator::assemble_and_kick(
            &mut self.particles,
            &self.store,
            &self.params.damping,
            self.material.kn_n_per_m,
            self.dt_s,
        )
    }

    /// Settles before a change of the material, damping or velocities, so that the pending
    /// kick is done under the state it belongs to (a non-finite result of it shows in the next
    /// step's checks: its NaN stays in the velocities).
    fn settle_before_change(&mut self) {
        let _ = self.settle();
        self.form_elastic_sums();
    }

    /// Panics when the last step's second half kick is pending: a caller's error (it must
    /// call [`Engine::settle`] first), not a condition of the input.
    fn assert_settled(&self, what: &str) {
        assert!(
            !self.kick_pending,
            "Engine::{what} on an unsettled engine: call Engine::settle after Engine::advance"
        );
    }

    /// How many listed pairs the last step's force pass read (the reach ladder's active
    /// pairs), when it used the ladder; `None` when it screened all of them.
    pub fn n_pairs_read(&self) -> Option<usize> {
        self.store.ladder_pairs()
    }

    /// Verlet skin (m): pairs are listed while their gap is below it.
    pub fn skin_m(&self) -> f64 {
        self.neighbors.skin_m
    }

    /// Number of pairs in the Verlet list (touching or within the skin).
    pub fn n_candidate_pairs(&self) -> usize {
        self.store.contacts.len()
    }

    /// Runs `n` steps, stopping at the first error; leaves the engine settled.
    pub fn run(&mut self, n: u64) -> Result<(), EngineError> {
        for _ in 0..n {
            self.advance()?;
        }
        self.settle()
    }

    fn compute_contact_forces(&mut self) {
        self.compute_contact_forces_with(false, None, true);
    }

    /// With `false`, a step's force pass sums the elastic stress `Σ f ⊗ l`, the elastic
    /// energy and the servo's stiffness `Σ k_n |l|²` only when the cell's control reads the
    /// stress (a stress servo); any other step leaves them, and a read of them (the stress,
    /// the energy, an observation, a record, a checkpoint) forms them from the pass's
    /// records, once, with the same numbers bit for bit. For a caller that reads them at its
    /// records only, between which the cell is strain-controlled, as LAMMPS computes its
    /// virial on the steps of a thermo line alone. The default, `true`, sums them in every pass
    /// (a caller that reads the stress every step would otherwise form it twice). Not state.
    pub fn set_elastic_sums_every_step(&mut self, every_step: bool) {
        self.elastic_sums_every_step = every_step;
    }

    /// The last pass's contact sums, with the elastic ones formed now if it left them.
    fn contact_sums(&self) -> ContactSums {
        let Some(formed) = &self.elastic_sums_left else {
            return self.sums;
        };
        let (fl, e_pot_j, kn_l2) = *formed.get_or_init(|| {
            let inp = self.force_inputs(None, true);
            self.store.elastic_sums(&inp)
        });
        ContactSums {
            fl,
            e_pot_j,
            kn_l2,
            ..self.sums
        }
    }

    /// At the start of a step, before the drift moves the particles: elastic sums that the
    /// last pass left and no read formed can no longer be formed from the pass's records, so
    /// they become NaN (what a read finds if the step fails before its own pass); formed ones
    /// stay those of the last pass, as summed ones do.
    fn retire_elastic_sums(&mut self) {
        let Some(formed) = self.elastic_sums_left.take() else {
            return;
        };
        let (fl, e_pot_j, kn_l2) =
            formed
                .into_inner()
                .unwrap_or((Matrix::repeat(f64::NAN), f64::NAN, f64::NAN));
        (self.sums.fl, self.sums.e_pot_j, self.sums.kn_l2) = (fl, e_pot_j, kn_l2);
    }

    /// Forms the elastic sums the last pass left, before a change of what they are formed
    /// from (the material, the conventions).
    fn form_elastic_sums(&mut self) {
        self.sums = self.contact_sums();
        self.elastic_sums_left = None;
    }

    /// The contact forces; `positions_current`: the store's records `[H s, r]` are those of
    /// the current s and H (the drift of this step wrote them, and nothing moved a particle
    /// since), so the pass need not form them again. `ladder`: how far the spheres and the
    /// cell have moved since the neighbour build (a step's pass), which lets the pass skip
    /// the pairs that were farther apart than that (the reach ladder, [`Reach`]); `None`
    /// screens every pair.
    /// `elastic_sums`: the pass sums the elastic stress, energy and stiffness
    /// ([`ForceInputs::elastic_sums`]); else a read of them forms them ([`Engine::contact_sums`]).
    fn compute_contact_forces_with(
        &mut self,
        positions_current: bool,
        ladder: Option<Ladder>,
        elastic_sums: bool,
    ) {
        // (The store out of the engine for the pass, whose inputs borrow the rest of it.)
        let mut store = std::mem::take(&mut self.store);
        self.sums =
            store.compute_forces(&self.force_inputs(ladder, elastic_sums), positions_current);
        self.store = store;
        self.elastic_sums_left = (!elastic_sums).then(OnceLock::new);
    }

    /// The force pass's inputs from the engine's state.
    fn force_inputs(&self, ladder: Option<Ladder>, elastic_sums: bool) -> ForceInputs<'_> {
        ForceInputs {
            particles: &self.particles,
            h: &self.cell.h,
            l: &self.cell.l,
            law: LinearSpring {
                kn_n_per_m: self.material.kn_n_per_m,
                ks_n_per_m: self.material.ks_n_per_m,
                friction: self.material.friction,
                conventions: self.conventions,
            },
            damping: self.params.damping,
            dt_s: self.dt_s,
            dashpot_rate_per_s: self.dashpot_rate_per_s,
            half_inv_kn: 0.5 / self.material.kn_n_per_m,
            half_inv_ks: if self.material.ks_n_per_m > 0.0 {
                0.5 / self.material.ks_n_per_m
            } else {
                0.0
            },
            affine_contact_velocity: self.conventions == Conventions::Jam,
            reach: ladder.map(|l| Reach {
                approach_max_m: l.approach_max_m,
                s_ref: &self.neighbors.s_ref,
                strain_term_m: l.strain_term_m,
                beyond_allowance: l.beyond_allowance,
            }),
            skin_m: self.neighbors.skin_m,
            elastic_sums,
        }
    }

    /// Sets the deformation of the next step from the current stress and returns the servo's
    /// integrals after this step (kept only by a step, not by a change of control).
    fn choose_deformation(&mut self) -> [f64; 3] {
        // A strain-controlled cell reads neither the stress nor the stiffness.
        let (stress_pa, kn_l2) = if self.control.reads_stress() {
            (self.stress_contact_pa(), self.contact_sums().kn_l2)
        } else {
            (Matrix::zeros(), 0.0)
        };
        let inp = ServoInputs {
            stress_pa,
            stiffness_pa: servo::stress::stiffness_pa(kn_l2, self.cell.volume_m3()),
            h: self.cell.h,
            dt_s: self.dt_s,
            control_time_s: self.time_s - self.control_start_s,
            gain: self.params.servo_gain,
            integral_pa_steps: self.servo_integral_pa_steps,
            // Read only by a servo on the stress (it costs a pass over the particles).
            integral_time_steps: if self.control.reads_stress() {
                self.servo_integral_time_steps()
            } else {
                1.0
            },
        };
        let (deformation, integral) = servo::deformation_pi(&self.control, &inp);
        self.deformation = deformation;
        integral
    }

    /// The servo's integral time: one period of the slowest mode
    /// ([`balance::slowest_period_steps`], d = 2⟨r⟩), at least a step.
    fn servo_integral_time_steps(&self) -> f64 {
        let d = 2.0 * self.particles.r.iter().sum::<f64>() / self.particles.len().max(1) as f64;
        let steps = balance::slowest_period_steps(
            self.cell.volume_m3().cbrt(),
            d,
            self.mean_mass_kg(),
            self.material.kn_n_per_m,
            self.dt_s,
        );
        steps.max(1.0)
    }

    /// Sets the cell control of the next steps (a new stage); a cyclic target starts at t = 0.
    pub fn set_control(&mut self, control: CellControl) -> Result<(), EngineError> {
        control.validate()?;
        self.control = control;
        self.control_start_s = self.time_s;
        self.servo_integral_pa_steps = [0.0; 3];
        self.choose_deformation();
        Ok(())
    }

    /// The current cell control.
    pub fn control(&self) -> &CellControl {
        &self.control
    }

    /// Changes the damping forms (e.g. for a `relax` stage).
    pub fn set_damping(&mut self, damping: Damping) -> Result<(), EngineError> {
        self.settle_before_change();
        damping.validate()?;
        self.params.damping = damping;
        Ok(())
    }

    /// Replaces the normal dashpot `c = 2 ζ sqrt(m_eff k_n)` of [`Damping`] by LAMMPS's
    /// `c = m_eff γ_n` (pair gran/hooke/history, γ_n per unit effective mass, 1/s), for
    /// side-by-side runs with LAMMPS; `None` restores the ζ form. Not part of the language and
    /// not saved in checkpoints. Errors on a negative or non-finite γ_n.
    pub fn set_contact_dashpot_rate(
        &mut self,
        gamma_n_per_s: Option<f64>,
    ) -> Result<(), EngineError> {
        self.settle_before_change();
        if let Some(g) = gamma_n_per_s {
            if !(g.is_finite() && g >= 0.0) {
                return Err(EngineError::InvalidInput(format!(
                    "dashpot rate gamma_n must be >= 0 and finite, got {g} 1/s"
                )));
            }
        }
        self.dashpot_rate_per_s = gamma_n_per_s;
        Ok(())
    }

    /// Changes the friction coefficient μ (histories above the new limit are capped at the
    /// next step).
    pub fn set_friction(&mut self, friction: f64) -> Result<(), EngineError> {
        self.settle_before_change();
        let m = Material {
            friction,
            ..self.material
        };
        m.validate()?;
        self.material = m;
        Ok(())
    }

    /// Sets all fluctuating velocities and spins to zero.
    pub fn zero_velocities(&mut self) {
        self.settle_before_change();
        self.particles
            .v
            .iter_mut()
            .for_each(|v| *v = Vector::zeros());
        self.particles
            .w
            .iter_mut()
            .for_each(|w| *w = Vector::zeros());
    }

    /// Restarts the strain origin: the current cell becomes the run-start cell.
    pub fn reset_strain_origin(&mut self) {
        self.cell.h_run_start = self.cell.h;
    }

    /// Time step Δt (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Steps so far.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Number of particles.
    pub fn n_particles(&self) -> usize {
        self.particles.len()
    }

    /// Mean particle mass, after density scaling (kg).
    pub fn mean_mass_kg(&self) -> f64 {
        self.particles.m.iter().sum::<f64>() / self.particles.len().max(1) as f64
    }

    /// Cell matrix H (m).
    pub fn cell(&self) -> &Matrix {
        &self.cell.h
    }

    /// Velocity gradient L of the last step (1/s).
    pub fn velocity_gradient(&self) -> &Matrix {
        &self.cell.l
    }

    /// Material in force.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// Parameters in force.
    pub fn params(&self) -> &EngineParams {
        &self.params
    }

    /// How many times the neighbour list was built.
    pub fn neighbor_builds(&self) -> u64 {
        self.neighbors.builds
    }

    /// Solid fraction φ.
    pub fn solid_fraction(&self) -> f64 {
        self.solid_volume_m3 / self.cell.volume_m3()
    }

    /// Love–Weber contact stress `σ = (1/V) Σ_c f^c ⊗ l^c`, symmetrised, compression positive
    /// (Pa), of the elastic contact forces.
    pub fn stress_contact_pa(&self) -> Matrix {
        let s = self.contact_sums().fl / self.cell.volume_m3();
        (s + s.transpose()) * 0.5
    }

    /// `(1/V) Σ_c f^c ⊗ l^c` before symmetrisation (Pa). Its antisymmetric part is the sum of
    /// the contact torques per volume, zero in rotational equilibrium.
    pub fn stress_contact_unsymmetrised_pa(&self) -> Matrix {
        self.contact_sums().fl / self.cell.volume_m3()
    }

    /// Kinetic energy of the fluctuations `Σ ½ m v'² + ½ I ω²` (J), summed in index order.
    pub fn kinetic_energy_j(&self) -> f64 {
        self.assert_settled("kinetic_energy_j");
        let p = &self.particles;
        (0..p.len()).map(|k| kinetic_energy_of(p, k)).sum()
    }

    /// Number of touching contacts of the last force pass.
    pub fn n_contacts(&self) -> usize {
        self.sums.n_touching
    }

    /// Elastic energy of the contacts (J).
    pub fn potential_energy_j(&self) -> f64 {
        self.contact_sums().e_pot_j
    }

    /// The cheap observables of the current step.
    pub fn observables(&self) -> Observables {
        let s = self.stress_contact_pa();
        let strains = self.cell.strains();
        Observables {
            step: self.step,
            time_s: self.time_s,
            phi: self.solid_fraction(),
            stress_pa: s,
            p_pa: s.trace() / 3.0,
            q_pa: s[(2, 2)] - 0.5 * (s[(0, 0)] + s[(1, 1)]),
            strains,
            eps_v: strains.iter().sum(),
            gamma: self.cell.shear_strain(),
            n_contacts: self.sums.n_touching,
            e_kin_j: self.kinetic_energy_j(),
            e_pot_j: self.contact_sums().e_pot_j,
            q_target_pa: self.deformation.q_target_pa,
        }
    }

    /// A read-only snapshot of the whole state (allocates; never changes the state). Particles
    /// are in the order of the packing the engine was built from; contacts are sorted by
    /// `(i, j)`.
    pub fn record(&self) -> Record {
        let mut r = Record::empty();
        self.record_into(&mut r);
        r
    }

    /// [`Engine::record`] into `out`, whose vectors are refilled in place: a run that takes a
    /// record every few steps and passes the old one back allocates (and page-faults) no new
    /// memory for it. The numbers are those of [`Engine::record`], bit for bit.
    pub fn record_into(&self, out: &mut Record) {
        self.assert_settled("record");
        let p = &self.particles;
        let h = self.cell.h;
        let v = self.cell.volume_m3();
        let n = p.len();
        let ids = &self.ids;
        // Each particle's whole cells since the last build (`⌊s⌋`, in the engine's order).
        let floors: Vec<[i32; 3]> =
            p.s.iter()
                .map(|s| [0, 1, 2].map(|a| floor_i32(s[a])))
                .collect();
        // The engine's index of each particle of the packing (the inverse of `ids`), so that
        // the per-particle vectors are filled front to back in the packing's order.
        let mut engine_index = vec![0u32; n];
        for (k, &id) in ids.iter().enumerate() {
            engine_index[id as usize] = k as u32;
        }
        let in_order = engine_index.iter().map(|&k| k as usize);
        refill(
            &mut out.positions,
            in_order.clone().map(|k| {
                let f = floors[k];
                h * (p.s[k] - Vector::new(f[0] as f64, f[1] as f64, f[2] as f64))
            }),
        );
        refill(
            &mut out.wraps,
            in_order
                .clone()
                .map(|k| [0, 1, 2].map(|a| p.wraps[k][a] + floors[k][a])),
        );
        refill(&mut out.velocities, in_order.clone().map(|k| p.v[k]));
        refill(&mut out.spins, in_order.clone().map(|k| p.w[k]));
        refill(&mut out.radii, in_order.clone().map(|k| p.r[k]));
        refill(&mut out.masses, in_order.clone().map(|k| p.m[k]));
        refill(
            &mut out.contact_force,
            in_order.clone().map(|k| p.f_contact[k]),
        );
        refill(
            &mut out.nonaffine_displacement,
            in_order.map(|k| p.u_nonaffine[k]),
        );
        // Built once each, in the record's order (`record_order`, made once per build of
        // the store's index): the listed pairs that touch.
        // The flags are read in the store's order, so that the filter reads a byte a pair
        // rather than a contact out of order (where few pairs touch, that read was most of it).
        let store = &self.store.contacts;
        let touching: Vec<bool> = store.iter().map(|c| c.touching).collect();
        let order: Vec<u32> = self
            .store
            .record_order(|listed| record_order(listed, ids))
            .iter()
            .copied()
            .filter(|&at| touching[at as usize])
            .collect();
        order
            .par_iter()
            .map(|&at| &store[at as usize])
            .map(|c| {
                let (fi, fj) = (floors[c.i as usize], floors[c.j as usize]);
                // The force pass's own expressions, so the numbers are the step's to the bit.
                let g = c.geometry(&h, &p.s, &p.r);
                let fn_elastic = self.material.kn_n_per_m * g.overlap_m;
                let normal = g.branch * (fn_elastic / g.dist_m);
                let image = [0, 1, 2].map(|a| i32::from(c.image[a]) + fj[a] - fi[a]);
                let (i, j) = (ids[c.i as usize], ids[c.j as usize]);
                // In the packing's numbering the ends may be the other way round: the branch,
                // the image and the force on j reverse.
                let sign = if i < j { 1.0 } else { -1.0 };
                ContactRecord {
                    i: i.min(j),
                    j: i.max(j),
                    image: if i < j { image } else { image.map(|x| -x) },
                    branch: g.branch * sign,
                    overlap_m: g.overlap_m,
                    normal_force_n: fn_elastic,
                    tangential_force: c.ft * sign,
                    force: (normal + c.ft) * sign,
                    sliding: c.sliding,
                }
            })
            .collect_into_vec(&mut out.contacts);
        // The kinetic stress and energy, summed in the engine's order in one pass (the sums
        // of `kinetic_energy_j` and of the loop before it, term for term).
        let mut stress_kinetic = Matrix::zeros();
        let mut e_kin = 0.0;
        for k in 0..n {
            stress_kinetic += p.v[k] * p.v[k].transpose() * p.m[k];
            e_kin += kinetic_energy_of(p, k);
        }
        out.step = self.step;
        out.time_s = self.time_s;
        out.cell = h;
        out.cell_at_run_start = self.cell.h_run_start;
        out.velocity_gradient = self.cell.l;
        out.stress_contact = self.stress_contact_pa();
        out.stress_kinetic = stress_kinetic / v;
        out.e_kin = e_kin;
        out.e_pot = self.contact_sums().e_pot_j;
        out.kn_n_per_m = self.material.kn_n_per_m;
        out.ks_n_per_m = self.material.ks_n_per_m;
        out.friction = self.material.friction;
        out.density_scale = self.params.density_scale;
    }

    /// The current state as a packing (wrapped positions, velocities), e.g. to hand a
    /// prepared sample to another run. Material densities are recovered from the masses.
    pub fn to_packing(&self) -> Packing {
        let r = self.record();
        Packing {
            cell: self.cell.h,
            density_kg_per_m3: (0..r.radii.len())
                .map(|k| {
                    r.masses[k]
                        / (self.params.density_scale * 4.0 / 3.0
                            * std::f64::consts::PI
                            * r.radii[k].powi(3))
                })
                .collect(),
            positions: r.positions,
            radii: r.radii,
            velocities: Some(r.velocities),
        }
    }
}

/// Particle k's kinetic energy `½ m v'² + ½ I ω²` (J).
#[inline(always)]
fn kinetic_energy_of(p: &Particles, k: usize) -> f64 {
    0.5 * p.m[k] * p.v[k].norm_squared() + 0.5 * p.inertia(k) * p.w[k].norm_squared()
}

/// Clears `v` and fills it from `values`, keeping its allocation.
fn refill<T>(v: &mut Vec<T>, values: impl ExactSizeIterator<Item = T>) {
    v.clear();
    v.extend(values);
}

/// `x.floor() as i32`, without the call to the C library's `floor` that the baseline x86-64
/// build makes for it: truncation, then one down for a negative non-integer. The same value
/// for every x (NaN gives 0, and values beyond `i32` saturate, as `as` does).
#[inline(always)]
fn floor_i32(x: f64) -> i32 {
    let t = x as i32;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// The listed pairs of the store, as indices, in the record's order: by `(i, j)` in the
/// packing's numbering (`ids`), by a counting sort on the smaller end and then each particle's
/// few pairs by the larger. The pairs are unique (one image per pair, the store's invariant),
/// so the order is the one of any sort, on any number of threads. A record keeps those that
/// touch. (A comparison sort of the 120-byte records, and the image shifts formed for every
/// contact, had made a record of a dense 10,000-sphere packing cost as much as four steps;
/// this sort at every record, two.)
fn record_order(contacts: &[Contact], ids: &[u32]) -> Vec<u32> {
    let n = ids.len();
    let ends = |c: &Contact| {
        let (a, b) = (ids[c.i as usize], ids[c.j as usize]);
        (a.min(b) as usize, a.max(b))
    };
    let mut start = vec![0u32; n + 1];
    for c in contacts {
        start[ends(c).0 + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut next = start.clone();
    let mut order = vec![0u32; start[n] as usize];
    for (at, c) in contacts.iter().enumerate() {
        let slot = &mut next[ends(c).0];
        order[*slot as usize] = at as u32;
        *slot += 1;
    }
    for k in 0..n {
        order[start[k] as usize..start[k + 1] as usize]
            .sort_unstable_by_key(|&at| ends(&contacts[at as usize]).1);
    }
    order
}

#[cfg(test)]
mod tests {
    use super::floor_i32;

    /// `floor_i32` is `floor() as i32` for integers, halves, values next to them, zeros of
    /// both signs, the ends of `i32`, the infinities and NaN.
    #[test]
    fn floor_i32_is_floor_as_i32() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            3e9,
            -3e9,
        ];
        for k in -2_000..=2_000 {
            let x = k as f64 * 0.5;
            xs.extend([x, x.next_up(), x.next_down()]);
        }
        for e in [i32::MIN as f64, i32::MAX as f64] {
            xs.extend([e, e + 0.5, e - 0.5, e.next_up(), e.next_down()]);
        }
        for x in xs {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x:e}");
        }
    }
}
