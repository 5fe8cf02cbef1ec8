//! Cost of the criteria per record on a dense 20,000-particle packing (issue 4, item 4).
//!
//! Builds a random packing of 20,000 spheres (radii 0.5 mm ± 20 %) at φ = 0.70, relaxes it by
//! FIRE with the criteria's test helper, then times `compute_row` with the increment from a
//! slightly strained copy (so second-order work is included) and two percolation thresholds
//! (k = 1, 2.2). For scale it also times one full contact search of the same packing, a lower
//! bound on the cost of one integration step of a DEM engine.
//!
//! Run: `cargo run --release --example criteria_cost`.

use jam::criteria::inertial::RateMeasure;
use jam::criteria::quantities::{compute_row, RowContext};
use jam::criteria::testing::{build_record, find_contacts, random_spheres, relax};
use jam::math::{Matrix, Vector};
use std::time::Instant;

fn main() {
    let n = 20_000;
    let t0 = Instant::now();
    let mut cfg = random_spheres(n, 0.70, 0.2, 2026);
    cfg.friction = 0.0;
    let left = relax(&mut cfg, 3_000, 1e-5);
    println!(
        "packing: {n} spheres, phi = 0.70, relaxed in {:.1} s (largest force left {left:.2e} N)",
        t0.elapsed().as_secs_f64()
    );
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
    println!(
        "record: {} contacts, C* = {:.3}, p = {:.3e} Pa, Q6 = {:.4}",
        b.contacts.len(),
        row_a.coord_star,
        row_a.p,
        row_a.order_q6.unwrap_or(f64::NAN)
    );

    let repeats = 30;
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let t = Instant::now();
        let row = compute_row(&b, Some((&a, &row_a)), &ctx).expect("valid record");
        times.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(row);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "compute_row (with W2 increment, 2 percolation k): median {:.2} ms, min {:.2} ms, max {:.2} ms per record",
        times[repeats / 2],
        times[0],
        times[repeats - 1]
    );

    let mut search = Vec::with_capacity(10);
    for _ in 0..10 {
        let t = Instant::now();
        let pairs = find_contacts(&b.cell, &b.positions, &b.radii);
        search.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(pairs);
    }
    search.sort_by(f64::total_cmp);
    println!(
        "one contact search (cell list, lower bound of one DEM step): median {:.2} ms",
        search[5]
    );
}
