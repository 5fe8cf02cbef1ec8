//! A fixed workload for instruction-count profiling of the step (`valgrind --tool=callgrind`):
//! N Toyoura spheres generated at φ0 (default 0.62; cached in target/step_profile_N*.data), compressed isotropically (contacts loaded), S steps
//! in one thread, with a record every 100 steps; with `shear` as fourth argument, a
//! constant-volume triaxial compression at an axial strain of 1e-6 per step instead (a packing
//! with few contacts, most listed pairs apart: the shear phase of `bench/lammps-compare.sh`).
//!
//! `cargo build -p jam-bench --release --bin step_profile && valgrind --tool=callgrind
//!  target/release/step_profile [N] [S] [PHI0] [shear]`
//!
//! With `--sums-at-records` the passes between records leave the elastic sums (stress, energy,
//! stiffness) to the record that reads them (`Engine::set_elastic_sums_every_step(false)`):
//! the same state hash.
//!
//! With `--lammps-input FILE` it runs nothing and writes LAMMPS's input of the same workload
//! (the cached packing, the same law, Δt, skin, rate and S steps) to FILE, for
//! `bench/instructions-vs-lammps.sh`.

use jam::engine::{CellControl, Engine};
use jam_bench::workload::{
    cached_toyoura_packing_at, cached_toyoura_packing_path, profile_lammps_input, profile_setup,
    PROFILE_STRAIN_PER_STEP,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut all: Vec<String> = std::env::args().skip(1).collect();
    let lammps_input = match all.iter().position(|a| a == "--lammps-input") {
        Some(k) if k + 1 < all.len() => {
            let file = all.remove(k + 1);
            all.remove(k);
            Some(file)
        }
        Some(_) => return Err("--lammps-input needs a file name".into()),
        None => None,
    };
    let sums_at_records = match all.iter().position(|a| a == "--sums-at-records") {
        Some(k) => {
            all.remove(k);
            true
        }
        None => false,
    };
    let mut args = all.into_iter();
    let n: usize = args.next().map_or(Ok(4000), |s| s.parse())?;
    let steps: u64 = args.next().map_or(Ok(300), |s| s.parse())?;
    let phi0: f64 = args.next().map_or(Ok(0.62), |s| s.parse())?;
    let shear = args.next().is_some_and(|s| s == "shear");
    // Generated once, then read back (so that a profile of the steps is not one of the
    // generator).
    let packing = cached_toyoura_packing_at(n, phi0)?;
    let (material, params) = profile_setup();
    if let Some(file) = lammps_input {
        let e = Engine::new(&packing, material, params)?;
        let data = cached_toyoura_packing_path(n, phi0);
        let text = profile_lammps_input(&e, &data.to_string_lossy(), shear, steps);
        std::fs::write(&file, text)?;
        return Ok(());
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| -> Result<(), jam::engine::EngineError> {
        let mut e = Engine::new(&packing, material, params)?;
        e.set_elastic_sums_every_step(!sums_at_records);
        e.set_control(if shear {
            CellControl::constant_volume_triaxial(PROFILE_STRAIN_PER_STEP / e.dt_s())
        } else {
            CellControl::isotropic_strain_rate(PROFILE_STRAIN_PER_STEP / e.dt_s())
        })?;
        let t = std::time::Instant::now();
        for k in 1..=steps {
            // As `jam run` steps: the second half kick waits for the next step's pass.
            e.advance()?;
            if k % 100 == 0 {
                e.settle()?;
                std::hint::black_box(e.record());
            }
        }
        e.settle()?;
        let wall_s = t.elapsed().as_secs_f64();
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
            "{wall_s:.3} s, {:.3e} particle-steps/s",
            (n as f64 * steps as f64) / wall_s
        );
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
