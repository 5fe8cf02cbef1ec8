//! Test fixtures: random packings for tests and the bench crate (feature `testing`, off by
//! default; not part of the tool's API).
//!
//! A fixture is made by random sequential insertion without overlap into a cubic cell at a low
//! solid fraction, then, if asked, frictionless compression with this engine to a target φ
//! with background drag, and a relaxation.

use super::control::CellControl;
use super::damping::Damping;
use super::error::EngineError;
use super::material::Material;
use super::params::{EngineParams, TimeStep};
use super::sample::Packing;
use super::Engine;
use crate::math::{Matrix, Vector};
use rand::{Rng, SeedableRng};

/// Random non-overlapping spheres in a cubic cell at solid fraction `phi` (≤ 0.35), diameters
/// uniform in `d_mean (1 ± polydispersity)`, density `rho`.
pub fn random_gas(
    n: usize,
    phi: f64,
    d_mean_m: f64,
    polydispersity: f64,
    rho_kg_per_m3: f64,
    seed: u64,
) -> Result<Packing, EngineError> {
    if !(phi > 0.0 && phi <= 0.35) {
        return Err(EngineError::InvalidInput(format!(
            "random insertion needs phi in (0, 0.35], got {phi}"
        )));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut radii: Vec<f64> = (0..n)
        .map(|_| 0.5 * d_mean_m * (1.0 + polydispersity * (2.0 * rng.gen::<f64>() - 1.0)))
        .collect();
    // Insert the big ones first (RSA stalls on them last).
    radii.sort_by(|a, b| b.total_cmp(a));
    let vs: f64 = radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let side = (vs / phi).cbrt();
    let mut pos: Vec<Vector> = Vec::with_capacity(n);
    for (k, &r) in radii.iter().enumerate() {
        let mut tries = 0;
        loop {
            tries += 1;
            if tries > 100_000 {
                return Err(EngineError::InvalidInput(format!(
                    "random insertion stalled at particle {k} of {n}"
                )));
            }
            let x = Vector::new(rng.gen(), rng.gen(), rng.gen()) * side;
            let ok = pos.iter().zip(&radii).all(|(y, ry)| {
                let mut d = x - y;
                for a in 0..3 {
                    d[a] -= side * (d[a] / side).round();
                }
                d.norm_squared() > (r + ry) * (r + ry)
            });
            if ok {
                pos.push(x);
                break;
            }
        }
    }
    Ok(Packing {
        cell: Matrix::identity() * side,
        positions: pos,
        radii,
        density_kg_per_m3: vec![rho_kg_per_m3; n],
        velocities: None,
    })
}

/// Compresses `packing` frictionlessly (μ = 0, background drag 0.05, viscous contact damping
/// ζ = 0.5, Δt = 0.1 sqrt(m/k_n)) at the compressive strain `strain_per_step` per step,
/// pausing whenever the contact pressure exceeds `p_dimless k_n / d_mean`, until the packing
/// holds that pressure for 3000 steps without being compressed: a jammed packing just above
/// its jamming point. Then relaxes 2000 steps and returns it at rest. (Compressing at a fixed
/// rate to a fixed φ instead builds a large dynamic pressure: the rate-dependent stress of a
/// dense granular flow.)
pub fn compress_frictionless(
    packing: &Packing,
    kn_n_per_m: f64,
    p_dimless: f64,
    strain_per_step: f64,
) -> Result<Packing, EngineError> {
    let material = Material {
        kn_n_per_m,
        ks_n_per_m: 0.0,
        friction: 0.0,
    };
    let params = EngineParams {
        time_step: TimeStep::Auto(0.1),
        damping: Damping {
            background_drag: 0.05,
            contact_viscous_ratio: 0.5,
            ..Damping::default()
        },
        ..EngineParams::default()
    };
    let mut e = Engine::new(packing, material, params)?;
    let dt = e.dt_s();
    let n = packing.radii.len() as f64;
    let d_mean = 2.0 * packing.radii.iter().sum::<f64>() / n;
    let p_cap = p_dimless * kn_n_per_m / d_mean;
    let compress = CellControl::isotropic_strain_rate(strain_per_step / dt);
    let mut held = 0;
    while held < 3000 {
        if e.observables().p_pa < p_cap {
            e.set_control(compress)?;
            held = 0;
        } else {
            e.set_control(CellControl::hold())?;
            held += 1;
        }
        e.step()?;
    }
    e.set_control(CellControl::hold())?;
    e.run(2000)?;
    let mut out = e.to_packing();
    out.velocities = None;
    Ok(out)
}
