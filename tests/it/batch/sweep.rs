//! `jam run` over a run matrix: a 2 × 2 sweep whose results do not depend on `--jobs`, a save
//! shared by two consumers, and a sweep in which one run is unstable.

use jam::batch::{execute_plan, plan, BatchOptions, Outcome, PlannedRun};
use jam::output::series::read_series;
use jam::program::Overrides;
use std::path::{Path, PathBuf};

fn results_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-batch-sweep-sweep-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(files: &[&str], out: &Path, jobs: usize) -> Vec<(PlannedRun, Outcome)> {
    let files: Vec<PathBuf> = files.iter().map(PathBuf::from).collect();
    let planned = plan(&files, &Overrides::default()).expect("plan");
    let opts = BatchOptions {
        jobs,
        ..BatchOptions::new(out)
    };
    execute_plan(&planned, &opts)
}

/// Every float of a series as bits, row by row.
fn series_bits(path: &Path) -> Vec<Vec<u64>> {
    read_series(path)
        .expect("series")
        .iter()
        .map(|r| {
            let mut v = vec![r.step, r.phi.to_bits(), r.p.to_bits(), r.q.to_bits()];
            v.extend([r.coord_cr, r.coord_star, r.e_kin, r.e_pot].map(f64::to_bits));
            v.extend(r.w2_micro.map(f64::to_bits));
            v
        })
        .collect()
}

#[test]
fn sweep_results_do_not_depend_on_jobs() {
    let (a, b) = (results_dir("jobs1"), results_dir("jobs2"));
    let r1 = run(&["tests/batch/sweep.jam"], &a, 1);
    let r2 = run(&["tests/batch/sweep.jam"], &b, 2);
    let ids: Vec<&str> = r1.iter().map(|(r, _)| r.run.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "friction=0,seed=1",
            "friction=0,seed=2",
            "friction=0.2,seed=1",
            "friction=0.2,seed=2"
        ]
    );
    for (r, o) in r1.iter().chain(&r2) {
        assert!(matches!(o, Outcome::Done(_)), "{}: {o:?}", r.run.id);
    }
    for id in ids {
        let s1 = series_bits(&a.join("sweep").join(id).join("series.parquet"));
        let s2 = series_bits(&b.join("sweep").join(id).join("series.parquet"));
        assert!(s1.len() > 20, "{id}: {} records", s1.len());
        assert_eq!(s1, s2, "{id}: --jobs 1 and --jobs 2 differ");
    }
    // The summary: one row per run and stage (2 stages).
    jam::batch::summarise(&a, "sweep", None).unwrap();
    let csv = std::fs::read_to_string(a.join("sweep").join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 * 2, "{csv}");
    // Friction lowers the unjamming point (both seeds): μ = 0.2 unjams below μ = 0.
    let t = |id: &str| {
        jam::output::transitions::read_transitions(
            a.join("sweep").join(id).join("transitions.parquet"),
        )
        .unwrap()
        .into_iter()
        .find(|t| t.stage == 1 && t.detector == "stress")
        .and_then(|t| t.value)
        .unwrap()
    };
    for seed in [1, 2] {
        let (f0, f2) = (
            t(&format!("friction=0,seed={seed}")),
            t(&format!("friction=0.2,seed={seed}")),
        );
        assert!(
            f2 < f0 - 0.01,
            "seed {seed}: phi_J {f2} (mu 0.2) vs {f0} (mu 0)"
        );
    }
    // The jamming diagram: summarise wrote it; `jam diagram` redraws it. Its unjamming point
    // at each friction is the mean of the two seeds' (by hand here), the range their min and
    // max, and it falls with friction.
    let exp = a.join("sweep");
    assert!(exp.join("diagram.csv").is_file() && exp.join("diagram.parquet").is_file());
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_jam"))
        .args(["diagram", "tests/batch/sweep.jam", "--out"])
        .arg(&a)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["diagram.png", "diagram.svg"] {
        assert!(
            std::fs::metadata(exp.join(f)).unwrap().len() > 10_000,
            "{f}"
        );
    }
    let csv = std::fs::read_to_string(exp.join("diagram.csv")).unwrap();
    let row = |mu: &str| -> Vec<String> {
        csv.lines()
            .map(|l| l.split(',').map(String::from).collect::<Vec<_>>())
            .find(|c| c[1] == mu && c[2] == "1" && c[6] == "stress")
            .unwrap_or_else(|| panic!("no stress row at friction {mu}: {csv}"))
    };
    let mut means = Vec::new();
    for mu in ["0", "0.2"] {
        let r = row(mu);
        let (s1, s2) = (
            t(&format!("friction={mu},seed=1")),
            t(&format!("friction={mu},seed=2")),
        );
        let num = |i: usize| r[i].parse::<f64>().unwrap();
        assert_eq!(
            (r[7].as_str(), r[8].as_str()),
            ("2", "2"),
            "runs, fired: {r:?}"
        );
        assert!((num(9) - 0.5 * (s1 + s2)).abs() < 1e-12, "{r:?}");
        assert!(
            (num(10) - (s1 - s2).abs() / 2f64.sqrt()).abs() < 1e-12,
            "{r:?}"
        );
        assert_eq!((num(11), num(12)), (s1.min(s2), s1.max(s2)));
        means.push(num(9));
    }
    assert!(means[1] < means[0] - 0.01, "{means:?}");
    // Narrowed: one detector, an explicit x key, decades, into another folder; the written
    // table is still the whole one. A key or detector the diagram lacks is an error that
    // names the ones it has.
    let diagram = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_jam"))
            .args(["diagram", "tests/batch/sweep.jam", "--out"])
            .arg(&a)
            .args(extra)
            .output()
            .unwrap()
    };
    let figs = a.join("narrowed");
    let o = diagram(&[
        "--x",
        "friction",
        "--detector",
        "stress",
        "--log-y",
        "--figures",
        figs.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(
        printed.contains("stress") && !printed.contains("w2_micro"),
        "{printed}"
    );
    assert!(std::fs::metadata(figs.join("diagram.png")).unwrap().len() > 10_000);
    assert_eq!(
        std::fs::read_to_string(exp.join("diagram.csv")).unwrap(),
        csv
    );
    let o = diagram(&["--x", "mu"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("its keys are: friction"),
        "{err}"
    );
    let o = diagram(&["--stage", "9"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("no transitions in stage [9]"),
        "an empty diagram is an error: {err}"
    );
    let o = diagram(&["--detector", "stres"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("did you mean `stress`?"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn a_save_is_produced_once_for_two_consumers() {
    let out = results_dir("deps");
    let r = run(
        &["tests/batch/consumer_a.jam", "tests/batch/consumer_b.jam"],
        &out,
        2,
    );
    let names: Vec<String> = r
        .iter()
        .map(|(p, _)| format!("{}/{}", p.experiment, p.run.id))
        .collect();
    assert_eq!(names.iter().filter(|n| *n == "producer/base").count(), 1);
    assert_eq!(
        names[0], "producer/base",
        "the producer runs first: {names:?}"
    );
    for (p, o) in &r {
        assert!(matches!(o, Outcome::Done(_)), "{}: {o:?}", p.experiment);
    }
    assert!(out.join("producer/base/saves/dense.ckpt").exists());
    // Both consumers start from the producer's final solid fraction.
    let last_phi = read_series(out.join("producer/base/series.parquet"))
        .unwrap()
        .last()
        .unwrap()
        .phi;
    for c in ["consumer_a", "consumer_b"] {
        let first = read_series(out.join(c).join("base/series.parquet")).unwrap()[0].phi;
        assert!(
            (first - last_phi).abs() < 1e-12,
            "{c}: {first} vs {last_phi}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_unstable_run_fails_alone() {
    let out = results_dir("unstable");
    let r = run(&["tests/batch/unstable.jam"], &out, 2);
    assert_eq!(r.len(), 2);
    let (ok, bad) = (&r[0], &r[1]);
    assert_eq!(ok.0.run.id, "kn=1e5N_m");
    assert!(matches!(ok.1, Outcome::Done(_)), "{:?}", ok.1);
    assert_eq!(bad.0.run.id, "kn=1e9N_m");
    match &bad.1 {
        Outcome::Failed(m) => {
            assert!(m.contains("time step"), "{m}");
        }
        other => panic!("the stiff run should fail: {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Files anywhere under `dir` whose names mark them as partial (atomic writes not finished).
fn partial_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if e.file_name().to_string_lossy().contains(".tmp-") {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn a_killed_sweep_resumes_without_redoing_finished_runs() {
    let out = results_dir("kill");
    let jam = env!("CARGO_BIN_EXE_jam");
    let args = |o: &Path| {
        vec![
            "run".to_string(),
            "tests/batch/sweep.jam".into(),
            "--jobs".into(),
            "1".into(),
            "--out".into(),
            o.display().to_string(),
        ]
    };
    let mut child = std::process::Command::new(jam)
        .args(args(&out))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn jam run");
    // Wait for the first run to finish, then SIGKILL the sweep.
    let first = out.join("sweep").join("friction=0,seed=1").join("run.toml");
    let t0 = std::time::Instant::now();
    while !first.exists() {
        assert!(t0.elapsed().as_secs() < 120, "the first run never finished");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().expect("kill");
    child.wait().unwrap();
    let second = out.join("sweep").join("friction=0,seed=2").join("run.toml");
    assert!(!second.exists(), "the kill came too late to test a resume");

    let rerun = std::process::Command::new(jam)
        .args(args(&out))
        .output()
        .expect("rerun");
    let stdout = String::from_utf8_lossy(&rerun.stdout);
    assert!(rerun.status.success(), "{stdout}");
    assert!(
        stdout.contains("3 runs done, 1 up to date, 0 failed"),
        "{stdout}"
    );
    assert!(partial_files(&out).is_empty(), "{:?}", partial_files(&out));
    let _ = std::fs::remove_dir_all(&out);
}
