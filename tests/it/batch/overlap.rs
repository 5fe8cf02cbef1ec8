//! The overlap guard lets a legitimate dense state run: 1,500 monodisperse 1 mm spheres at
//! kn = 1e5 N/m compress to 1 MPa (p d / kn = 1e-2), frictionless and at μ = 0.3, record
//! `overlap_max`, and decompress until they unjam at their jamming points.
//!
//! References: O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003): φ_J ≈ 0.64 for
//! frictionless spheres; Silbert, PRE 83, 046111 (2011) and Agnolin & Roux, PRE 76, 061302
//! (2007): φ_J near 0.60–0.62 at μ = 0.3, well below the frictionless value.

use jam::batch::{execute_plan, plan, BatchOptions, Outcome};
use jam::output::series::read_series;
use jam::output::transitions::read_transitions;
use jam::program::Overrides;
use std::path::PathBuf;

#[test]
fn compression_to_1_mpa_runs_records_overlap_and_unjams_at_phi_j() {
    let out = std::env::temp_dir().join(format!(
        "jam-batch-overlap-test-overlap-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let planned = plan(
        &[PathBuf::from("tests/batch/overlap_1mpa.jam")],
        &Overrides::default(),
    )
    .expect("plan");
    let opts = BatchOptions::new(&out);
    let mut phi_j = Vec::new();
    for (run, outcome) in execute_plan(&planned, &opts) {
        let Outcome::Done(report) = &outcome else {
            panic!("{outcome:?}");
        };
        let dir = out.join("overlap_1mpa").join(&run.run.id);
        let rows = read_series(dir.join("series.parquet")).unwrap();
        let compress: Vec<_> = rows.iter().filter(|r| r.stage == 0).collect();
        let last = compress.last().unwrap();
        assert!(last.p > 1e6, "compression stopped at p = {}", last.p);
        let overlap = compress
            .iter()
            .filter_map(|r| r.overlap_max)
            .fold(0.0, f64::max);
        // p d / kn = 1e-2: mean overlap near 1 % of r, the largest a few times that, far
        // below the 50 % runaway bound.
        assert!(
            overlap > 0.01 && overlap < 0.25,
            "{}: largest overlap {overlap}",
            run.run.id
        );
        // Above 5 % of r the compression warns, once, with the value.
        let warned: Vec<_> = report
            .warnings
            .iter()
            .filter(|w| w.starts_with("stage 1 (compress) reached an overlap of"))
            .collect();
        assert_eq!(warned.len(), usize::from(overlap > 0.05), "{warned:?}");
        let t = read_transitions(dir.join("transitions.parquet")).unwrap();
        let stress = t
            .iter()
            .find(|t| t.stage == 1 && t.detector == "stress")
            .expect("stress row of the decompression");
        let phi = stress.value.expect("the decompression unjams");
        eprintln!(
            "{}: phi at 1 MPa {:.4}, largest overlap {:.4} r, phi_J {phi:.4}",
            run.run.id, last.phi, overlap
        );
        phi_j.push(phi);
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        (0.635..=0.650).contains(&phi_j[0]),
        "frictionless phi_J = {}",
        phi_j[0]
    );
    assert!(
        phi_j[1] <= phi_j[0] - 0.015,
        "phi_J at mu = 0.3 ({}) not 0.015 below the frictionless {}",
        phi_j[1],
        phi_j[0]
    );
}
