//! `dump` and `jam export` end to end on the tiny sheared packing of `tests/readers/tiny.jam`:
//! the dump tables, the final state, that dumping leaves the run's numbers unchanged, and the
//! export command's errors. (The exported files are checked with the real readers by
//! `tests/readers/check_exports.py`, run in CI.)

use jam::batch::export::{checkpoint_frame, load_frames, Which};
use jam::output::manifest::Manifest;
use jam::output::particles::frame_index;
use jam::output::series::read_series;
use std::path::{Path, PathBuf};
use std::process::Command;

fn jam(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_jam"))
        .args(args)
        .output()
        .expect("jam runs")
}

fn run(file: &Path, out: &Path) -> PathBuf {
    let o = jam(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out.join("tiny").join("base")
}

#[test]
fn dumps_final_state_and_export_errors() {
    let root = std::env::temp_dir().join(format!(
        "jam-output-export-test-export-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&root);
    let with = run(Path::new("tests/readers/tiny.jam"), &root.join("with"));

    // Stage 0 (300 steps) and stage 1 (300 steps), a dump every 100 steps of the run, at each
    // stage's start and at its stop, once per step.
    let index = frame_index(&with).unwrap();
    let steps: Vec<u64> = index.iter().map(|r| r.1).collect();
    assert_eq!(steps, [0, 100, 200, 300, 300, 400, 500, 600]);
    let m = Manifest::read(with.join("run.toml")).unwrap();
    let files: Vec<&str> = m.files.iter().map(|f| f.path.as_str()).collect();
    for f in [
        "frames.parquet",
        "particles.parquet",
        "contacts.parquet",
        "final.ckpt",
    ] {
        assert!(files.contains(&f), "{f} not in run.toml: {files:?}");
    }

    // The last dump is the final state, bit for bit.
    let last = load_frames(&with, Which::Record(7)).unwrap().remove(0);
    let fin = checkpoint_frame(&with.join("final.ckpt")).unwrap();
    assert_eq!(last.cell, fin.cell);
    assert_eq!(last.position, fin.position);
    assert_eq!(last.network, fin.network);
    assert!(fin.cell[(0, 2)] != 0.0, "the shear tilts the cell");

    // Without the dump: the same series, and still a final state to export.
    let text = std::fs::read_to_string("tests/readers/tiny.jam").unwrap();
    let bare = root.join("tiny.jam");
    std::fs::write(&bare, text.replace("dump every 100 steps", "")).unwrap();
    let without = run(&bare, &root.join("without"));
    assert!(!without.join("particles.parquet").exists());
    let a = read_series(with.join("series.parquet")).unwrap();
    let b = read_series(without.join("series.parquet")).unwrap();
    assert_eq!(a, b, "a dump changed the run");
    let fin2 = load_frames(&without, Which::Last).unwrap().remove(0);
    assert_eq!(fin2.position, fin.position);
    let e = load_frames(&without, Which::All).unwrap_err();
    assert!(e.contains("dump every"), "{e}");

    // The command's errors.
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = jam(&["export", empty.to_str().unwrap(), "--format", "xyz"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err.contains("no particle data") && err.contains("final.ckpt"),
        "{err}"
    );
    let o = jam(&[
        "export",
        with.to_str().unwrap(),
        "--record",
        "8",
        "--format",
        "xyz",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no dump 8") && err.contains("0 to 7"), "{err}");
    let o = jam(&["export", with.to_str().unwrap(), "--format", "pdb"]);
    assert_eq!(o.status.code(), Some(2));
    let out = root.join("x").join("final.xyz");
    let o = jam(&[
        "export",
        with.to_str().unwrap(),
        "--format",
        "xyz",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let xyz = std::fs::read_to_string(&out).unwrap();
    assert!(xyz.starts_with("100\nLattice=\""), "{}", &xyz[..60]);
    std::fs::remove_dir_all(&root).unwrap();
}
