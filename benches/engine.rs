//! Micro-benchmarks of the engine's hot paths and of the criteria (issue 7, item 4), so that
//! regressions show: `cargo bench` (criterion; reports in target/criterion).
//!
//! - `force_pass/10k`: one contact force pass (geometry, law, history, sums) over a loaded
//!   packing of 10,000 Toyoura spheres just above jamming;
//! - `neighbour_rebuild/10k`: one Verlet-list build (wrap, binning, pair search, history merge);
//! - `step/10k`: one whole engine step (drift, neighbour check, forces, assembly, kick);
//! - `criteria_row/20k`: `compute_row` of a 20,000-sphere record with the increment from the
//!   previous record (second-order work) and two percolation thresholds.

use criterion::{criterion_group, criterion_main, Criterion};
use jam::criteria::inertial::RateMeasure;
use jam::criteria::quantities::{compute_row, RowContext};
use jam::criteria::testing::{build_record, random_spheres, relax};
use jam::engine::sample::{generate, Psd};
use jam::engine::{CellControl, Damping, Engine, EngineParams, Material, TimeStep};
use jam::math::{Matrix, Vector};

/// 10,000 Toyoura spheres generated at φ0 = 0.62 and compressed for 400 steps: loaded contacts.
fn loaded_engine() -> Engine {
    let psd = Psd::from_table_csv(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/data/toyoura_psd.csv"
    )))
    .expect("the Toyoura table reads");
    let packing = generate(10_000, &psd, 2650.0, 0.62, 2).expect("the packing generates");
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
}

fn criteria_benches(c: &mut Criterion) {
    let mut cfg = random_spheres(20_000, 0.70, 0.2, 2026);
    cfg.friction = 0.0;
    relax(&mut cfg, 60, 1e-5);
    let a = build_record(&cfg);
    let b = build_record(&cfg.deformed(&Matrix::from_diagonal(&Vector::new(1.0, 1.0, 1.0 - 1e-6))));
    let ctx = RowContext {
        stage: 0,
        stage_kind: "triaxial".into(),
        stage_start_cell: a.cell,
        q_target: None,
        p_target: None,
        cyclic: None,
        percolation_k: vec![1.0, 2.2],
        p_tol_pa: 1.0,
        d50_m: 1e-3,
        rate_measure: RateMeasure::Deviatoric,
    };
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
