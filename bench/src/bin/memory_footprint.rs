//! Resident memory of the engine at large N: a packing of N0 Toyoura spheres
//! generated at φ0 = 0.62 (cached in target/step_profile_N0.data) is tiled periodically
//! `k × k × k` times (a valid packing of k³ N0 spheres: periodic images do not overlap), an
//! engine is built on it and stepped S times under compression, with one record at the end.
//! Measure with `/usr/bin/time -v` (maximum resident set size).
//!
//! `cargo run -p jam-bench --release --bin memory_footprint -- [N0] [k] [S]`

use jam::engine::sample::Packing;
use jam::engine::{CellControl, Engine};
use jam::math::Vector;
use jam_bench::workload::{cached_toyoura_packing, profile_setup};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n0: usize = args.next().map_or(Ok(10_000), |s| s.parse())?;
    let k: usize = args.next().map_or(Ok(1), |s| s.parse())?;
    let steps: u64 = args.next().map_or(Ok(5), |s| s.parse())?;
    let base = cached_toyoura_packing(n0)?;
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
    let (material, params) = profile_setup();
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
