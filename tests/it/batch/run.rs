//! `jam run` end to end on a small frictionless packing: the engine, the criteria, the detectors
//! and the files together, checked against the physics of frictionless jamming.

use jam::batch::{execute_plan, plan, BatchOptions, Outcome};
use jam::criteria::detect::Transition;
use jam::output::manifest::{Manifest, RunStatus};
use jam::output::series::{read_series, series_column_names};
use jam::output::transitions::read_transitions;
use jam::program::Overrides;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};

/// Columns the spec allows to be null (criteria.md): servo targets outside servo stages,
/// `cycle` outside cyclic stages, Z_m with an empty denominator, the energy ratio with no
/// elastic energy, W2 at the first record of a stage, I below p_tol, the unbalanced force and
/// Q6 with no contacts.
const NULLABLE: &[&str] = &[
    "q_target",
    "p_target",
    "cycle",
    "coord_mech",
    "coord_mech_thornton",
    "energy_ratio",
    "w2_micro",
    "w2_micro_norm",
    "w2_macro",
    "w2_macro_norm",
    "inertial_number",
    "unbalanced_force",
    "order_q6",
    "overlap_max",
];

fn results_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jam-batch-run-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn fired<'a>(t: &'a [Transition], stage: u32, id: &str) -> &'a Transition {
    t.iter()
        .find(|t| t.stage == stage && t.detector == id)
        .unwrap_or_else(|| panic!("no {id} row for stage {stage}"))
}

fn run_once(out: &Path) -> Vec<Outcome> {
    let file = PathBuf::from("tests/batch/frictionless.jam");
    let planned = plan(&[file], &Overrides::default()).expect("plan");
    assert_eq!(planned.len(), 1);
    let opts = BatchOptions::new(out);
    execute_plan(&planned, &opts)
        .into_iter()
        .map(|(_, o)| o)
        .collect()
}

#[test]
fn frictionless_unjamming_point_and_files() {
    let out = results_dir("frictionless");
    let outcomes = run_once(&out);
    match &outcomes[0] {
        Outcome::Done(rep) => assert!(rep.records > 100, "{} records", rep.records),
        other => panic!("run did not complete: {other:?}"),
    }
    let dir = out.join("frictionless").join("base");

    // run.toml: completed, with provenance.
    let m = Manifest::read(dir.join("run.toml")).expect("run.toml");
    assert_eq!(m.status, RunStatus::Completed);
    assert_eq!(m.seed, 7);
    assert!(!m.input_hash.is_empty());

    // series.parquet: every spec column, nulls only where the spec allows them.
    let ks = [1.0, 1.5, 2.2];
    let file = std::fs::File::open(dir.join("series.parquet")).unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let mut n_rows = 0;
    for batch in reader {
        let b = batch.unwrap();
        n_rows += b.num_rows();
        for name in series_column_names(&ks) {
            let col = b
                .column_by_name(&name)
                .unwrap_or_else(|| panic!("column {name} missing"));
            if !NULLABLE.contains(&name.as_str()) {
                assert_eq!(col.null_count(), 0, "column {name} has nulls");
            }
        }
    }
    let rows = read_series(dir.join("series.parquet")).unwrap();
    assert_eq!(rows.len(), n_rows);
    // Stages in order: compress (0), relax (1), decompress (2).
    assert_eq!(rows.first().unwrap().stage, 0);
    assert_eq!(rows.last().unwrap().stage, 2);
    assert!(rows.iter().all(|r| r.phi.is_finite() && r.p.is_finite()));
    // The relax stage holds the cell: phi is constant to round-off within it.
    let relax: Vec<f64> = rows
        .iter()
        .filter(|r| r.stage == 1)
        .map(|r| r.phi)
        .collect();
    assert!(relax.len() >= 2);
    assert!(relax.iter().all(|p| (p - relax[0]).abs() < 1e-12));
    // A jammed frictionless packing after relaxation is mechanically stable: no sliding
    // contacts exist (μ = 0 counts every contact as sliding, so f_s = 1 and Z_iso = 6).
    assert!(rows.iter().all(|r| r.coord_iso == 6.0));

    // transitions.parquet: the decompression's unjamming point.
    let t = read_transitions(dir.join("transitions.parquet")).unwrap();
    let stress = fired(&t, 2, "stress");
    assert!(
        stress.fired,
        "the stress reference did not fire on decompression"
    );
    let phi_j = stress.value.unwrap();
    // Frictionless 1 : 1.4 bidisperse spheres unjam at phi_J ≈ 0.64–0.648 (O'Hern et al.
    // 2003, PRE 68, 011306: 0.639 for fast quenches of monodisperse, 0.648 bidisperse in the
    // large-N limit); 400 spheres spread it by about ±0.005.
    assert!(
        (0.635..=0.655).contains(&phi_j),
        "frictionless unjamming at phi = {phi_j}"
    );
    // Isostaticity (paper §2.1, Table 3 GI): C* = 6 marks the same point for frictionless
    // spheres; rattlers put C^r = 6 slightly above it.
    let c_star = fired(&t, 2, "coord_star_6").value.unwrap();
    assert!(
        (c_star - phi_j).abs() < 0.004,
        "C* = 6 at {c_star}, stress at {phi_j}"
    );
    let c_r = fired(&t, 2, "coord_cr_6").value.unwrap();
    assert!(
        c_r >= phi_j - 1e-9 && c_r - phi_j < 0.006,
        "C^r = 6 at {c_r}"
    );
    // Unloading a jammed elastic packing is stable: the micro second-order work of the
    // decompression increments is positive while the packing carries stress (paper §3).
    let jammed: Vec<f64> = rows
        .iter()
        .filter(|r| r.stage == 2 && r.p > 1e5)
        .filter_map(|r| r.w2_micro_norm)
        .collect();
    assert!(
        jammed.len() >= 5,
        "{} jammed decompression records",
        jammed.len()
    );
    assert!(
        jammed.iter().all(|w| *w > 0.0),
        "W2 micro on unloading: {jammed:?}"
    );
    // The experiment summary exists.
    let summary = jam::batch::summarise(&out, "frictionless", None).unwrap();
    assert!(summary.contains("decompress"));
    assert!(out.join("frictionless").join("summary.csv").exists());

    // A second `jam run` of the same input does not redo the run.
    let again = run_once(&out);
    assert!(matches!(again[0], Outcome::Cached), "{:?}", again[0]);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_step_count_stops_a_stage_exactly_beside_an_energy_condition() {
    let out = results_dir("steps");
    let planned = plan(
        &[PathBuf::from("tests/batch/steps_stop.jam")],
        &Overrides::default(),
    )
    .unwrap();
    let opts = BatchOptions::new(&out);
    let r = execute_plan(&planned, &opts);
    assert!(matches!(r[0].1, Outcome::Done(_)), "{:?}", r[0].1);
    let rows = read_series(out.join("steps_stop/base/series.parquet")).unwrap();
    let (first, last) = (rows.first().unwrap().step, rows.last().unwrap().step);
    assert_eq!(last - first, 1001);
    let _ = std::fs::remove_dir_all(&out);
}
