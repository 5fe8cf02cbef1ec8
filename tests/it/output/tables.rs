//! Output tables written, then read back with the parquet crate's own reader: every column
//! under its contract name, values bit for bit, units in field metadata, nulls only where the
//! row had `None`, bounded row groups flushed during the run, provenance, atomic files, and the
//! summary's Table 3 layout.

use arrow_array::{
    Array, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use jam::criteria::detect::{Direction, Transition};
use jam::criteria::series::{Percolation, SeriesRow};
use jam::output::layout::RunFolder;
use jam::output::manifest::{Manifest, RunStatus};
use jam::output::sample::write_sample;
use jam::output::series::{read_series, SeriesWriter};
use jam::output::summary::{collect_runs, Focus, RunTransitions, Summary};
use jam::output::transitions::{read_transitions, write_transitions};
use jam::output::{Provenance, JAM_VERSION};
use jam::program::StageKind;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::Compression;
use parquet::file::reader::FileReader;
use parquet::file::serialized_reader::SerializedFileReader;
use std::fs::{self, File};
use std::path::{Path, PathBuf};

const KS: [f64; 3] = [1.0, 1.5, 2.2];

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-output-tables-output-{name}-{}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// A synthetic row whose every value depends on `i`, with the optional columns null on a
/// pattern, so that a shifted or mixed-up column cannot read back equal.
fn synthetic(i: u64) -> SeriesRow {
    let x = i as f64;
    let opt = |m: u64, v: f64| (!i.is_multiple_of(m)).then_some(v);
    SeriesRow {
        step: 1000 * i,
        time: 1e-7 * x,
        stage: (i / 1500) as u32,
        stage_kind: ["compress", "relax", "decompress"][(i / 1500) as usize % 3].to_string(),
        phi: 0.55 + 1e-5 * x,
        p: 10.0 * x + 0.1,
        q: -0.5 * x,
        sigma_xx: 1.0 + x,
        sigma_yy: 2.0 + x,
        sigma_zz: 3.0 + x,
        sigma_xy: 4.0 + x,
        sigma_yz: 5.0 + x,
        sigma_xz: 6.0 + x,
        q_target: opt(2, 7.0 + x),
        p_target: opt(3, 8.0 + x),
        eps_v: 1e-6 * x,
        eps_a: 2e-6 * x,
        eps_q: 3e-6 * x,
        gamma: 4e-6 * x,
        eps_v_stage: 5e-6 * x,
        eps_a_stage: 6e-6 * x,
        eps_q_stage: 7e-6 * x,
        gamma_stage: 8e-6 * x,
        cycle: opt(5, 0.01 * x),
        coord_cr: 4.0 + 1e-4 * x,
        coord_star: 4.5 + 1e-4 * x,
        coord_mech: opt(7, 4.2 + 1e-4 * x),
        coord_mech_thornton: opt(7, 4.3 + 1e-4 * x),
        sliding_fraction: (x % 100.0) / 100.0,
        coord_iso: 12.0 / (3.0 - (x % 100.0) / 100.0),
        n_rattlers: i % 97,
        nonrattler_fraction: 1.0 - (i % 97) as f64 / 1000.0,
        e_kin: 1e-9 * x,
        e_pot: 1e-6 * x + 1e-12,
        energy_ratio: opt(11, 1e-3 * x),
        percolation: KS
            .iter()
            .enumerate()
            .map(|(n, &k)| Percolation {
                k,
                index: [
                    (x * 1e-4 + n as f64 * 0.1).min(1.0),
                    (x * 2e-4).min(1.0),
                    (x * 3e-4).min(1.0),
                ],
                wraps: [i.is_multiple_of(2), i % 3 == n as u64, i > 3000],
            })
            .collect(),
        w2_micro: opt(13, 1e-12 * x),
        w2_micro_norm: opt(13, (x % 7.0) / 7.0 - 0.5),
        w2_macro: opt(17, 2e-12 * x),
        w2_macro_norm: opt(17, (x % 5.0) / 5.0 - 0.5),
        inertial_number: opt(19, 1e-5 * x),
        unbalanced_force: opt(23, 1e-2 + 1e-6 * x),
        order_q6: opt(29, 0.02 + 1e-7 * x),
        overlap_max: opt(31, 0.01 + 1e-8 * x),
    }
}

/// The spec's column names (criteria.md, "Quantities"), percolation expanded for k = 1, 1.5, 2.2.
fn expected_columns() -> Vec<String> {
    let mut c: Vec<String> = [
        "step",
        "time",
        "stage",
        "stage_kind",
        "phi",
        "p",
        "q",
        "sigma_xx",
        "sigma_yy",
        "sigma_zz",
        "sigma_xy",
        "sigma_yz",
        "sigma_xz",
        "q_target",
        "p_target",
        "eps_v",
        "eps_a",
        "eps_q",
        "gamma",
        "eps_v_stage",
        "eps_a_stage",
        "eps_q_stage",
        "gamma_stage",
        "cycle",
        "coord_cr",
        "coord_star",
        "coord_mech",
        "coord_mech_thornton",
        "sliding_fraction",
        "coord_iso",
        "n_rattlers",
        "nonrattler_fraction",
        "e_kin",
        "e_pot",
        "energy_ratio",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for k in ["1", "1p5", "2p2"] {
        for a in ["x", "y", "z"] {
            c.push(format!("perc_k{k}_{a}"));
        }
        for a in ["x", "y", "z"] {
            c.push(format!("perc_k{k}_wrap_{a}"));
        }
    }
    c.extend(
        [
            "w2_micro",
            "w2_micro_norm",
            "w2_macro",
            "w2_macro_norm",
            "inertial_number",
            "unbalanced_force",
            "order_q6",
            "overlap_max",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    c
}

fn read_all(path: &Path) -> (Vec<RecordBatch>, arrow_schema::SchemaRef) {
    let b = ParquetRecordBatchReaderBuilder::try_new(File::open(path).unwrap()).unwrap();
    let schema = b.schema().clone();
    let batches = b.build().unwrap().map(|b| b.unwrap()).collect();
    (batches, schema)
}

fn f64s(batches: &[RecordBatch], name: &str) -> Vec<Option<f64>> {
    batches
        .iter()
        .flat_map(|b| {
            let a = b
                .column_by_name(name)
                .unwrap_or_else(|| panic!("column {name}"))
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap_or_else(|| panic!("{name} is f64"))
                .clone();
            (0..a.len())
                .map(move |i| (!a.is_null(i)).then(|| a.value(i)))
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn series_round_trips_every_column_with_units_nulls_and_provenance() {
    let dir = scratch("series");
    let path = dir.join("series.parquet");
    let prov = Provenance::new("hash-0123", "g1-seed1");
    let rows: Vec<SeriesRow> = (0..5000).map(synthetic).collect();
    let mut w = SeriesWriter::with_row_group_rows(&path, &KS, &prov, 1024).unwrap();
    let mut temp_sizes = Vec::new();
    for r in &rows {
        w.push(r).unwrap();
        assert!(w.buffered_rows() < 1024, "memory bounded by one row group");
        if w.rows().is_multiple_of(1024) {
            // The row group is on disk under the temporary name, not at the destination.
            let tmp: Vec<_> = fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .collect();
            assert_eq!(tmp.len(), 1);
            assert!(!path.exists());
            temp_sizes.push(fs::metadata(&tmp[0]).unwrap().len());
        }
    }
    assert!(
        temp_sizes.windows(2).all(|w| w[1] > w[0]),
        "row groups are flushed during the run: {temp_sizes:?}"
    );
    w.finish().unwrap();
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "no temporary left");

    let (batches, schema) = read_all(&path);
    let names: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
    let mut expected = expected_columns();
    expected.push("run_id".into()); // the run's identity, after the physics
    assert_eq!(names, expected);
    let n: usize = batches.iter().map(|b| b.num_rows()).sum();
    assert_eq!(n, 5000);

    // Units.
    let unit = |name: &str| {
        schema
            .field_with_name(name)
            .unwrap()
            .metadata()
            .get("unit")
            .cloned()
    };
    for (name, u) in [
        ("time", "s"),
        ("p", "Pa"),
        ("sigma_xz", "Pa"),
        ("q_target", "Pa"),
        ("e_kin", "J"),
        ("e_pot", "J"),
        ("w2_micro", "J"),
        ("w2_macro", "J"),
        ("phi", "1"),
        ("coord_mech", "1"),
        ("perc_k1p5_y", "1"),
        ("w2_micro_norm", "1"),
    ] {
        assert_eq!(unit(name).as_deref(), Some(u), "{name}");
    }
    for f in schema.fields() {
        let numeric = !matches!(
            f.data_type(),
            arrow_schema::DataType::Utf8 | arrow_schema::DataType::Boolean
        );
        assert_eq!(f.metadata().contains_key("unit"), numeric, "{}", f.name());
    }

    // Values, bit for bit, and nulls exactly where the row had None.
    let check = |name: &str, get: &dyn Fn(&SeriesRow) -> Option<f64>| {
        let got = f64s(&batches, name);
        for (i, (g, r)) in got.iter().zip(&rows).enumerate() {
            assert_eq!(
                g.map(f64::to_bits),
                get(r).map(f64::to_bits),
                "{name} row {i}"
            );
        }
        let field = schema.field_with_name(name).unwrap();
        assert_eq!(
            field.is_nullable(),
            rows.iter().any(|r| get(r).is_none()),
            "{name} nullability"
        );
    };
    check("time", &|r| Some(r.time));
    check("phi", &|r| Some(r.phi));
    check("p", &|r| Some(r.p));
    check("q", &|r| Some(r.q));
    check("sigma_xx", &|r| Some(r.sigma_xx));
    check("sigma_yy", &|r| Some(r.sigma_yy));
    check("sigma_zz", &|r| Some(r.sigma_zz));
    check("sigma_xy", &|r| Some(r.sigma_xy));
    check("sigma_yz", &|r| Some(r.sigma_yz));
    check("sigma_xz", &|r| Some(r.sigma_xz));
    check("q_target", &|r| r.q_target);
    check("p_target", &|r| r.p_target);
    check("eps_v", &|r| Some(r.eps_v));
    check("eps_a", &|r| Some(r.eps_a));
    check("eps_q", &|r| Some(r.eps_q));
    check("gamma", &|r| Some(r.gamma));
    check("eps_v_stage", &|r| Some(r.eps_v_stage));
    check("eps_a_stage", &|r| Some(r.eps_a_stage));
    check("eps_q_stage", &|r| Some(r.eps_q_stage));
    check("gamma_stage", &|r| Some(r.gamma_stage));
    check("cycle", &|r| r.cycle);
    check("coord_cr", &|r| Some(r.coord_cr));
    check("coord_star", &|r| Some(r.coord_star));
    check("coord_mech", &|r| r.coord_mech);
    check("coord_mech_thornton", &|r| r.coord_mech_thornton);
    check("sliding_fraction", &|r| Some(r.sliding_fraction));
    check("coord_iso", &|r| Some(r.coord_iso));
    check("nonrattler_fraction", &|r| Some(r.nonrattler_fraction));
    check("e_kin", &|r| Some(r.e_kin));
    check("e_pot", &|r| Some(r.e_pot));
    check("energy_ratio", &|r| r.energy_ratio);
    check("w2_micro", &|r| r.w2_micro);
    check("w2_micro_norm", &|r| r.w2_micro_norm);
    check("w2_macro", &|r| r.w2_macro);
    check("w2_macro_norm", &|r| r.w2_macro_norm);
    check("inertial_number", &|r| r.inertial_number);
    check("unbalanced_force", &|r| r.unbalanced_force);
    check("order_q6", &|r| r.order_q6);
    check("overlap_max", &|r| r.overlap_max);
    for (n, k) in ["1", "1p5", "2p2"].iter().enumerate() {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            check(&format!("perc_k{k}_{axis}"), &|r| {
                Some(r.percolation[n].index[a])
            });
            let name = format!("perc_k{k}_wrap_{axis}");
            let got: Vec<bool> = batches
                .iter()
                .flat_map(|b| {
                    let c = b.column_by_name(&name).unwrap();
                    let c = c.as_any().downcast_ref::<BooleanArray>().unwrap();
                    assert_eq!(c.null_count(), 0);
                    (0..c.len()).map(|i| c.value(i)).collect::<Vec<_>>()
                })
                .collect();
            let want: Vec<bool> = rows.iter().map(|r| r.percolation[n].wraps[a]).collect();
            assert_eq!(got, want, "{name}");
        }
    }
    let ints = |name: &str| -> Vec<u64> {
        batches
            .iter()
            .flat_map(|b| {
                let c = b.column_by_name(name).unwrap();
                match c.as_any().downcast_ref::<UInt64Array>() {
                    Some(a) => a.values().to_vec(),
                    None => c
                        .as_any()
                        .downcast_ref::<UInt32Array>()
                        .unwrap()
                        .values()
                        .iter()
                        .map(|&v| v as u64)
                        .collect(),
                }
            })
            .collect()
    };
    assert_eq!(
        ints("step"),
        rows.iter().map(|r| r.step).collect::<Vec<_>>()
    );
    assert_eq!(
        ints("stage"),
        rows.iter().map(|r| r.stage as u64).collect::<Vec<_>>()
    );
    assert_eq!(
        ints("n_rattlers"),
        rows.iter().map(|r| r.n_rattlers).collect::<Vec<_>>()
    );
    let kinds: Vec<String> = batches
        .iter()
        .flat_map(|b| {
            let c = b.column_by_name("stage_kind").unwrap();
            let c = c.as_any().downcast_ref::<StringArray>().unwrap();
            (0..c.len())
                .map(|i| c.value(i).to_string())
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(
        kinds,
        rows.iter()
            .map(|r| r.stage_kind.clone())
            .collect::<Vec<_>>()
    );

    // And back into rows through the library's own reader: equal, field by field.
    assert_eq!(read_series(&path).unwrap(), rows);

    // File layout: ⌈5000/1024⌉ = 5 row groups, zstd, provenance.
    let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
    let meta = reader.metadata();
    assert_eq!(meta.num_row_groups(), 5);
    assert!(meta.row_groups().iter().all(|g| g.num_rows() <= 1024));
    for g in meta.row_groups() {
        for c in g.columns() {
            assert!(matches!(c.compression(), Compression::ZSTD(_)));
        }
    }
    let kv: Vec<(String, Option<String>)> = meta
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|kv| (kv.key.clone(), kv.value.clone()))
        .collect();
    for (k, v) in [
        ("jam.version", JAM_VERSION),
        ("jam.input_hash", "hash-0123"),
        ("jam.run_id", "g1-seed1"),
    ] {
        assert!(
            kv.contains(&(k.to_string(), Some(v.to_string()))),
            "{k}: {kv:?}"
        );
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_series_writer_dropped_before_finish_leaves_no_file() {
    let dir = scratch("drop");
    let path = dir.join("series.parquet");
    {
        let mut w =
            SeriesWriter::with_row_group_rows(&path, &KS, &Provenance::new("h", "r"), 100).unwrap();
        for i in 0..350 {
            w.push(&synthetic(i)).unwrap();
        }
        // Three row groups are on disk under the temporary name: the run "fails" here.
    }
    assert!(!path.exists());
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 0, "temporary removed");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_row_with_other_percolation_k_is_refused_with_a_message() {
    let dir = scratch("k");
    let mut w = SeriesWriter::create(
        dir.join("s.parquet"),
        &[1.0, 2.0],
        &Provenance::new("h", "r"),
    )
    .unwrap();
    let e = w.push(&synthetic(3)).unwrap_err();
    assert!(e.message().contains("percolation k"), "{e}");
    drop(w);
    fs::remove_dir_all(&dir).unwrap();
}

fn transition(stage: u32, kind: StageKind, id: &str, value: Option<f64>) -> Transition {
    Transition {
        stage,
        stage_kind: kind,
        detector: id.to_string(),
        fired: value.is_some(),
        ambiguous: id == "w2_micro" && value.is_some(),
        direction: if stage == 0 {
            Direction::Jamming
        } else {
            Direction::Unjamming
        },
        coordinate: kind.coordinate().to_string(),
        value,
        step: value.map(|v| (v * 1e4) as u64),
        time: value.map(|v| v * 1e-3),
    }
}

#[test]
fn transitions_round_trip() {
    let dir = scratch("transitions");
    let ts = vec![
        transition(0, StageKind::Compress, "stress", Some(0.6531)),
        transition(0, StageKind::Compress, "coord_cr_6", None),
        transition(1, StageKind::Decompress, "w2_micro", Some(0.6213)),
        transition(1, StageKind::Decompress, "energy_ratio", Some(0.6223)),
    ];
    let path = dir.join("transitions.parquet");
    write_transitions(
        &path,
        &ts,
        &Provenance::new("h", "friction=0.25,q_cyc=10kPa"),
    )
    .unwrap();
    assert_eq!(read_transitions(&path).unwrap(), ts);
    let e = read_series(&path).unwrap_err();
    assert!(e.message().contains("not a jam series"), "{e}");
    let (_, schema) = read_all(&path);
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(
        names,
        [
            "stage",
            "stage_kind",
            "detector",
            "fired",
            "ambiguous",
            "direction",
            "coordinate",
            "value",
            "step",
            "time",
            "run_id",
            "friction",
            "q_cyc"
        ]
    );
    // The swept values, in SI, on every row: the runs of a sweep read as one table.
    let (batches, _) = read_all(&path);
    let number = |name: &str| {
        let c = batches[0].column_by_name(name).unwrap();
        let c = c.as_any().downcast_ref::<Float64Array>().unwrap();
        (0..c.len()).map(|i| c.value(i)).collect::<Vec<f64>>()
    };
    assert_eq!(number("friction"), vec![0.25; ts.len()]);
    assert_eq!(number("q_cyc"), vec![1e4; ts.len()]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sample_table_has_ids_radii_and_masses_in_si() {
    let dir = scratch("sample");
    let path = dir.join("sample.parquet");
    let radii: Vec<f64> = (0..300).map(|i| 1e-4 * (1.0 + 0.001 * i as f64)).collect();
    let masses: Vec<f64> = radii
        .iter()
        .map(|r| 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .collect();
    write_sample(&path, &radii, &masses, &Provenance::new("h", "r")).unwrap();
    let (batches, schema) = read_all(&path);
    assert_eq!(
        schema.field_with_name("radius").unwrap().metadata()["unit"],
        "m"
    );
    assert_eq!(
        schema.field_with_name("mass").unwrap().metadata()["unit"],
        "kg"
    );
    assert_eq!(
        f64s(&batches, "radius"),
        radii.iter().map(|&r| Some(r)).collect::<Vec<_>>()
    );
    assert_eq!(
        f64s(&batches, "mass"),
        masses.iter().map(|&m| Some(m)).collect::<Vec<_>>()
    );
    let ids = batches[0].column_by_name("id").unwrap();
    let ids = ids.as_any().downcast_ref::<UInt32Array>().unwrap();
    assert_eq!(ids.values().to_vec(), (0..300).collect::<Vec<u32>>());
    let e = write_sample(
        dir.join("bad.parquet"),
        &radii,
        &masses[..10],
        &Provenance::new("h", "r"),
    )
    .unwrap_err();
    assert!(e.message().contains("300 radii but 10 masses"), "{e}");
    assert!(!dir.join("bad.parquet").exists());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn summary_has_the_table_3_layout_in_csv_parquet_and_text() {
    let dir = scratch("summary");
    let runs = vec![
        RunTransitions {
            run_id: "g1-seed1".into(),
            transitions: vec![
                transition(0, StageKind::Compress, "stress", Some(0.6531)),
                transition(0, StageKind::Compress, "coord_cr_6", Some(0.6531)),
                transition(0, StageKind::Compress, "w2_micro", None),
                transition(1, StageKind::Decompress, "stress", Some(0.6213)),
                transition(1, StageKind::Decompress, "coord_cr_6", None),
                transition(1, StageKind::Decompress, "w2_micro", Some(0.6213)),
            ],
        },
        RunTransitions {
            run_id: "g3,seed2".into(),
            transitions: vec![
                transition(0, StageKind::Triaxial, "stress", Some(5.783)),
                transition(0, StageKind::Triaxial, "coord_cr_6", None),
                transition(0, StageKind::Triaxial, "w2_micro", Some(5.783)),
                transition(0, StageKind::Triaxial, "q_peak", Some(5.9)),
            ],
        },
    ];
    let s = Summary::from_runs(&runs);
    assert_eq!(
        s.to_csv(),
        "run_id,stage,stage_kind,direction,coordinate,stress,coord_cr_6,w2_micro,q_peak\n\
         g1-seed1,0,compress,jamming,phi,0.6531,0.6531,,\n\
         g1-seed1,1,decompress,unjamming,phi,0.6213,,0.6213,\n\
         \"g3,seed2\",0,triaxial,jamming,eps_a_stage,5.783,,5.783,5.9\n"
    );
    let text = s.render(Some(&["stress", "w2_micro"]));
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5, "{text}");
    assert!(
        lines[0].starts_with("run") && lines[0].ends_with("w2_micro"),
        "{text}"
    );
    assert!(
        lines[3].ends_with("0.6213   0.6213*"),
        "ambiguous marked: {text}"
    );
    assert!(lines[2].ends_with("0.6531         –"), "{text}");

    s.write(&dir, &Provenance::new("h", "g")).unwrap();
    assert_eq!(
        fs::read_to_string(dir.join("summary.csv")).unwrap(),
        s.to_csv()
    );
    let (wide, schema) = read_all(&dir.join("summary.parquet"));
    // Provenance is in the Arrow schema's metadata too, where Arrow readers look for it.
    assert_eq!(
        schema.metadata().get("jam.input_hash").map(String::as_str),
        Some("h")
    );
    assert!(schema.metadata().contains_key("jam.version"));
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(
        names,
        [
            "run_id",
            "stage",
            "stage_kind",
            "direction",
            "coordinate",
            "stress",
            "coord_cr_6",
            "w2_micro",
            "q_peak"
        ]
    );
    assert_eq!(f64s(&wide, "coord_cr_6"), vec![Some(0.6531), None, None]);
    assert_eq!(f64s(&wide, "q_peak"), vec![None, None, Some(5.9)]);
    let (long, _) = read_all(&dir.join("summary_long.parquet"));
    assert_eq!(long.iter().map(|b| b.num_rows()).sum::<usize>(), 10);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn manifest_is_written_atomically_and_reads_back() {
    let dir = scratch("manifest");
    let params: toml::Value = toml::from_str("[sample]\nparticles = 2000\nphi0 = 0.5\n").unwrap();
    let m = Manifest::new("g1-seed1", "g1", 1, "hash", params, RunStatus::Completed);
    m.write(dir.join("run.toml")).unwrap();
    let back = Manifest::read(dir.join("run.toml")).unwrap();
    assert_eq!(back, m);
    assert_eq!(back.jam_version, env!("CARGO_PKG_VERSION"));
    assert_eq!(
        back.parameters["sample"]["particles"].as_integer(),
        Some(2000)
    );
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn experiment_summary_is_assembled_from_run_folders_and_focused_for_table_3() {
    let root = scratch("collect");
    let prov = Provenance::new("h", "r");
    let g2 = |id: &str, phi_j: f64| {
        let f = RunFolder::create(&root, "g2", id).unwrap();
        let ts = vec![
            transition(0, StageKind::Compress, "stress", Some(0.66)),
            transition(1, StageKind::Decompress, "stress", Some(0.64)),
            transition(2, StageKind::Compress, "stress", Some(0.65)),
            transition(3, StageKind::Decompress, "stress", Some(phi_j)),
        ];
        write_transitions(f.transitions(), &ts, &prov).unwrap();
    };
    g2("seed2", 0.6215);
    g2("seed1", 0.6213);
    fs::create_dir_all(root.join("g2/unfinished")).unwrap();
    let runs = collect_runs(root.join("g2")).unwrap();
    let ids: Vec<&str> = runs.iter().map(|r| r.run_id.as_str()).collect();
    assert_eq!(ids, ["seed1", "seed2"]);
    let s = Summary::from_runs(&runs).focused(Focus::LastDecompression);
    assert_eq!(s.rows.len(), 2);
    assert!(s.rows.iter().all(|r| r.stage == 3));
    assert_eq!(s.rows[0].values, vec![Some(0.6213)]);
    assert_eq!(s.rows[1].values, vec![Some(0.6215)]);
    assert!(Summary::from_runs(&runs)
        .focused(Focus::Triaxial)
        .rows
        .is_empty());
    fs::remove_dir_all(&root).unwrap();
}

#[test]
fn the_same_rows_give_the_same_file_byte_for_byte() {
    let dir = scratch("bytes");
    let prov = Provenance::new("h", "r");
    for name in ["a.parquet", "b.parquet"] {
        let mut w = SeriesWriter::with_row_group_rows(dir.join(name), &KS, &prov, 500).unwrap();
        for i in 0..1200 {
            w.push(&synthetic(i)).unwrap();
        }
        w.finish().unwrap();
    }
    assert_eq!(
        fs::read(dir.join("a.parquet")).unwrap(),
        fs::read(dir.join("b.parquet")).unwrap()
    );
    fs::remove_dir_all(&dir).unwrap();
}
