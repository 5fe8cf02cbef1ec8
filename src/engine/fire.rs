//! FIRE energy minimisation of a frictionless packing in a fixed cell (Bitzek, Koskinen,
//! Gähler, Moseler & Gumbsch, PRL 97, 170201 (2006)), and the affine change of φ that the
//! `find phi_J` bisection (O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003)) steps with.
//!
//! Owns: the FIRE loop, its parameters and stop rules, and the affine rescaling of the cell.
//! May not touch: the contact law (it calls the engine's force pass), the language, criteria.

use super::control::CellControl;
use super::damping::Damping;
use super::params::MAX_TIME_STEP_FRACTION;
use super::{integrator, Engine, EngineError};
use crate::math::Vector;

/// Bitzek et al.'s N_min: steps with `P > 0` before the time step may grow.
pub const N_MIN: u64 = 5;
/// Bitzek et al.'s f_inc.
pub const F_INC: f64 = 1.1;
/// Bitzek et al.'s f_dec.
pub const F_DEC: f64 = 0.5;
/// Bitzek et al.'s α_start.
pub const ALPHA_START: f64 = 0.1;
/// Bitzek et al.'s f_α.
pub const F_ALPHA: f64 = 0.99;
/// Bitzek et al.'s Δt_max = 10 Δt (Δt the engine's MD step); also capped at the engine's own
/// stability bound `0.5 sqrt(m_min/k_n)` ([`MAX_TIME_STEP_FRACTION`]).
pub const DT_MAX_FACTOR: f64 = 10.0;
/// Steps between two evaluations of the force criterion (it reads every contact).
const CHECK_EVERY: u64 = 10;
/// Window (steps) of the energy stall rule.
const STALL_WINDOW: u64 = 1000;
/// Relative energy change over [`STALL_WINDOW`] steps below which the energy has stopped
/// changing to double precision (O'Hern et al.'s second rule, `ΔE/E < 1e-16` per conjugate
/// gradient iteration, spread over FIRE's many short steps).
const STALL_REL: f64 = 1e-14;

/// Tolerances of one minimisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FireOptions {
    /// Force balance: stop when `max_i |F_i| ≤ ftol ⟨|f_c|⟩`, the largest net force on a
    /// particle against the mean normal contact force (scale-free, so the same tolerance holds
    /// at any pressure). A force-balanced packing of repulsive spheres with forces is rigid
    /// (a finite cluster cannot balance outward forces), i.e. jammed.
    pub ftol: f64,
    /// Zero energy: stop when `E / N ≤ energy_floor · k_n ⟨d⟩²` (O'Hern et al.'s first rule,
    /// `V/N < 1e-16 ε` with `ε = k_n σ²` for their harmonic spheres): below jamming.
    pub energy_floor: f64,
    /// Step cap.
    pub max_steps: u64,
}

impl Default for FireOptions {
    /// `ftol = 1e-9`: the pressure of the minimum is then converged far beyond the few
    /// digits a pressure test needs. `energy_floor = 1e-16` (O'Hern et al.). A million steps.
    fn default() -> Self {
        FireOptions {
            ftol: DEFAULT_FTOL,
            energy_floor: DEFAULT_ENERGY_FLOOR,
            max_steps: DEFAULT_MAX_STEPS,
        }
    }
}

/// Default force tolerance of [`FireOptions::ftol`].
pub const DEFAULT_FTOL: f64 = 1e-9;
/// Default of [`FireOptions::energy_floor`].
pub const DEFAULT_ENERGY_FLOOR: f64 = 1e-16;
/// Default of [`FireOptions::max_steps`].
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;

/// Why a minimisation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FireStop {
    /// Force balance reached ([`FireOptions::ftol`]).
    Forces,
    /// The energy fell to the floor ([`FireOptions::energy_floor`]).
    ZeroEnergy,
    /// The energy stopped changing to double precision.
    Stalled,
    /// The step cap came first.
    MaxSteps,
}

impl FireStop {
    /// Whether the minimum was reached (any stop but the step cap).
    pub fn converged(self) -> bool {
        self != FireStop::MaxSteps
    }

    /// The name written in the log.
    pub fn name(self) -> &'static str {
        match self {
            FireStop::Forces => "force balance",
            FireStop::ZeroEnergy => "zero energy",
            FireStop::Stalled => "energy stalled",
            FireStop::MaxSteps => "step cap",
        }
    }
}

/// What a minimisation did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FireReport {
    /// Why it stopped.
    pub stop: FireStop,
    /// FIRE steps taken.
    pub steps: u64,
    /// Elastic energy before and after (J).
    pub e_start_j: f64,
    /// Elastic energy at the end (J).
    pub e_end_j: f64,
    /// `max_i |F_i| / ⟨|f_c|⟩` at the end (0 without contacts).
    pub force_ratio: f64,
    /// Mean contact stress p at the end (Pa).
    pub p_pa: f64,
}

/// The FIRE state between steps.
struct FireState {
    dt_s: f64,
    alpha: f64,
    positive_steps: u64,
}

impl Engine {
    /// Minimises the elastic energy at the current cell with FIRE, from rest; see the module
    /// docs. `on_step` is called with the energy (J) after each step (tests read it; `|_| ()`
    /// otherwise). Errors on friction ≠ 0, bad tolerances, or an instability of a step.
    /// FIRE is molecular dynamics with the engine's own step (velocity Verlet, the contact law of
    /// the force pass) in which, after each step, the velocity is turned towards the force,
    /// `v ← (1 − α) v + α |v| F̂` (norms over the 3N translational degrees of freedom), the time
    /// step grows by `f_inc` and α shrinks by `f_α` once the power `P = F·v` has stayed positive
    /// for `N_min` steps, and on `P ≤ 0` the velocities are frozen, `Δt ← f_dec Δt`, `α ← α_start`.
    /// During the minimisation the cell is held, every damping form is off (the force is the
    /// gradient of the elastic energy `E = Σ_c ½ k_n δ_c²` alone) and the simulated time does not
    /// advance (FIRE's time is fictitious); the step counter does. The run's damping, control,
    /// time step and time are restored afterwards.
    ///
    /// Only frictionless packings: Coulomb friction dissipates and its tangential springs depend
    /// on the path, so a frictional packing has no potential energy for FIRE to minimise.
    pub fn minimize_fire(
        &mut self,
        opts: &FireOptions,
        mut on_step: impl FnMut(f64),
    ) -> Result<FireReport, EngineError> {
        self.check_fire(opts)?;
        self.settle()?;
        let saved = (
            self.params.damping,
            self.control,
            self.dt_s,
            self.time_s,
            self.dashpot_rate_per_s,
            self.elastic_sums_every_step,
        );
        let out = self.fire_loop(opts, &mut on_step);
        let (damping, control, dt_s, time_s, dashpot, every_step) = saved;
        self.elastic_sums_every_step = every_step;
        self.params.damping = damping;
        self.dt_s = dt_s;
        self.time_s = time_s;
        self.dashpot_rate_per_s = dashpot;
        self.set_control(control)?;
        self.zero_velocities();
        self.refresh_forces();
        out
    }

    /// Refuses what FIRE cannot minimise.
    fn check_fire(&self, opts: &FireOptions) -> Result<(), EngineError> {
        if self.material.friction != 0.0 {
            return Err(EngineError::InvalidInput(format!(
                "FIRE minimises a potential energy, which Coulomb friction (friction = {}) does \
                 not have; set friction = 0 before minimising",
                self.material.friction
            )));
        }
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !(ok(opts.ftol) && ok(opts.energy_floor) && opts.max_steps > 0) {
            return Err(EngineError::InvalidInput(format!(
                "FIRE tolerances must be positive: ftol = {}, energy floor = {}, max steps = {}",
                opts.ftol, opts.energy_floor, opts.max_steps
            )));
        }
        Ok(())
    }

    /// The FIRE iterations (damping, control and time restored by the caller).
    fn fire_loop(
        &mut self,
        opts: &FireOptions,
        on_step: &mut impl FnMut(f64),
    ) -> Result<FireReport, EngineError> {
        self.params.damping = Damping::default();
        self.dashpot_rate_per_s = None;
        self.set_control(CellControl::hold())?;
        self.set_elastic_sums_every_step(true);
        self.zero_velocities();
        self.refresh_forces();
        let n = self.particles.len() as f64;
        let d_mean_m = 2.0 * self.particles.r.iter().sum::<f64>() / n;
        let e_floor_j = opts.energy_floor * n * self.material.kn_n_per_m * d_mean_m * d_mean_m;
        let m_min = self
            .particles
            .m
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let dt_max_s = (DT_MAX_FACTOR * self.dt_s)
            .min(MAX_TIME_STEP_FRACTION * (m_min / self.material.kn_n_per_m).sqrt());
        let mut st = FireState {
            dt_s: self.dt_s,
            alpha: ALPHA_START,
            positive_steps: 0,
        };
        let e_start_j = self.potential_energy_j();
        let mut window_e_j = e_start_j;
        let mut steps = 0u64;
        let stop = loop {
            let e_j = self.potential_energy_j();
            if e_j <= e_floor_j {
                break FireStop::ZeroEnergy;
            }
            if steps.is_multiple_of(CHECK_EVERY) && self.fire_force_ratio() <= opts.ftol {
                break FireStop::Forces;
            }
            if steps > 0 && steps.is_multiple_of(STALL_WINDOW) {
                if (window_e_j - e_j).abs() <= STALL_REL * e_j {
                    break FireStop::Stalled;
                }
                window_e_j = e_j;
            }
            if steps >= opts.max_steps {
                break FireStop::MaxSteps;
            }
            self.dt_s = st.dt_s;
            self.step()?;
            steps += 1;
            on_step(self.potential_energy_j());
            self.fire_update(&mut st, dt_max_s);
        };
        Ok(FireReport {
            stop,
            steps,
            e_start_j,
            e_end_j: self.potential_energy_j(),
            force_ratio: self.fire_force_ratio(),
            p_pa: self.stress_contact_pa().trace() / 3.0,
        })
    }

    /// Bitzek et al.'s F1–F4 after an MD step: the power, the velocity mixing, the time step
    /// and α.
    fn fire_update(&mut self, st: &mut FireState, dt_max_s: f64) {
        let p = &mut self.particles;
        let (mut power, mut v2, mut f2) = (0.0, 0.0, 0.0);
        for (v, f) in p.v.iter().zip(&p.f) {
            power += f.dot(v);
            v2 += v.norm_squared();
            f2 += f.norm_squared();
        }
        if power > 0.0 {
            let mix = if f2 > 0.0 {
                st.alpha * (v2 / f2).sqrt()
            } else {
                0.0
            };
            for (v, f) in p.v.iter_mut().zip(&p.f) {
                *v = *v * (1.0 - st.alpha) + *f * mix;
            }
            st.positive_steps += 1;
            if st.positive_steps > N_MIN {
                st.dt_s = (st.dt_s * F_INC).min(dt_max_s);
                st.alpha *= F_ALPHA;
            }
        } else {
            p.v.iter_mut().for_each(|v| *v = Vector::zeros());
            st.dt_s *= F_DEC;
            st.alpha = ALPHA_START;
            st.positive_steps = 0;
        }
        p.w.iter_mut().for_each(|w| *w = Vector::zeros());
    }

    /// `max_i |F_i| / ⟨|f_c|⟩` of the current forces: the largest net contact force on a
    /// particle against the mean normal force of the touching contacts; 0 without contacts
    /// (nothing is out of balance).
    pub fn fire_force_ratio(&self) -> f64 {
        let h = self.cell.h;
        let p = &self.particles;
        let (mut sum_n, mut count) = (0.0, 0usize);
        for c in self.store.contacts.iter().filter(|c| c.touching) {
            let g = c.geometry(&h, &p.s, &p.r);
            if g.overlap_m > 0.0 {
                sum_n += self.material.kn_n_per_m * g.overlap_m;
                count += 1;
            }
        }
        if count == 0 {
            return 0.0;
        }
        let f_max = p.f_contact.iter().map(|f| f.norm()).fold(0.0, f64::max);
        f_max / (sum_n / count as f64)
    }

    /// Scales the cell affinely, `H ← c H` with the fractional coordinates fixed, so that the
    /// solid fraction becomes `phi` (`c = (φ_now/φ)^{1/3}`): every centre moves with the cell,
    /// as the compression or decompression step δφ of O'Hern et al.'s protocol. Velocities are
    /// set to zero and the forces recomputed. Errors on a φ out of (0, 1) or a cell too small.
    pub fn set_solid_fraction_affine(&mut self, phi: f64) -> Result<(), EngineError> {
        if !(phi.is_finite() && phi > 0.0 && phi < 1.0) {
            return Err(EngineError::InvalidInput(format!(
                "a solid fraction must be in (0, 1), got {phi}"
            )));
        }
        self.settle()?;
        let c = (self.solid_fraction() / phi).cbrt();
        let mut cell = self.cell.clone();
        cell.h *= c;
        cell.check_size(self.neighbors.d_max_m)?;
        self.cell = cell;
        self.neighbors
            .rebuild(&mut self.particles, &self.cell, &mut self.store)?;
        self.zero_velocities();
        self.refresh_forces();
        Ok(())
    }

    /// Recomputes the contact forces of the current positions (every pair screened) and
    /// assembles the particle forces without a kick.
    fn refresh_forces(&mut self) {
        self.settle_before_change();
        self.compute_contact_forces();
        integrator::assemble_and_kick(
            &mut self.particles,
            &self.store,
            &self.params.damping,
            self.material.kn_n_per_m,
            0.0,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::sample::Packing;
    use crate::engine::{EngineParams, Material};
    use crate::math::Matrix;

    const R_M: f64 = 1e-3;
    const KN: f64 = 1e5;

    fn material(friction: f64) -> Material {
        Material {
            kn_n_per_m: KN,
            ks_n_per_m: 0.0,
            friction,
        }
    }

    /// Spheres of radius [`R_M`] at `positions` (in units of d) in a cubic cell 10 d wide.
    fn engine_of(positions: &[[f64; 3]], friction: f64) -> Engine {
        let d = 2.0 * R_M;
        let packing = Packing {
            cell: Matrix::identity() * 10.0 * d,
            positions: positions
                .iter()
                .map(|x| Vector::new(x[0], x[1], x[2]) * d)
                .collect(),
            radii: vec![R_M; positions.len()],
            density_kg_per_m3: vec![2500.0; positions.len()],
            velocities: None,
        };
        Engine::new(&packing, material(friction), EngineParams::default()).unwrap()
    }

    /// Two spheres overlapping by 20 % of a radius, and a collinear triplet overlapping at
    /// both contacts, relax to zero overlap: below jamming the minimum of `E = Σ ½ k_n δ²` is
    /// `E = 0`, and FIRE stops on the zero-energy rule with every gap open to 1e-8 d.
    #[test]
    fn overlapping_pair_and_triplet_relax_to_zero_overlap() {
        for positions in [
            vec![[5.0, 5.0, 5.0], [5.9, 5.0, 5.0]],
            vec![[4.1, 5.0, 5.0], [5.0, 5.0, 5.0], [5.9, 5.1, 5.0]],
        ] {
            let mut e = engine_of(&positions, 0.0);
            let e0 = e.potential_energy_j();
            assert!(e0 > 0.0);
            let report = e.minimize_fire(&FireOptions::default(), |_| ()).unwrap();
            assert_eq!(report.stop, FireStop::ZeroEnergy, "{report:?}");
            let n = positions.len() as f64;
            let d = 2.0 * R_M;
            assert!(report.e_end_j <= 1e-16 * n * KN * d * d, "{report:?}");
            let rec = e.record();
            for c in &rec.contacts {
                assert!(c.overlap_m <= 1e-8 * d, "overlap {} m", c.overlap_m);
            }
            assert_eq!(rec.e_kin, 0.0);
            assert!(report.steps < 10_000, "{report:?}");
        }
    }

    /// A frictional packing has no potential energy: refused, with the fix.
    #[test]
    fn frictional_packing_is_refused() {
        let mut e = engine_of(&[[5.0, 5.0, 5.0], [5.9, 5.0, 5.0]], 0.3);
        let msg = e
            .minimize_fire(&FireOptions::default(), |_| ())
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("friction = 0.3") && msg.contains("set friction = 0"),
            "{msg}"
        );
    }

    /// A dense random packing (256 spheres, ±20 % polydisperse, compressed affinely to
    /// φ = 0.70 by minimised steps, above any φ_J of such spheres) reaches force balance at the tolerance, keeps a
    /// positive pressure, and its energy falls: the lowest energy of each block of 50 steps is
    /// no higher than that of the block before, to 1e-6 relative (FIRE is inertial: within a block
    /// it may overshoot, and a restart at `P ≤ 0` takes back what it overshot).
    #[test]
    fn dense_random_packing_reaches_force_balance_with_falling_energy() {
        let gas = crate::engine::testing::random_gas(256, 0.3, 2.0 * R_M, 0.2, 2500.0, 7).unwrap();
        let mut e = Engine::new(&gas, material(0.0), EngineParams::default()).unwrap();
        // Up in steps of δφ = 0.02, each minimised (one jump would overlap spheres by half a
        // radius).
        for k in 1..=19 {
            e.set_solid_fraction_affine(0.30 + 0.02 * k as f64).unwrap();
            e.minimize_fire(&FireOptions::default(), |_| ()).unwrap();
        }
        e.set_solid_fraction_affine(0.70).unwrap();
        assert!((e.solid_fraction() - 0.70).abs() < 1e-12);
        let mut energies = Vec::new();
        let opts = FireOptions::default();
        let report = e.minimize_fire(&opts, |x| energies.push(x)).unwrap();
        assert_eq!(report.stop, FireStop::Forces, "{report:?}");
        assert!(report.force_ratio <= opts.ftol, "{report:?}");
        assert!(
            report.p_pa > 0.0 && report.e_end_j < report.e_start_j,
            "{report:?}"
        );
        let block_min: Vec<f64> = energies
            .chunks(50)
            .map(|c| c.iter().copied().fold(f64::INFINITY, f64::min))
            .collect();
        for k in 1..block_min.len() {
            assert!(
                block_min[k] <= block_min[k - 1] * (1.0 + 1e-6),
                "block {k}: {} after {}",
                block_min[k],
                block_min[k - 1]
            );
        }
        eprintln!("{report:?}, {} blocks", block_min.len());
    }
}
