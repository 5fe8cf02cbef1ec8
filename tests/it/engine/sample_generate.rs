//! Whole-tool tests of sample generation: solid fraction reached, no overlap (O(N) and O(N²)
//! checks), determinism, the paper's Toyoura sample, and equal spheres up to φ0 = 0.6.

use jam::engine::sample::cell_list;
use jam::engine::sample::overlap::{max_overlap_m, min_gap_brute_force_m};
use jam::engine::sample::{generate, generate_with_stats, Psd};
use std::path::Path;
use std::time::Instant;

fn toyoura() -> Psd {
    Psd::from_table_csv(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/data/toyoura_psd.csv"
    )))
    .expect("the shipped Toyoura table parses")
}

#[test]
fn toyoura_20186_spheres_at_phi0_half_are_overlap_free() {
    let psd = toyoura();
    let t0 = Instant::now();
    let (p, stats) = generate_with_stats(20_186, &psd, 2650.0, 0.5, 1).unwrap();
    let seconds = t0.elapsed().as_secs_f64();
    println!("Toyoura N = 20186, phi0 = 0.5: {seconds:.2} s, {stats:?}");
    assert_eq!(p.radii.len(), 20_186);
    assert!(
        (p.solid_fraction() - 0.5).abs() < 1e-12,
        "phi = {}",
        p.solid_fraction()
    );
    assert_eq!(max_overlap_m(&p), 0.0);
    assert!(stats.min_relative_gap >= 0.0);
    // Size ratio of the sample within the table's 3.55.
    let (rmin, rmax) = p
        .radii
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    assert!(
        rmax / rmin <= 3.55 + 1e-12 && rmax / rmin > 3.0,
        "ratio {}",
        rmax / rmin
    );
    assert!(seconds < 60.0, "took {seconds} s");

    // The growth is isotropic, so the near-contact fabric ⟨n⊗n⟩ over pairs closer than 1 % of
    // r_min must be I/3 up to sampling noise: for isotropic n, Var(n_x²) = 4/45, so a diagonal
    // component has standard deviation 0.30/sqrt(pairs) (off-diagonal 0.26/sqrt(pairs)). Allow
    // 5 of them (measured: 0.0036 for 16,257 pairs, 1.5 standard deviations).
    let mut fabric = jam::math::Matrix::zeros();
    let mut pairs = 0usize;
    cell_list::for_each_pair_within(
        &p.cell,
        &p.positions,
        2.0 * rmax + 0.01 * rmin,
        |i, j, _, l| {
            let gap = l.norm() - p.radii[i] - p.radii[j];
            if gap < 0.01 * rmin {
                let n = l.normalize();
                fabric += n * n.transpose();
                pairs += 1;
            }
        },
    );
    fabric /= pairs as f64;
    let deviation = (fabric - jam::math::Matrix::identity() / 3.0).abs().max();
    println!(
        "near pairs {pairs} ({:.2} per particle), fabric deviation from I/3: {deviation:.4}",
        2.0 * pairs as f64 / 20_186.0
    );
    assert!(pairs > 10_000);
    assert!(deviation < 1.5 / (pairs as f64).sqrt(), "fabric {fabric}");
}

#[test]
fn equal_spheres_reach_phi0_0_6_without_overlap() {
    let psd = Psd::Mono { d_m: 2e-4 };
    let t0 = Instant::now();
    let (p, stats) = generate_with_stats(1000, &psd, 2650.0, 0.6, 11).unwrap();
    println!(
        "mono N = 1000, phi0 = 0.6: {:.2} s, {stats:?}",
        t0.elapsed().as_secs_f64()
    );
    assert!((p.solid_fraction() - 0.6).abs() < 1e-12);
    assert_eq!(max_overlap_m(&p), 0.0);
    let gap = min_gap_brute_force_m(&p);
    assert!(gap > 0.0, "min gap {gap}");
}

#[test]
fn same_seed_same_packing_bit_for_bit_other_seed_differs() {
    let psd = Psd::Lognormal {
        median_m: 2e-4,
        sigma: 0.3,
    };
    let a = generate(500, &psd, 2650.0, 0.55, 5).unwrap();
    let b = generate(500, &psd, 2650.0, 0.55, 5).unwrap();
    let c = generate(500, &psd, 2650.0, 0.55, 6).unwrap();
    let bits = |p: &jam::engine::sample::Packing| -> Vec<u64> {
        p.positions
            .iter()
            .flat_map(|x| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .chain(p.radii.iter().map(|r| r.to_bits()))
            .chain(p.cell.iter().map(|h| h.to_bits()))
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    assert!(min_gap_brute_force_m(&a) > 0.0);
    assert!((a.solid_fraction() - 0.55).abs() < 1e-12);
}

#[test]
fn every_psd_form_generates_at_phi0_half() {
    let forms = [
        Psd::Uniform {
            dmin_m: 1e-4,
            dmax_m: 3e-4,
        },
        Psd::Bidisperse {
            d_small_m: 1e-3,
            d_large_m: 1.4e-3,
            number_fraction_small: 0.5,
        },
        Psd::Lognormal {
            median_m: 2e-4,
            sigma: 0.25,
        },
    ];
    for psd in forms {
        let p = generate(400, &psd, 2650.0, 0.5, 2).unwrap();
        assert!((p.solid_fraction() - 0.5).abs() < 1e-12, "{psd:?}");
        assert!(min_gap_brute_force_m(&p) > 0.0, "{psd:?}");
        assert_eq!(max_overlap_m(&p), 0.0, "{psd:?}");
        assert!(p.velocities.is_none());
    }
}

#[test]
fn a_phi0_beyond_jamming_is_a_clear_error() {
    // Frictionless equal spheres jam near 0.64: 0.72 cannot be reached without overlap.
    let e = generate(300, &Psd::Mono { d_m: 1e-3 }, 2650.0, 0.72, 1).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("lower phi0"), "{msg}");
}

#[test]
fn a_dilute_phi0_needs_insertion_only() {
    let psd = Psd::Uniform {
        dmin_m: 1e-4,
        dmax_m: 2e-4,
    };
    let (p, stats) = generate_with_stats(500, &psd, 1000.0, 0.1, 8).unwrap();
    assert_eq!(stats.growth_steps, 0);
    assert_eq!(stats.fire_iterations, 0);
    assert!((p.solid_fraction() - 0.1).abs() < 1e-12);
    assert!(min_gap_brute_force_m(&p) > 0.0);
    assert!(p.check().is_ok());
    // Largest first.
    assert!(p.radii.windows(2).all(|w| w[0] >= w[1]));
}
