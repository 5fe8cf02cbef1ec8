//! A fixed workload for instruction-count profiling of the step (`valgrind --tool=callgrind`):
//! N Toyoura spheres generated at φ0 (default 0.62; cached in target/step_profile_N*.data), compressed isotropically (contacts loaded), S steps
//! in one thread, with a record every 100 steps.
//!
//! `cargo build --release --example step_profile && valgrind --tool=callgrind
//!  target/release/examples/step_profile [N] [S] [PHI0]`

use jam::engine::testing::{cached_toyoura_packing_at, profile_setup};
use jam::engine::{CellControl, Engine};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(Ok(4000), |s| s.parse())?;
    let steps: u64 = args.next().map_or(Ok(300), |s| s.parse())?;
    let phi0: f64 = args.next().map_or(Ok(0.62), |s| s.parse())?;
    // Generated once, then read back (so that a profile of the steps is not one of the
    // generator).
    let packing = cached_toyoura_packing_at(n, phi0)?;
    let (material, params) = profile_setup();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| -> Result<(), jam::engine::EngineError> {
        let mut e = Engine::new(&packing, material, params)?;
        e.set_control(CellControl::isotropic_strain_rate(1e-6 / e.dt_s()))?;
        for k in 1..=steps {
            e.step()?;
            if k % 100 == 0 {
                std::hint::black_box(e.record());
            }
        }
        let o = e.observables();
        // FNV-1a of the whole state, to check that an optimisation keeps every bit.
        let state_hash = e
            .checkpoint()
            .iter()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
                (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
            });
        println!("state hash {state_hash:016x}");
        println!(
            "N = {n}, {steps} steps: phi = {:.5}, p = {:.4e} Pa, z = {:.3}, {} neighbour builds, {} listed pairs, {} touching",
            o.phi,
            o.p_pa,
            2.0 * o.n_contacts as f64 / n as f64,
            e.neighbor_builds(),
            e.n_candidate_pairs(),
            o.n_contacts
        );
        Ok(())
    })?;
    Ok(())
}
