//! The paper's reproduction end to end at smoke size (`experiments/paper/smoke/`: 700 spheres
//! per group, CI-sized; fewer would make the cell narrower than 4 of the largest Toyoura
//! diameters): `jam run` on the five groups → `jam figures` → `jam table`, through the
//! binary. Checks that every file the reproduction promises exists and is not empty, and one
//! physical fact per group that a physicist would check first:
//! - GI (frictionless): the decompression unjams (stress reference), between random loose and
//!   above random close packing (0.60 < φ_J < 0.68), and C* = 6 (non-rattler coordination) and
//!   the k = 1 percolation fall within 0.01 of it;
//! - GII (μ = 0.25): it unjams below GI's φ_J (friction lowers φ_J);
//! - GIII: the sample prepared frictionless below the frictionless φ_J starts its shearing
//!   at μ = 0.25 stress-free and shear-jams (the stress reference fires) inside the stage;
//! - GIV: the loose jammed sample liquefies under cyclic loading within the stage;
//! - GV: q peaks (q_peak and q_max fire) and p falls below p_tol (static liquefaction) after the peak.

use jam::criteria::detect::Direction;
use jam::output::table3::{Group, Table3};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn jam() -> Command {
    Command::new(env!("CARGO_BIN_EXE_jam"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn non_empty(path: &Path) {
    let len = fs::metadata(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .len();
    assert!(len > 0, "{} is empty", path.display());
}

fn files_under(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == ext) {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn paper_smoke_run_figures_table() {
    let out = std::env::temp_dir().join(format!(
        "jam_output-paper_smoke_paper_smoke_{}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&out);
    let smoke = root().join("experiments/paper/smoke");
    let mut files: Vec<PathBuf> = fs::read_dir(&smoke)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "jam"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 5, "one smoke file per group: {files:?}");

    let run = jam()
        .arg("run")
        .args(&files)
        .arg("--out")
        .arg(&out)
        .args(["--jobs", "2"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "jam run failed:\n{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    for exp in [
        "g1_frictionless_isotropic",
        "g2_frictional_isotropic",
        "g3_shear_jamming",
        "g4_cyclic_liquefaction",
        "g5_static_liquefaction",
    ] {
        let dir = out.join(exp).join("base");
        for f in [
            "series.parquet",
            "transitions.parquet",
            "sample.parquet",
            "run.toml",
        ] {
            non_empty(&dir.join(f));
        }
        non_empty(&out.join(exp).join("summary.csv"));
    }

    let figs = jam().arg("figures").arg(&out).output().unwrap();
    assert!(
        figs.status.success(),
        "jam figures failed: {}",
        String::from_utf8_lossy(&figs.stderr)
    );
    for exp in [
        "g1_frictionless_isotropic",
        "g3_shear_jamming",
        "g5_static_liquefaction",
    ] {
        let dir = out.join(exp).join("base/figures");
        let png = files_under(&dir, "png");
        let svg = files_under(&dir, "svg");
        assert!(png.len() >= 4, "{exp}: {png:?}");
        assert_eq!(png.len(), svg.len(), "{exp}: every figure as PNG and SVG");
        for f in png.iter().chain(&svg) {
            non_empty(f);
        }
    }
    non_empty(&out.join("g1_frictionless_isotropic/base/figures/p_phi.png"));
    non_empty(&out.join("g4_cyclic_liquefaction/base/figures/q_cycle.png"));

    let table = jam().arg("table").arg(&out).output().unwrap();
    assert!(
        table.status.success(),
        "jam table failed: {}",
        String::from_utf8_lossy(&table.stderr)
    );
    let printed = String::from_utf8_lossy(&table.stdout).into_owned();
    for label in [
        "GI (φ)",
        "GII (φ)",
        "GIII (ε_a %)",
        "GIV-1 (cycles)",
        "GV (ε_a %)",
    ] {
        assert!(printed.contains(label), "{label} missing:\n{printed}");
    }
    non_empty(&out.join("table3.md"));
    non_empty(&out.join("table3.csv"));

    // Physics, one check per group, from the same table.
    let t = Table3::read(&out).unwrap();
    let row = |g: Group| t.rows.iter().find(|r| r.group == g).unwrap();
    let value = |g: Group, det: &str| row(g).runs[0].value(det);

    let phi_j1 = value(Group::GI, "stress").expect("GI unjams");
    assert!((0.60..0.68).contains(&phi_j1), "GI phi_J = {phi_j1}");
    let c_star = value(Group::GI, "coord_star_6").expect("GI: C* crosses 6");
    assert!(
        (c_star - phi_j1).abs() < 0.01,
        "C* = 6 at {c_star}, stress at {phi_j1}"
    );
    let k1 = value(Group::GI, "percolation_k1").expect("GI: k = 1 network stops percolating");
    assert!(
        (k1 - phi_j1).abs() < 0.01,
        "k = 1 at {k1}, stress at {phi_j1}"
    );

    // W2μ is the work of the contact-force increments: it vanishes when the contacts open, at
    // the stress reference (the quick runs: within 1e-4 in φ).
    let w2v = value(Group::GI, "w2_micro_vanish").expect("GI: W2μ vanishes");
    assert!(
        (w2v - phi_j1).abs() < 0.002,
        "W2μ vanishes at {w2v}, stress at {phi_j1}"
    );

    let phi_j2 = value(Group::GII, "stress").expect("GII unjams");
    assert!(
        phi_j2 < phi_j1,
        "friction lowers phi_J: {phi_j2} vs {phi_j1}"
    );

    // GIII: prepared frictionless below the frictionless phi_J, then sheared at constant volume
    // with mu = 0.25 (docs/reproduction.md): it starts stress-free (p < p_tol at the first
    // record, so its detectors look for jamming) and shear-jams within the stage, not at its
    // first records (the smoke file's seed: 2.8 % of 8.5 %).
    let giii = &row(Group::GIII).runs[0];
    let stress3 = giii.transitions.iter().find(|t| t.detector == "stress");
    assert_eq!(
        stress3.map(|t| t.direction),
        Some(Direction::Jamming),
        "GIII starts unjammed"
    );
    let sj = value(Group::GIII, "stress").expect("GIII shear-jams (p rises above p_tol)");
    assert!(
        (0.5..8.5).contains(&sj),
        "GIII shear-jams at eps_a = {sj} %, not at the start or the end of the stage"
    );

    let liq = value(Group::GIV1, "stress").expect("GIV liquefies");
    assert!(liq > 0.0 && liq < 8.0, "GIV at cycle {liq}");

    let peak = value(Group::GV, "q_peak").expect("GV: q peaks");
    let unjam = value(Group::GV, "stress").expect("GV: p falls below p_tol");
    assert!(
        peak < unjam,
        "the peak of q ({peak} %) comes before liquefaction ({unjam} %)"
    );
    // The maximum of q: a collapse follows it (q falls below half of it), so it fires, before
    // liquefaction.
    let top = value(Group::GV, "q_max").expect("GV: q has a maximum and collapses");
    assert!(
        top > 0.0 && top < unjam,
        "the maximum of q ({top} %) comes before liquefaction ({unjam} %)"
    );
    fs::remove_dir_all(&out).unwrap();
}
