//! Engine throughput on a dense, jammed packing of 10,000 spheres (φ ≈ 0.64, μ = 0.25):
//! particle-steps per second with 1 and with 2 threads.
//!
//! `cargo run -p jam-bench --release --bin engine_throughput`

use jam::engine::testing::{compress_frictionless, random_gas};
use jam::engine::{CellControl, Damping, Engine, EngineError, EngineParams, Material, TimeStep};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let kn = 1.0e5;
    let n = 10_000;
    let t0 = Instant::now();
    let gas = random_gas(n, 0.3, 1e-3, 0.2, 2650.0, 1)?;
    let dense = compress_frictionless(&gas, kn, 1e-3, 5e-5)?;
    println!(
        "prepared {n} spheres at phi = {:.4} in {:.1} s",
        dense.solid_fraction(),
        t0.elapsed().as_secs_f64()
    );
    let material = Material {
        kn_n_per_m: kn,
        ks_n_per_m: 0.5 * kn,
        friction: 0.25,
    };
    let params = EngineParams {
        time_step: TimeStep::Auto(0.1),
        damping: Damping {
            local_alpha: 0.2,
            ..Damping::default()
        },
        ..EngineParams::default()
    };
    let steps = 2000;
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let rate = pool.install(|| -> Result<f64, EngineError> {
            let mut e = Engine::new(&dense, material, params)?;
            // Slow drained-like shear so that contacts slide and the list is rebuilt.
            e.set_control(CellControl::simple_shear(1e-6 / e.dt_s()))?;
            e.run(100)?;
            let t = Instant::now();
            e.run(steps)?;
            let s = t.elapsed().as_secs_f64();
            let o = e.observables();
            println!(
                "{threads} thread(s): {} contacts, z = {:.2}, {} neighbour builds",
                o.n_contacts,
                2.0 * o.n_contacts as f64 / n as f64,
                e.neighbor_builds()
            );
            Ok((n as f64) * (steps as f64) / s)
        })?;
        println!("{threads} thread(s): {rate:.3e} particle-steps/s");
    }
    Ok(())
}
