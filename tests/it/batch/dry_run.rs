//! `jam run --dry-run`: the plan with each run's estimated particle-steps, nothing run.

use std::process::Command;

/// Two consumers of one save: the producer (300 spheres, compressed until p > 200 kPa, a state
/// stop) is planned once at level 0; each consumer relaxes `until steps = 2000` on the
/// producer's 300 spheres, 300 × 2000 = 6.0e5 particle-steps, known exactly.
#[test]
fn dry_run_prints_the_plan_with_particle_steps_and_runs_nothing() {
    let out = tempdir();
    let o = Command::new(env!("CARGO_BIN_EXE_jam"))
        .args(["run", "--dry-run", "--out"])
        .arg(&out)
        .args(["tests/batch/consumer_a.jam", "tests/batch/consumer_b.jam"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "{text}");
    // Each run's line ends with its memory estimate (300 spheres: the fixed part).
    for l in &lines[..3] {
        assert!(l.contains("; memory ~64 MiB (N = 300"), "{text}");
    }
    let lines: Vec<&str> = lines
        .iter()
        .map(|l| l.split("; memory ~").next().unwrap_or(l))
        .collect();
    assert!(
        lines[0].starts_with("level 0 producer/base (3 stages): ~0.0e0 particle-steps (+ ≤ "),
        "{text}"
    );
    assert!(
        lines[0].contains("in stage 1 that ends on a state), ~0.0e0 s wall (+ ≤ "),
        "{text}"
    );
    // The wall time from 300 calibration steps on the producer's own sample, for all three.
    for l in &lines[..3] {
        assert!(l.ends_with("particle-steps/s over 300 steps"), "{text}");
    }
    for l in &lines[1..3] {
        assert!(l.starts_with("level 1 consumer_"), "{text}");
        assert!(
            l.contains("save \"dense\": ~6.0e5 particle-steps, ~"),
            "{text}"
        );
    }
    assert!(
        lines[3].starts_with("3 runs, ~1.2e6 particle-steps + at most "),
        "{text}"
    );
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
        "a dry run wrote files"
    );
}

fn tempdir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("jam-batch-dry_run-dry-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
