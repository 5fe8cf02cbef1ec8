//! Resident memory of the engine at large N (issue 7): a packing of N0 Toyoura spheres
//! generated at φ0 = 0.62 (cached in target/step_profile_N0.data) is tiled periodically
//! `k × k × k` times (a valid packing of k³ N0 spheres: periodic images do not overlap), an
//! engine is built on it and stepped S times under compression, with one record at the end.
//! Measure with `/usr/bin/time -v` (maximum resident set size).
//!
//! `cargo run --release --example memory_footprint -- [N0] [k] [S]`

use jam::engine::sample::{generate, read_lammps_data, write_lammps_data, Packing, Psd};
use jam::engine::{CellControl, Damping, Engine, EngineParams, Material, TimeStep};
use jam::math::Vector;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n0: usize = args.next().map_or(Ok(10_000), |s| s.parse())?;
    let k: usize = args.next().map_or(Ok(1), |s| s.parse())?;
    let steps: u64 = args.next().map_or(Ok(5), |s| s.parse())?;
    let psd = Psd::from_table_csv(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/data/toyoura_psd.csv"
    )))?;
    let cache = std::path::PathBuf::from(format!(
        "{}/target/step_profile_{n0}.data",
        env!("CARGO_MANIFEST_DIR")
    ));
    let base = match read_lammps_data(&cache) {
        Ok(p) => p,
        Err(_) => {
            let p = generate(n0, &psd, 2650.0, 0.62, 2)?;
            write_lammps_data(&p, &cache)?;
            p
        }
    };
    let mut tiled = Packing {
        cell: base.cell * (k as f64),
        positions: Vec::with_capacity(n0 * k * k * k),
        radii: Vec::with_capacity(n0 * k * k * k),
        density_kg_per_m3: Vec::with_capacity(n0 * k * k * k),
        velocities: None,
    };
    for a in 0..k {
        for b in 0..k {
            for c in 0..k {
                let shift = base.cell * Vector::new(a as f64, b as f64, c as f64);
                tiled
                    .positions
                    .extend(base.positions.iter().map(|x| x + shift));
                tiled.radii.extend_from_slice(&base.radii);
                tiled
                    .density_kg_per_m3
                    .extend_from_slice(&base.density_kg_per_m3);
            }
        }
    }
    drop(base);
    let n = tiled.radii.len();
    let material = Material {
        kn_n_per_m: 1e5,
        ks_n_per_m: 0.5e5,
        friction: 0.25,
    };
    let params = EngineParams {
        time_step: TimeStep::Auto(0.1),
        damping: Damping {
            contact_viscous_ratio: 0.3,
            ..Damping::default()
        },
        ..EngineParams::default()
    };
    let t = Instant::now();
    let mut e = Engine::new(&tiled, material, params)?;
    drop(tiled);
    let built = t.elapsed().as_secs_f64();
    e.set_control(CellControl::isotropic_strain_rate(1e-6 / e.dt_s()))?;
    let t = Instant::now();
    e.run(steps)?;
    let stepped = t.elapsed().as_secs_f64();
    let r = e.record();
    println!(
        "N = {n}: built in {built:.1} s, {steps} steps in {stepped:.1} s ({:.3e} particle-steps/s), {} contacts at the record, p = {:.4e} Pa",
        n as f64 * steps as f64 / stepped,
        r.contacts.len(),
        e.observables().p_pa
    );
    Ok(())
}
