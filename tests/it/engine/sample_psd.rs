//! Size distributions against their analytical moments, and the Toyoura sieve table against the
//! mass-passing curve of a sampled 20,186-particle set.
//!
//! Statistical tolerance: with N = 1e5 draws the sample mean has standard error
//! `SE_mean = sqrt(Var/N)` and the sample variance `SE_var = sqrt((μ₄ − Var²)/N)`, μ₄ the
//! fourth central moment, all computed from the analytical raw moments `⟨d^k⟩`. Each test
//! allows 4 standard errors (a false failure has probability ≈ 6e-5 per check; the seed is fixed,
//! so the outcome is in any case reproducible).

use jam::engine::sample::Psd;
use std::path::Path;

const N: usize = 100_000;

fn toyoura() -> Psd {
    Psd::from_table_csv(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/data/toyoura_psd.csv"
    )))
    .unwrap()
}

/// Checks the sampled mean and variance of `psd` against its analytical moments; returns the
/// deviations in standard errors.
fn check_moments(psd: &Psd, seed: u64) -> (f64, f64) {
    let d = psd.sample_diameters(N, seed).unwrap();
    assert_eq!(d.len(), N);
    let (dmin, dmax) = (psd.min_diameter(), psd.max_diameter());
    assert!(
        d.iter().all(|&x| x >= dmin && x <= dmax),
        "{psd:?}: a draw outside its support"
    );
    let n = N as f64;
    let mean = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let m: Vec<f64> = (0..=4).map(|k| psd.number_moment(k)).collect();
    let mu = m[1];
    let var_a = m[2] - mu * mu;
    let mu4 = m[4] - 4.0 * m[3] * mu + 6.0 * m[2] * mu * mu - 3.0 * mu.powi(4);
    let se_mean = (var_a / n).sqrt();
    let se_var = ((mu4 - var_a * var_a) / n).sqrt();
    let z_mean = (mean - mu) / se_mean;
    let z_var = (var - var_a) / se_var;
    println!(
        "{psd:?}: mean {mean:.6e} vs {mu:.6e} ({z_mean:+.2} SE), var {var:.6e} vs {var_a:.6e} ({z_var:+.2} SE)"
    );
    assert!(z_mean.abs() < 4.0, "{psd:?}: mean off by {z_mean} SE");
    assert!(z_var.abs() < 4.0, "{psd:?}: variance off by {z_var} SE");
    (z_mean, z_var)
}

#[test]
fn uniform_by_number_matches_its_moments() {
    let psd = Psd::Uniform {
        dmin_m: 1e-4,
        dmax_m: 3e-4,
    };
    // Textbook: mean (a+b)/2, variance (b−a)²/12.
    assert!((psd.number_moment(1) - 2e-4).abs() < 1e-18);
    let var = psd.number_moment(2) - psd.number_moment(1).powi(2);
    assert!((var / (4e-8 / 12.0) - 1.0).abs() < 1e-9);
    check_moments(&psd, 1);
}

#[test]
fn lognormal_truncated_at_three_sigma_matches_its_moments() {
    for sigma in [0.1, 0.25, 0.5] {
        check_moments(
            &Psd::Lognormal {
                median_m: 2e-4,
                sigma,
            },
            2,
        );
    }
}

#[test]
fn toyoura_table_by_number_matches_its_moments() {
    check_moments(&toyoura(), 3);
}

#[test]
fn bidisperse_has_exactly_its_number_fraction() {
    let psd = Psd::Bidisperse {
        d_small_m: 1e-3,
        d_large_m: 1.4e-3,
        number_fraction_small: 0.3,
    };
    let d = psd.sample_diameters(N, 4).unwrap();
    let small = d.iter().filter(|&&x| x == 1e-3).count();
    let large = d.iter().filter(|&&x| x == 1.4e-3).count();
    assert_eq!((small, large), (30_000, 70_000));
    let mean = d.iter().sum::<f64>() / N as f64;
    // 0.3·1 mm + 0.7·1.4 mm = 1.28 mm, exact up to the round-off of summing 1e5 terms
    // (measured 1.1e-12 relative).
    assert!((mean / 1.28e-3 - 1.0).abs() < 1e-10, "mean {mean:e}");
    assert!((psd.number_moment(1) - 1.28e-3).abs() < 1e-18);
    // Shuffled: the small ones are not all at the front.
    assert!(d[..30_000].contains(&1.4e-3));
}

#[test]
fn mono_is_exact() {
    let d = Psd::Mono { d_m: 2e-4 }.sample_diameters(1000, 1).unwrap();
    assert!(d.iter().all(|&x| x == 2e-4));
}

#[test]
fn sampling_is_deterministic() {
    for psd in [
        toyoura(),
        Psd::Lognormal {
            median_m: 1e-3,
            sigma: 0.2,
        },
    ] {
        let a = psd.sample_diameters(1000, 9).unwrap();
        let b = psd.sample_diameters(1000, 9).unwrap();
        let c = psd.sample_diameters(1000, 10).unwrap();
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_ne!(a, c);
    }
}

/// Percent of the mass of `d` (diameters) in particles of diameter ≤ each sieve.
fn mass_passing_percent(d: &[f64], sieves: &[f64]) -> Vec<f64> {
    let total: f64 = d.iter().map(|x| x.powi(3)).sum();
    sieves
        .iter()
        .map(|&s| {
            100.0
                * d.iter()
                    .filter(|&&x| x <= s)
                    .map(|x| x.powi(3))
                    .sum::<f64>()
                / total
        })
        .collect()
}

#[test]
fn toyoura_sample_of_20186_reproduces_the_sieve_curve_by_mass() {
    let psd = toyoura();
    let Psd::Table { rows } = &psd else {
        unreachable!()
    };
    let sieves: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let table: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let d = psd.sample_diameters(20_186, 1).unwrap();
    let got = mass_passing_percent(&d, &sieves);
    let worst = got
        .iter()
        .zip(&table)
        .map(|(g, t)| (g - t).abs())
        .fold(0.0, f64::max);
    println!("sieves {sieves:?}\ntable  {table:?}\nsample {got:.2?}\nworst {worst:.3} pp");
    assert!(
        worst < 1.5,
        "mass-passing curve off by {worst} percentage points"
    );

    // The same table read as a NUMBER distribution (inverse of the linear percent-passing curve)
    // is far too coarse by mass: this is what the d⁻³ conversion corrects.
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let naive: Vec<f64> = (0..20_186)
        .map(|_| {
            let u = 100.0 * rng.gen::<f64>();
            let k = table.partition_point(|&p| p <= u).clamp(1, table.len() - 1);
            let (p0, p1) = (table[k - 1], table[k]);
            sieves[k - 1] + (sieves[k] - sieves[k - 1]) * (u - p0) / (p1 - p0)
        })
        .collect();
    let wrong = mass_passing_percent(&naive, &sieves);
    let worst_naive = wrong
        .iter()
        .zip(&table)
        .map(|(g, t)| (g - t).abs())
        .fold(0.0, f64::max);
    println!("number-read sample {wrong:.2?}, worst {worst_naive:.2} pp");
    assert!(
        worst_naive > 10.0,
        "a number-based reading would only be off by {worst_naive} pp"
    );
}

#[test]
fn toyoura_mass_median_and_size_ratio() {
    let psd = toyoura();
    // 50 % passing lies between 0.180 mm (35 %) and 0.210 mm (60 %): 0.18 + 0.03·15/25 = 0.198 mm.
    assert!((psd.d50_by_mass() - 0.198e-3).abs() < 1e-15);
    assert!((psd.max_diameter() / psd.min_diameter() - 3.55).abs() < 1e-12);
    // The number mean is well below the mass median (fines dominate by number).
    assert!(psd.number_moment(1) < 0.9 * psd.d50_by_mass());
}
