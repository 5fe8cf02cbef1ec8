//! `jam status DIR` as a user runs it, on a hand-built results folder with one run of each
//! state (done, failed, interrupted): the binary's lines and its exit status.

use jam::output::manifest::{Manifest, RunStatus};
use std::path::PathBuf;
use std::process::Command;

fn results_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-batch-status-test-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn manifest(dir: &std::path::Path, run_id: &str, status: RunStatus, message: Option<&str>) {
    std::fs::create_dir_all(dir).unwrap();
    let mut m = Manifest::new(
        run_id,
        "grid",
        1,
        "hash",
        toml::Value::Table(Default::default()),
        status,
    );
    m.message = message.map(str::to_string);
    m.write(dir.join("run.toml")).unwrap();
    std::fs::write(dir.join("log.txt"), "").unwrap();
}

#[test]
fn status_lists_done_failed_and_interrupted_runs() {
    let out = results_dir("status-cli");
    let grid = out.join("grid");
    manifest(
        &grid.join("friction=0"),
        "friction=0",
        RunStatus::Completed,
        None,
    );
    manifest(
        &grid.join("friction=0.5"),
        "friction=0.5",
        RunStatus::Failed,
        Some("stage 0 (compress): unstable"),
    );
    // An interrupted run: its log, no run.toml.
    std::fs::create_dir_all(grid.join("friction=0.25")).unwrap();
    std::fs::write(grid.join("friction=0.25/log.txt"), "[0.1 s] run\n").unwrap();
    // A folder that is not a run (no log, no manifest) is not listed.
    std::fs::create_dir_all(grid.join("figures")).unwrap();

    let o = Command::new(env!("CARGO_BIN_EXE_jam"))
        .arg("status")
        .arg(&out)
        .output()
        .expect("jam status");
    assert!(o.status.success(), "exit {:?}", o.status);
    let stdout = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines,
        vec![
            "grid/friction=0: done",
            "grid/friction=0.25: incomplete: no run.toml: interrupted",
            "grid/friction=0.5: failed: stage 0 (compress): unstable",
        ]
    );

    // An empty folder has no runs, and that is not an error; a missing one is.
    let empty = results_dir("status-cli-empty");
    let status = |dir: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_jam"))
            .arg("status")
            .arg(dir)
            .output()
            .expect("jam status")
    };
    let o = status(&empty);
    assert_eq!(o.status.code(), Some(1), "a missing folder");
    std::fs::create_dir_all(&empty).unwrap();
    let o = status(&empty);
    assert!(o.status.success());
    assert!(String::from_utf8(o.stdout)
        .unwrap()
        .ends_with(": no runs\n"));
    let _ = std::fs::remove_dir_all(&empty);
    let _ = std::fs::remove_dir_all(&out);
}
