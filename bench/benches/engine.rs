//! Micro-benchmarks of the engine's hot paths and of the criteria, so that
//! regressions show: `cargo bench -p jam-bench` (criterion; reports in target/criterion).
//!
//! - `force_pass/10k`: one contact force pass (geometry, law, history, sums) over a loaded
//!   packing of 10,000 Toyoura spheres just above jamming;
//! - `neighbour_rebuild/10k`: one Verlet-list build (wrap, binning, pair search, history merge);
//! - `step/10k`: one whole engine step (drift, neighbour check, forces, assembly, kick);
//! - `record/10k`: the read-only snapshot `Engine::record` of that packing (what every record
//!   of a run costs before its criteria);
//! - `criteria_row/20k`: `compute_row` of a 20,000-sphere record with the increment from the
//!   previous record (second-order work) and two percolation thresholds.

use criterion::{criterion_group, criterion_main, Criterion};
use jam::criteria::quantities::compute_row;
use jam::criteria::testing::strained_record_pair;
use jam::engine::sample::generate;
use jam::engine::{CellControl, Engine};
use jam_bench::workload::{profile_setup, toyoura_psd};

/// 10,000 Toyoura spheres generated at φ0 = 0.62 and compressed for 400 steps: loaded contacts.
fn loaded_engine() -> Engine {
    let psd = toyoura_psd().expect("the Toyoura table reads");
    let packing = generate(10_000, &psd, 2650.0, 0.62, 2).expect("the packing generates");
    let (material, params) = profile_setup();
    let mut e = Engine::new(&packing, material, params).expect("the engine starts");
    e.set_control(CellControl::isotropic_strain_rate(1e-6 / e.dt_s()))
        .expect("valid control");
    e.run(400).expect("stable");
    e.set_control(CellControl::hold()).expect("valid control");
    e
}

fn engine_benches(c: &mut Criterion) {
    let mut e = loaded_engine();
    c.bench_function("force_pass/10k", |b| b.iter(|| e.bench_force_pass()));
    c.bench_function("neighbour_rebuild/10k", |b| {
        b.iter(|| e.bench_neighbor_rebuild().expect("rebuild"))
    });
    c.bench_function("step/10k", |b| b.iter(|| e.step().expect("stable")));
    e.settle().expect("stable");
    c.bench_function("record/10k", |b| b.iter(|| e.record()));
}

fn criteria_benches(c: &mut Criterion) {
    let (a, b, ctx, _) = strained_record_pair(20_000, 60);
    let row_a = compute_row(&a, None, &ctx).expect("valid record");
    c.bench_function("criteria_row/20k", |bch| {
        bch.iter(|| compute_row(&b, Some((&a, &row_a)), &ctx).expect("valid record"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = engine_benches, criteria_benches
}
criterion_main!(benches);
