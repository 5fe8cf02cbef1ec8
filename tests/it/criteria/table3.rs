//! `jam table`'s Table 3 on a hand-built results folder: transition tables written with known
//! values for four GI seeds, two GIV amplitudes and a GV run arrive in the regenerated table
//! as the means and sample standard deviations computed by hand, in the right group rows, with
//! the right stage (GI: the last decompression that starts jammed) and the paper's values
//! beside them; run by run, the differences from each group's reference.

use jam::criteria::detect::{Direction, Transition};
use jam::output::table3::{Group, Table3};
use jam::output::transitions::write_transitions;
use jam::output::Provenance;
use jam::program::StageKind;
use std::fs;
use std::path::Path;

fn t(stage: u32, kind: StageKind, dir: Direction, det: &str, v: Option<f64>) -> Transition {
    Transition {
        stage,
        stage_kind: kind,
        detector: det.into(),
        fired: v.is_some(),
        ambiguous: false,
        direction: dir,
        coordinate: kind.coordinate().into(),
        value: v,
        step: v.map(|_| 1000),
        time: v.map(|_| 0.5),
    }
}

fn write_run(root: &Path, exp: &str, id: &str, ts: &[Transition], manifest: bool) {
    let dir = root.join(exp).join(id);
    fs::create_dir_all(&dir).unwrap();
    write_transitions(
        dir.join("transitions.parquet"),
        ts,
        &Provenance::new("h", id),
    )
    .unwrap();
    if manifest {
        fs::write(dir.join("run.toml"), "status = \"completed\"\n").unwrap();
    }
}

/// A GI run: a jamming compression (stage 2, whose values must be ignored), an unjamming
/// decompression (stage 3, the row's stage) and a second decompression that starts unjammed
/// (stage 4, also ignored).
fn g1_run(stress: f64, cr: f64, w2: Option<f64>) -> Vec<Transition> {
    use Direction::*;
    use StageKind::*;
    vec![
        t(2, Compress, Jamming, "stress", Some(0.70)),
        t(2, Compress, Jamming, "coord_cr_6", Some(0.70)),
        t(3, Decompress, Unjamming, "stress", Some(stress)),
        // The C^r = 6 column compares C* (the text's criterion); C^r is shown run by run.
        t(3, Decompress, Unjamming, "coord_star_6", Some(cr)),
        t(3, Decompress, Unjamming, "coord_cr_6", Some(cr - 0.01)),
        // GI's W2 column reads the vanishing rule; a sign-rule value must not reach it.
        t(3, Decompress, Unjamming, "w2_micro_vanish", w2),
        t(3, Decompress, Unjamming, "w2_micro", Some(0.5)),
        t(3, Decompress, Unjamming, "percolation_k2p2", None),
        t(4, Decompress, Jamming, "stress", None),
        t(4, Decompress, Jamming, "coord_star_6", Some(0.1)),
    ]
}

#[test]
fn table3_means_spreads_groups_and_stages() {
    let root =
        std::env::temp_dir().join(format!("jam_criteria-table3_table3_{}", std::process::id()));
    let _ = fs::remove_dir_all(&root);
    let g1 = "g1_frictionless_isotropic";
    // Stress references 0.650, 0.652, 0.654, 0.656: mean 0.653, sample sd sqrt(6.667e-6).
    let stress = [0.650, 0.652, 0.654, 0.656];
    for (k, s) in stress.iter().enumerate() {
        let w2 = if k == 3 { None } else { Some(s + 0.001) };
        write_run(
            &root,
            g1,
            &format!("seed={}", k + 1),
            &g1_run(*s, s - 0.002, w2),
            true,
        );
    }
    // A run without run.toml (interrupted): left out.
    write_run(&root, g1, "seed=9", &g1_run(0.9, 0.9, Some(0.9)), false);

    use Direction::*;
    use StageKind::*;
    let g4 = "g4_cyclic_liquefaction";
    for (id, v) in [
        ("q_cyc=10kPa,seed=1", 2.5),
        ("q_cyc=10kPa,seed=2", 3.5),
        ("q_cyc=5kPa,seed=1", 7.0),
    ] {
        let ts = vec![
            t(4, Consolidate, Jamming, "stress", Some(0.63)),
            t(6, Cyclic, Unjamming, "stress", Some(v)),
            t(6, Cyclic, Unjamming, "coord_mech_iso", Some(v - 0.25)),
        ];
        write_run(&root, g4, id, &ts, true);
    }
    let g5 = "g5_static_liquefaction";
    let ts = vec![
        t(5, Triaxial, Unjamming, "stress", Some(1.9)),
        t(5, Triaxial, Unjamming, "q_max", Some(1.5)),
        t(5, Triaxial, Unjamming, "q_peak", Some(1.4)),
        t(5, Triaxial, Unjamming, "w2_micro", Some(0.05)),
        t(
            5,
            Triaxial,
            Unjamming,
            "percolation_k2p2_fragile",
            Some(0.4),
        ),
    ];
    write_run(&root, g5, "base", &ts, true);
    // A folder that is not a group is ignored.
    write_run(&root, "quickstart", "base", &g1_run(0.1, 0.1, None), true);

    let table = Table3::read(&root).unwrap();
    let groups: Vec<Group> = table.rows.iter().map(|r| r.group).collect();
    assert_eq!(groups, vec![Group::GI, Group::GIV1, Group::GIV2, Group::GV]);

    let gi = &table.rows[0];
    assert_eq!(gi.runs.len(), 4);
    let st = gi.cells[7].stats.unwrap();
    assert!((st.mean - 0.653).abs() < 1e-12, "{}", st.mean);
    let sd = ((0.003f64.powi(2) + 0.001f64.powi(2)) * 2.0 / 3.0).sqrt();
    assert!((st.spread - sd).abs() < 1e-12, "{} vs {sd}", st.spread);
    assert_eq!((st.min, st.max, st.fired), (0.650, 0.656, 4));
    let cr = gi.cells[0].stats.unwrap();
    assert!(
        (cr.mean - 0.651).abs() < 1e-12,
        "C* of stage 3, not 2 or 4: {}",
        cr.mean
    );
    let w2 = gi.cells[2].stats.unwrap();
    assert_eq!(w2.fired, 3);
    assert!((w2.mean - 0.653).abs() < 1e-12); // (0.651 + 0.653 + 0.655) / 3
    assert_eq!(gi.cells[2].detector, "w2_micro_vanish");
    assert!(gi.cells[3].stats.is_none());
    assert_eq!(gi.cells[7].paper, Some(0.6531));

    let giv1 = &table.rows[1];
    assert_eq!(giv1.runs.len(), 2);
    let s = giv1.cells[7].stats.unwrap();
    assert_eq!(s.mean, 3.0);
    assert!((s.spread - 0.5f64.sqrt()).abs() < 1e-12);
    assert_eq!(giv1.cells[1].stats.unwrap().mean, 2.75);
    assert_eq!(table.rows[2].cells[7].stats.unwrap().mean, 7.0);
    assert_eq!(table.rows[2].cells[7].paper, Some(7.135));

    // GV: the stress–strain column is the largest q; k = 2.2 only as fragile.
    let gv = &table.rows[3];
    assert_eq!(gv.cells[7].detector, "q_max");
    assert_eq!(gv.cells[7].stats.unwrap().mean, 1.5);
    assert!(gv.cells[3].stats.is_none());
    assert_eq!(gv.cells[3].fragile.unwrap().mean, 0.4);

    let md = table.to_markdown();
    assert!(md.contains("| GI (φ) | paper | 0.6531 |"), "{md}");
    assert!(md.contains("0.6530 ± 0.0026 (4/4)"), "{md}");
    assert!(md.contains("0.6530 ± 0.0020 (3/4)"), "{md}");
    assert!(md.contains("0.4000 ± 0.0000 (1/1, fragile)"), "{md}");
    // Run by run: GV's W2μ fires 1.45 % before its q peak.
    assert!(
        md.contains("| g5_static_liquefaction/base | GV | 1.5000 |"),
        "{md}"
    );
    assert!(md.contains("-1.4500"), "{md}");
    // ... and liquefies (stress reference) 0.4 % after it, in the extra "stress" column; its
    // first held decrease of q comes 0.1 % before the maximum.
    assert!(md.contains("| +0.4000 |"), "{md}");
    assert!(md.contains("| -0.1000 |"), "{md}");
    // C^r itself, run by run, beside the C* column: 0.01 below.
    assert!(md.contains("| C^r = 6 (C^r) |"), "{md}");
    assert!(md.contains("| -0.0120 |"), "{md}");
    // The sign rule of GI seed 1 (0.5) is shown run by run in the extra "W2μ sign" column.
    assert!(md.contains("| W2μ sign | W2μ vanish |"), "{md}");
    assert!(md.contains("| -0.1500 |"), "{md}");
    // GI's own stress column is its reference: no difference printed there.
    assert!(
        md.contains("| g1_frictionless_isotropic/seed=1 | GI | 0.6500 | -0.0020 |"),
        "{md}"
    );

    let csv = table.to_csv();
    assert!(csv.starts_with("group,unit,column,detector,paper,mean,spread,min,max,fired,runs\n"));
    assert!(
        csv.contains("GIV-1,cycles,\"stress–strain\",stress,2.71,3,"),
        "{csv}"
    );
    assert!(
        csv.contains("GV,ε_a %,\"stress–strain\",q_max,1.718,1.5,0,1.5,1.5,1,1"),
        "{csv}"
    );

    let [md_path, csv_path] = table.write(&root).unwrap();
    assert_eq!(fs::read_to_string(md_path).unwrap(), md);
    assert_eq!(fs::read_to_string(csv_path).unwrap(), csv);
    fs::remove_dir_all(&root).unwrap();
}

#[test]
fn table3_error_on_folder_without_groups() {
    let root = std::env::temp_dir().join(format!(
        "jam_criteria-table3_table3_empty_{}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&root);
    fs::create_dir_all(root.join("quickstart")).unwrap();
    let e = Table3::read(&root).unwrap_err();
    assert!(
        e.to_string()
            .contains("no experiment folder named after a group"),
        "{e}"
    );
    assert!(Table3::read(&root.join("missing")).is_err());
    fs::remove_dir_all(&root).unwrap();
}
