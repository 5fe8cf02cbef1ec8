//! The frictionless jamming point φ_J of one sample by O'Hern et al.'s bisection (O'Hern,
//! Silbert, Liu & Nagel, PRE 68, 011306 (2003), §II): from the current state, minimise the
//! energy with FIRE ([`super::fire`]) and call the state jammed when its pressure stays above a
//! target `p_t`; compress affinely by δφ when unjammed, decompress by δφ when jammed, and halve
//! δφ each time the state switches, until the last jammed and the last unjammed φ are closer
//! than the tolerance. φ_J is the φ of the last jammed state, to which the engine is left.
//!
//! The target is dimensionless, `p̂_t = p_t ⟨d⟩ / k_n` (⟨d⟩ the number-mean diameter), the
//! units of O'Hern et al.'s harmonic spheres (`ε/σ³` with `k_n = ε/σ²`). The minimisations'
//! zero-energy floor is tied to it, `E/N ≤ (10⁻² p̂_t)² k_n ⟨d⟩²`: a state at p̂ has
//! `E/N ≈ p̂² k_n ⟨d⟩²` (δ/d ≈ 0.8 p̂ at Z ≈ 6, φ ≈ 0.64), so the floor lies a hundred times
//! below the target in pressure; at the default p̂_t = 1e-6 it is O'Hern et al.'s 1e-16.
//!
//! Owns: the bisection and its report. May not touch: the contact law, the language, criteria.

use super::fire::{FireOptions, DEFAULT_FTOL, DEFAULT_MAX_STEPS};
use super::{Engine, EngineError};

/// Default target p̂_t = p ⟨d⟩ / k_n.
pub const DEFAULT_P_TARGET: f64 = 1e-6;
/// Default tolerance on φ_J (the bracket's width).
pub const DEFAULT_TOL: f64 = 1e-6;
/// The first step δφ (halved at each switch): an affine step of 1e-2 at φ ≈ 0.64 overlaps
/// neighbours by about 0.5 % of d, well inside the linear contact law.
pub const FIRST_STEP: f64 = 1e-2;
/// Bound on the number of minimisations (a start at φ = 0.3 needs about 35 compressions and
/// 2 log₂(δφ/tol) bisection steps).
const MAX_MINIMISATIONS: u32 = 2000;

/// Settings of the bisection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhiJOptions {
    /// Target p̂_t = p ⟨d⟩ / k_n: jammed when the minimised pressure is above it.
    pub p_target: f64,
    /// Stop when the last jammed and unjammed φ differ by less than this.
    pub tol: f64,
    /// FIRE's force tolerance ([`FireOptions::ftol`]).
    pub ftol: f64,
    /// FIRE's step cap per minimisation.
    pub max_fire_steps: u64,
}

impl Default for PhiJOptions {
    fn default() -> Self {
        PhiJOptions {
            p_target: DEFAULT_P_TARGET,
            tol: DEFAULT_TOL,
            ftol: DEFAULT_FTOL,
            max_fire_steps: DEFAULT_MAX_STEPS,
        }
    }
}

/// What the bisection found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhiJReport {
    /// φ_J: the φ of the last jammed state.
    pub phi_j: f64,
    /// The φ of the last unjammed state (`|phi_j − phi_unjammed| < tol`).
    pub phi_unjammed: f64,
    /// Its pressure after minimisation (Pa).
    pub p_pa: f64,
    /// p̂ = p ⟨d⟩ / k_n of the φ_J state.
    pub p_dimless: f64,
    /// Minimisations done.
    pub minimisations: u32,
    /// FIRE steps over all of them.
    pub fire_steps: u64,
    /// Minimisations stopped by the step cap (classified by their pressure all the same).
    pub unconverged: u32,
}

impl Engine {
    /// Runs the bisection from the current state (see the module docs) and leaves the engine
    /// at the φ_J state (the step counter keeps counting). Errors on friction ≠ 0, settings out
    /// of range, or no bracket within the bound on minimisations.
    pub fn find_phi_j(&mut self, opts: &PhiJOptions) -> Result<PhiJReport, EngineError> {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !(ok(opts.p_target) && ok(opts.tol) && opts.tol < FIRST_STEP) {
            return Err(EngineError::InvalidInput(format!(
                "find phi_J needs p > 0 and 0 < tol < {FIRST_STEP}, got p = {} and tol = {}",
                opts.p_target, opts.tol
            )));
        }
        let n = self.particles.len() as f64;
        let d_mean_m = 2.0 * self.particles.r.iter().sum::<f64>() / n;
        let p_target_pa = opts.p_target * self.material.kn_n_per_m / d_mean_m;
        let fire = FireOptions {
            ftol: opts.ftol,
            energy_floor: (1e-2 * opts.p_target).powi(2),
            max_steps: opts.max_fire_steps,
        };
        let mut report = PhiJReport {
            phi_j: f64::NAN,
            phi_unjammed: f64::NAN,
            p_pa: f64::NAN,
            p_dimless: f64::NAN,
            minimisations: 0,
            fire_steps: 0,
            unconverged: 0,
        };
        let mut jammed_state: Option<Engine> = None;
        let mut step = FIRST_STEP;
        let mut last: Option<bool> = None;
        let mut found = false;
        while report.minimisations < MAX_MINIMISATIONS {
            let fired = self.minimize_fire(&fire, |_| ())?;
            report.minimisations += 1;
            report.fire_steps += fired.steps;
            report.unconverged += u32::from(!fired.stop.converged());
            let phi = self.solid_fraction();
            let jammed = fired.p_pa > p_target_pa;
            if jammed {
                report.phi_j = phi;
                report.p_pa = fired.p_pa;
                jammed_state = Some(self.clone());
            } else {
                report.phi_unjammed = phi;
            }
            if last.is_some_and(|was| was != jammed) {
                step *= 0.5;
            }
            last = Some(jammed);
            if (report.phi_j - report.phi_unjammed).abs() < opts.tol {
                found = true;
                break;
            }
            let next = if jammed { phi - step } else { phi + step };
            self.set_solid_fraction_affine(next)?;
        }
        let Some(state) = jammed_state.filter(|_| found) else {
            return Err(EngineError::InvalidInput(format!(
                "find phi_J found no jammed state within {tol} of an unjammed one in \
                 {MAX_MINIMISATIONS} minimisations (last phi = {:.6}); start nearer jamming",
                self.solid_fraction(),
                tol = opts.tol
            )));
        };
        let steps = self.step;
        *self = state;
        self.step = steps;
        report.p_dimless = report.p_pa * d_mean_m / self.material.kn_n_per_m;
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::sample::{generate::generate, psd::Psd};
    use crate::engine::{EngineParams, Material};

    /// 50:50 bidisperse spheres of diameters 1 : 1.4 (O'Hern et al.'s 3D system), frictionless,
    /// generated overlap-free at φ = 0.3.
    pub(super) fn bidisperse(n: usize, seed: u64) -> Engine {
        let d_small_m = 2e-3;
        let psd = Psd::Bidisperse {
            d_small_m,
            d_large_m: 1.4 * d_small_m,
            number_fraction_small: 0.5,
        };
        let packing = generate(n, &psd, 2500.0, 0.3, seed).unwrap();
        let material = Material {
            kn_n_per_m: 1e5,
            ks_n_per_m: 0.0,
            friction: 0.0,
        };
        Engine::new(&packing, material, EngineParams::default()).unwrap()
    }

    /// The number-mean diameter of the engine's spheres (m).
    fn d_mean_m(e: &Engine) -> f64 {
        2.0 * e.particles.r.iter().sum::<f64>() / e.particles.len() as f64
    }

    /// φ_J of 128 bidisperse spheres, two seeds, to tol = 1e-4 (a hundredth of the spread
    /// between samples; 1e-6 takes two minutes here, the minimisations of the states within
    /// 1e-5 of φ_J needing up to a million FIRE steps): the bracket is within the tolerance,
    /// the φ_J state is force-balanced with p̂ above the target and below tol, since harmonic
    /// spheres have p̂ ≈ c (φ − φ_J) with c < 1 (O'Hern et al.: p ∝ Δφ^(α−1), α = 2; c ≈ 0.4
    /// here), and φ_J lies in [0.60, 0.67]. O'Hern et al. (Fig. 4 and Eq. 2: φ_J(N) = φ*_J − a N^(−1/ν),
    /// φ*_J = 0.648) find at N of order 100 a mean below 0.648 by about 0.01 and a spread of
    /// about 0.01 between samples (their width w(N) ∝ N^(−1/2) is near 0.013 at N = 64); the
    /// band is that mean ± 4 spreads.
    #[test]
    fn phi_j_of_small_bidisperse_packings_is_in_the_literature_band() {
        for seed in [1, 2] {
            let mut e = bidisperse(128, seed);
            let opts = PhiJOptions {
                tol: 1e-4,
                ..PhiJOptions::default()
            };
            let t = std::time::Instant::now();
            let r = e.find_phi_j(&opts).unwrap();
            eprintln!("seed {seed}: {r:?} in {:.2} s", t.elapsed().as_secs_f64());
            assert!((r.phi_j - r.phi_unjammed).abs() < opts.tol, "{r:?}");
            assert!(r.phi_j > r.phi_unjammed, "{r:?}");
            assert!((0.60..=0.67).contains(&r.phi_j), "{r:?}");
            assert!(
                r.p_dimless > opts.p_target && r.p_dimless < 100.0 * opts.p_target,
                "{r:?}"
            );
            assert_eq!(r.unconverged, 0, "{r:?}");
            assert!((e.solid_fraction() - r.phi_j).abs() < 1e-15);
            let p = e.stress_contact_pa().trace() / 3.0;
            assert!((p * d_mean_m(&e) / 1e5 - r.p_dimless).abs() < 1e-3 * r.p_dimless);
        }
    }

    /// A frictional sample is refused before any step.
    #[test]
    fn find_phi_j_refuses_friction() {
        let mut e = bidisperse(128, 1);
        e.set_friction(0.5).unwrap();
        let msg = e
            .find_phi_j(&PhiJOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("friction"), "{msg}");
    }

    /// The bench of the validation (ignored: minutes): mean φ_J over seeds at N = 1024 against
    /// O'Hern et al.'s φ*_J = 0.648 ± 0.005. Run with
    /// `cargo test --lib phi_j_at_large_n -- --ignored --nocapture`; the seeds, N and tol are
    /// read from `JAM_PHIJ_SEEDS` (default 3), `JAM_PHIJ_N` (default 1024) and `JAM_PHIJ_TOL`
    /// (default 1e-4).
    #[test]
    #[ignore]
    fn phi_j_at_large_n_matches_ohern() {
        let var = |k: &str, d: usize| {
            std::env::var(k)
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(d)
        };
        let (n, seeds) = (var("JAM_PHIJ_N", 1024), var("JAM_PHIJ_SEEDS", 3));
        let tol = std::env::var("JAM_PHIJ_TOL")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1e-4);
        let opts = PhiJOptions {
            tol,
            ..PhiJOptions::default()
        };
        let mut phis = Vec::new();
        for seed in 1..=seeds as u64 {
            let t = std::time::Instant::now();
            let r = bidisperse(n, seed).find_phi_j(&opts).unwrap();
            eprintln!(
                "N = {n} seed {seed}: phi_J = {:.6} ({r:?}) in {:.1} s",
                r.phi_j,
                t.elapsed().as_secs_f64()
            );
            phis.push(r.phi_j);
        }
        let mean = phis.iter().sum::<f64>() / phis.len() as f64;
        let sd = (phis.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
            / (phis.len().max(2) - 1) as f64)
            .sqrt();
        eprintln!(
            "N = {n}: mean phi_J = {mean:.5}, sd = {sd:.5} over {} seeds",
            phis.len()
        );
        assert!((mean - 0.648).abs() <= 0.005, "mean {mean}");
    }
}
