//! Properties of the held-crossing detectors over many random cases: a linear stress law
//! crossing p_tol anywhere on an irregular φ grid is found at its root, whatever the persistence,
//! and compression and decompression over the same law agree (time-reversal symmetry).

use jam::criteria::detect::{detect_run, split_stages, DetectConfig, Direction};
use jam::criteria::series::SeriesRow;
use proptest::prelude::*;

use crate::common;
use common::quiet_row;

fn row(stage: u32, kind: &str, step: u64, phi: f64, p: f64) -> SeriesRow {
    SeriesRow {
        p,
        sigma_xx: p,
        sigma_yy: p,
        sigma_zz: p,
        ..quiet_row(stage, kind, step, step as f64 * 1e-6, phi)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn a_linear_crossing_is_found_at_its_root_on_any_grid(
        phi_c in 0.56f64..0.69,
        k_pa in 1e5f64..1e8,
        gaps in proptest::collection::vec(1e-4f64..2e-3, 150..250),
        persist in 1usize..6,
    ) {
        // Irregular grid from 0.55 up; the law p = p_tol + K (φ − φ_c) is linear everywhere.
        let p_tol = 1e3;
        let mut phis = vec![0.55];
        for g in &gaps {
            phis.push(phis.last().unwrap() + g);
        }
        prop_assume!(phis[phis.len() - 1 - persist] > phi_c);
        let law = |phi: f64| p_tol + k_pa * (phi - phi_c);
        let up: Vec<SeriesRow> = phis
            .iter()
            .enumerate()
            .map(|(i, &phi)| row(0, "compress", i as u64, phi, law(phi)))
            .collect();
        // The same records in reverse, as a decompression.
        let down: Vec<SeriesRow> = phis
            .iter()
            .rev()
            .enumerate()
            .map(|(i, &phi)| row(0, "decompress", i as u64, phi, law(phi)))
            .collect();
        let cfg = DetectConfig { persist, percolation_k: vec![], ..DetectConfig::default() };
        for (rows, dir) in [(&up, Direction::Jamming), (&down, Direction::Unjamming)] {
            let t = detect_run(&split_stages(rows).unwrap(), &cfg);
            let s = t.iter().find(|t| t.detector == "stress").unwrap();
            prop_assert_eq!(s.direction, dir);
            prop_assert!(s.fired && !s.ambiguous);
            let v = s.value.unwrap();
            prop_assert!((v - phi_c).abs() < 1e-12, "{} vs {}", v, phi_c);
        }
    }
}
