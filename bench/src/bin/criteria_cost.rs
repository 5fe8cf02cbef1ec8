//! Cost of the criteria per record on a dense 20,000-particle packing.
//!
//! Builds a random packing of 20,000 spheres (radii 0.5 mm ± 20 %) at φ = 0.70, relaxes it by
//! FIRE with the criteria's test helper, then times `compute_row` with the increment from a
//! slightly strained copy (so second-order work is included) and two percolation thresholds
//! (k = 1, 2.2). For scale it also times one pass of linear-spring normal forces over the same
//! contact list (branch, overlap, force, resultants): a lower bound on the cost of one
//! integration step of a DEM engine, which also integrates, updates tangential springs and
//! maintains its neighbour lists.
//!
//! Run: `cargo run -p jam-bench --release --bin criteria_cost`.

use jam::criteria::order::bond_order_q6;
use jam::criteria::percolation::{contact_force_norms, percolation};
use jam::criteria::quantities::compute_row;
use jam::criteria::second_order_work::micro_second_order_work;
use jam::criteria::testing::strained_record_pair;
use jam::math::Vector;
use std::time::Instant;

fn main() {
    let n = 20_000;
    let t0 = Instant::now();
    let (a, b, ctx, left) = strained_record_pair(n, 150);
    println!(
        "packing: {n} spheres, phi = 0.70, relaxed in {:.1} s (largest force left {left:.2e} N)",
        t0.elapsed().as_secs_f64()
    );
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

    let inv = b.cell.try_inverse().expect("cell is invertible");
    let part = |name: &str, f: &dyn Fn()| {
        let mut t = Vec::with_capacity(10);
        for _ in 0..10 {
            let start = Instant::now();
            f();
            t.push(start.elapsed().as_secs_f64() * 1e3);
        }
        t.sort_by(f64::total_cmp);
        println!("  {name}: median {:.2} ms", t[5]);
    };
    part("percolation, one k", &|| {
        std::hint::black_box(percolation(&b, &inv, &contact_force_norms(&b), 1.0));
    });
    part("micro second-order work", &|| {
        std::hint::black_box(micro_second_order_work(&a, &b).expect("same particles"));
    });
    part("Q6", &|| {
        std::hint::black_box(bond_order_q6(&b.contacts));
    });

    let mut pass = Vec::with_capacity(10);
    let mut resultant = vec![Vector::zeros(); b.positions.len()];
    for _ in 0..10 {
        let t = Instant::now();
        for f in &mut resultant {
            *f = Vector::zeros();
        }
        for c in &b.contacts {
            let (i, j) = (c.i as usize, c.j as usize);
            let image = Vector::new(c.image[0] as f64, c.image[1] as f64, c.image[2] as f64);
            let l = b.positions[j] + b.cell * image - b.positions[i];
            let d = l.norm();
            let f = l * (b.kn_n_per_m * (b.radii[i] + b.radii[j] - d) / d);
            resultant[j] += f;
            resultant[i] -= f;
        }
        pass.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(&resultant);
    }
    pass.sort_by(f64::total_cmp);
    println!(
        "one normal-force pass over the contacts (lower bound of one DEM step): median {:.3} ms",
        pass[5]
    );
    println!(
        "criteria cost per record = {:.0} such force passes",
        times[repeats / 2] / pass[5]
    );
}
