//! A whole run's outputs from synthetic records: the series streamed to `series.parquet`, the
//! detectors run on it, `transitions.parquet`, `sample.parquet`, `run.toml` and the experiment
//! summary, then read back: the known jamming and unjamming points arrive in the summary CSV.

use jam::criteria::detect::{detect_run, split_stages, DetectConfig};
use jam::criteria::series::{Percolation, SeriesRow};
use jam::output::layout::RunFolder;
use jam::output::manifest::{Manifest, RunStatus};
use jam::output::sample::write_sample;
use jam::output::series::{read_series, SeriesWriter};
use jam::output::summary::{collect_runs, Summary, TABLE3_DETECTORS};
use jam::output::transitions::{read_transitions, write_transitions};
use jam::output::Provenance;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::fs::{self, File};

use crate::common;
use common::quiet_row;

/// A frictionless compression → decompression with the stress law `p = K (φ − φ_j)` on both
/// branches (φ_j = 0.6531 up, 0.6213 down) and C^r reaching 6 exactly at φ_j on the way up.
fn rows(k: &[f64]) -> Vec<SeriesRow> {
    let mut out = Vec::new();
    let mut step = 0;
    let mut push = |stage: u32, kind: &str, phi: f64, phi_j: f64| {
        let p = (1e3 + 1e6 * (phi - phi_j)).max(0.0);
        step += 200;
        out.push(SeriesRow {
            p,
            sigma_xx: p,
            sigma_yy: p,
            sigma_zz: p,
            coord_cr: 6.0 + 40.0 * (phi - phi_j),
            coord_star: 6.0,
            coord_mech: Some(6.0),
            coord_mech_thornton: Some(6.0),
            sliding_fraction: 1.0,
            coord_iso: 6.0,
            n_rattlers: 3,
            nonrattler_fraction: 0.97,
            e_kin: 1e-9,
            e_pot: 1e-3 * p,
            energy_ratio: (p > 0.0).then(|| 1e-9 / (1e-3 * p)),
            percolation: k
                .iter()
                .map(|&k| Percolation {
                    k,
                    index: [0.5; 3],
                    wraps: [false; 3],
                })
                .collect(),
            unbalanced_force: Some(1e-3),
            order_q6: Some(0.02),
            overlap_max: Some(0.01),
            ..quiet_row(stage, kind, step, step as f64 * 1e-8, phi)
        });
    };
    for i in 0..=200 {
        push(0, "compress", 0.60 + 0.0005 * i as f64, 0.6531);
    }
    for i in 0..=200 {
        push(1, "decompress", 0.70 - 0.0005 * i as f64, 0.6213);
    }
    out
}

#[test]
fn a_run_writes_its_tables_and_the_summary_reports_the_known_transitions() {
    let root =
        std::env::temp_dir().join(format!("jam-output-run-output-run-{}", std::process::id()));
    let _ = fs::remove_dir_all(&root);
    let cfg = DetectConfig::default();
    let prov = Provenance::new("input-hash", "g1-seed1");
    let folder = RunFolder::create(&root, "g1", "g1-seed1").unwrap();

    let rows = rows(&cfg.percolation_k);
    let mut series = SeriesWriter::create(folder.series(), &cfg.percolation_k, &prov).unwrap();
    for r in &rows {
        series.push(r).unwrap();
    }
    series.finish().unwrap();
    let transitions = detect_run(&split_stages(&rows).unwrap(), &cfg);
    write_transitions(folder.transitions(), &transitions, &prov).unwrap();
    write_sample(folder.sample(), &[1e-4, 1.2e-4], &[1e-8, 1.7e-8], &prov).unwrap();
    let params: toml::Value = toml::from_str("[detect]\npersist = 3\n").unwrap();
    Manifest::new(
        "g1-seed1",
        "g1",
        1,
        "input-hash",
        params,
        RunStatus::Completed,
    )
    .write(folder.manifest())
    .unwrap();

    // Every file is there, and the series has one row per record.
    let names: Vec<String> = {
        let mut n: Vec<String> = fs::read_dir(&folder.dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    assert_eq!(
        names,
        [
            "run.toml",
            "sample.parquet",
            "series.parquet",
            "transitions.parquet"
        ]
    );
    let reader = ParquetRecordBatchReaderBuilder::try_new(File::open(folder.series()).unwrap())
        .unwrap()
        .build()
        .unwrap();
    let n: usize = reader.map(|b| b.unwrap().num_rows()).sum();
    assert_eq!(n, rows.len());
    assert_eq!(read_transitions(folder.transitions()).unwrap(), transitions);
    // The detectors re-run on the series read back from disk say the same.
    let back = read_series(folder.series()).unwrap();
    assert_eq!(detect_run(&split_stages(&back).unwrap(), &cfg), transitions);

    let summary = Summary::from_runs(&collect_runs(root.join("g1")).unwrap());
    summary
        .write(root.join("g1"), &Provenance::new("input-hash", "g1"))
        .unwrap();
    let csv = fs::read_to_string(root.join("g1/summary.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    let cell = |line: &str, col: &str| -> String {
        let at = header.iter().position(|h| *h == col).unwrap();
        line.split(',').nth(at).unwrap().to_string()
    };
    let up: f64 = cell(lines[1], "stress").parse().unwrap();
    let down: f64 = cell(lines[2], "stress").parse().unwrap();
    assert!((up - 0.6531).abs() < 1e-12, "{up}");
    assert!((down - 0.6213).abs() < 1e-12, "{down}");
    let cr: f64 = cell(lines[1], "coord_cr_6").parse().unwrap();
    assert!((cr - 0.6531).abs() < 1e-12, "{cr}");
    assert_eq!(
        cell(lines[2], "percolation_k1"),
        "",
        "not fired: an empty field"
    );
    assert_eq!(cell(lines[1], "direction"), "jamming");
    assert_eq!(cell(lines[2], "direction"), "unjamming");
    let text = summary.render(Some(&TABLE3_DETECTORS));
    assert!(text.contains("0.6531") && text.contains("0.6213"), "{text}");
    fs::remove_dir_all(&root).unwrap();
}
