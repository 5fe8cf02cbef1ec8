//! Energy conservation without damping or friction on a dense random packing.

use jam::engine::sample::Packing;
use jam::engine::testing::{compress_frictionless, random_gas};
use jam::engine::{Engine, EngineParams, Material, TimeStep};
use jam::math::Vector;
use rand::{Rng, SeedableRng};

#[test]
fn total_energy_drifts_less_than_1e_minus_4_over_1e5_steps() {
    let kn = 1.0e5;
    let gas = random_gas(250, 0.3, 1e-3, 0.2, 2650.0, 11).unwrap();
    let dense: Packing = compress_frictionless(&gas, kn, 1e-3, 2e-5).unwrap();
    // Random velocities with a kinetic energy about the elastic energy of the packing.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut p = dense.clone();
    p.velocities = Some(
        (0..p.radii.len())
            .map(|_| Vector::new(rng.gen(), rng.gen(), rng.gen()) - Vector::repeat(0.5))
            .collect(),
    );
    let material = Material {
        kn_n_per_m: kn,
        ks_n_per_m: 0.0,
        friction: 0.0,
    };
    let params = EngineParams {
        time_step: TimeStep::Auto(0.02),
        ..EngineParams::default()
    };
    let mut e = Engine::new(&p, material, params).unwrap();
    let energy = |e: &Engine| e.kinetic_energy_j() + e.potential_energy_j();
    let (ek0, ep0) = (e.kinetic_energy_j(), e.potential_energy_j());
    let e0 = energy(&e);
    assert!(ep0 > 0.1 * e0 && ek0 > 0.1 * e0, "ek {ek0:e} ep {ep0:e}");
    let mut max_dev: f64 = 0.0;
    let window = |e: &mut Engine, steps: u64| -> f64 {
        let mut s = 0.0;
        for _ in 0..steps {
            e.step().unwrap();
            s += energy(e);
        }
        s / steps as f64
    };
    let first = window(&mut e, 1000);
    for _ in 0..98 {
        e.run(999).unwrap();
        max_dev = max_dev.max((energy(&e) - e0).abs() / e0);
        e.step().unwrap();
    }
    let last = window(&mut e, 1000);
    assert_eq!(e.step_count(), 100_000);
    let drift = (last - first).abs() / e0;
    println!(
        "E0 = {e0:.6e} J, drift of the 1000-step mean over 1e5 steps {drift:.2e}, largest \
         instantaneous deviation {max_dev:.2e}, {} neighbour builds",
        e.neighbor_builds()
    );
    assert!(drift < 1e-4, "drift {drift:e}");
    assert!(max_dev < 1e-3, "deviation {max_dev:e}");
}
