//! The batch's user-facing parts on the small frictionless run of `batch_run.rs`: progress
//! reports (rate-limited, with the stop condition's way), the stop flag of Ctrl-C (an
//! interrupted run leaves no `run.toml` and its rerun gives the series of an uninterrupted
//! run bit for bit), and `jam status`'s verdicts.

use jam::batch::status::{folder_state, report, verdict, FolderState, Verdict};
use jam::batch::{execute_plan, execute_plan_with, plan, BatchOptions, Outcome, PlannedRun};
use jam::output::manifest::Manifest;
use jam::output::series::read_series;
use jam::program::Overrides;
use jam::run::progress::{Progress, RunProgress, UPDATE_INTERVAL_S};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

fn results_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-batch-interrupt-test-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn planned(o: &Overrides) -> Vec<PlannedRun> {
    plan(&[PathBuf::from("tests/batch/frictionless.jam")], o).expect("plan")
}

fn options(out: &Path) -> BatchOptions {
    BatchOptions::new(out)
}

/// Keeps every report, with its wall time.
#[derive(Default)]
struct Recorder {
    updates: Mutex<Vec<(Instant, RunProgress)>>,
    events: Mutex<Vec<String>>,
}

impl Progress for Recorder {
    fn batch_started(&self, total: usize) {
        self.events.lock().unwrap().push(format!("batch {total}"));
    }
    fn run_started(&self, key: &str) {
        self.events.lock().unwrap().push(format!("start {key}"));
    }
    fn update(&self, _key: &str, p: &RunProgress) {
        self.updates
            .lock()
            .unwrap()
            .push((Instant::now(), p.clone()));
    }
    fn run_finished(&self, key: &str, how: &str) {
        self.events
            .lock()
            .unwrap()
            .push(format!("end {key}: {how}"));
    }
}

#[test]
fn progress_stop_flag_resume_and_status() {
    // 1. An uninterrupted reference run, watched.
    let reference = results_dir("interrupt-reference");
    let rec = Recorder::default();
    let never = AtomicBool::new(false);
    let t0 = Instant::now();
    let out = execute_plan_with(
        &planned(&Overrides::default()),
        &options(&reference),
        &rec,
        &never,
    );
    let wall_s = t0.elapsed().as_secs_f64();
    assert!(matches!(out[0].1, Outcome::Done(_)), "{:?}", out[0].1);
    let events = rec.events.lock().unwrap().clone();
    assert_eq!(
        events,
        vec![
            "batch 1".to_string(),
            "start frictionless/base".to_string(),
            "end frictionless/base: done".to_string()
        ]
    );
    let updates = rec.updates.lock().unwrap().clone();
    // Rate limit: one run reports at most once per UPDATE_INTERVAL_S (plus one per stage,
    // whose clock restarts), and a run of more than a second reports at all.
    let n_stages = 3.0;
    assert!(
        (updates.len() as f64) <= wall_s / UPDATE_INTERVAL_S + n_stages,
        "{} updates in {wall_s:.2} s",
        updates.len()
    );
    assert!(
        wall_s < 1.0 || !updates.is_empty(),
        "no update in {wall_s:.2} s"
    );
    for w in updates.windows(2) {
        if w[0].1.stage == w[1].1.stage {
            let dt = w[1].0.duration_since(w[0].0).as_secs_f64();
            assert!(dt >= 0.9 * UPDATE_INTERVAL_S, "updates {dt} s apart");
        }
    }
    // The compression's stop condition `p > 2 MPa` is shown with its target, and its fraction
    // of the way lies in [0, 1].
    for (_, p) in &updates {
        assert_eq!(p.n_stages, 3);
        if p.stage == 0 {
            assert_eq!(p.stage_kind, "compress");
            assert!(p.stop_text.starts_with("p "), "{}", p.stop_text);
            assert!(p.stop_text.ends_with("→ 2.000e6 Pa"), "{}", p.stop_text);
            let f = p.stop_fraction.expect("fraction of p towards 2 MPa");
            assert!((0.0..=1.0).contains(&f), "{f}");
        }
        assert!(p.steps_per_s > 0.0);
    }
    let reference_rows =
        read_series(reference.join("frictionless/base/series.parquet")).expect("series");

    // 2. The same run, stopped from another thread after 0.5 s.
    let out_dir = results_dir("interrupt");
    let stop = AtomicBool::new(false);
    let run_dir = out_dir.join("frictionless/base");
    let interrupted = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(Duration::from_millis(500));
            stop.store(true, Ordering::Relaxed);
        });
        let quiet = Recorder::default();
        execute_plan_with(
            &planned(&Overrides::default()),
            &options(&out_dir),
            &quiet,
            &stop,
        )
    });
    match &interrupted[0].1 {
        Outcome::Interrupted(m) => assert!(m.contains("interrupted"), "{m}"),
        other => panic!("expected an interrupted run, got {other:?}"),
    }
    assert!(
        !run_dir.join("run.toml").exists(),
        "an interrupted run left run.toml"
    );
    let log = std::fs::read_to_string(run_dir.join("log.txt")).expect("log.txt");
    assert!(log.contains("INTERRUPTED"), "{log}");
    // A stopped batch starts nothing more.
    let again = execute_plan_with(
        &planned(&Overrides::default()),
        &options(&out_dir),
        &Recorder::default(),
        &stop,
    );
    assert!(matches!(&again[0].1, Outcome::Interrupted(m) if m == "not started"));

    // jam status sees it as incomplete and would rerun it.
    let p = planned(&Overrides::default());
    assert!(matches!(folder_state(&run_dir), FolderState::Incomplete(_)));
    match verdict(&out_dir, &p[0]) {
        Verdict::Rerun(why) => assert!(why.contains("interrupted"), "{why}"),
        v => panic!("{v:?}"),
    }

    // 3. The rerun completes it, with the reference's series bit for bit.
    let resumed = execute_plan(&p, &options(&out_dir));
    assert!(
        matches!(resumed[0].1, Outcome::Done(_)),
        "{:?}",
        resumed[0].1
    );
    let rows = read_series(run_dir.join("series.parquet")).expect("series");
    assert_eq!(rows.len(), reference_rows.len());
    assert!(rows == reference_rows, "the resumed run's series differs");
    assert_eq!(verdict(&out_dir, &p[0]), Verdict::UpToDate);
    assert_eq!(folder_state(&run_dir), FolderState::Done(None));

    // 4. Why a run would rerun: changed input, failed before, other jam version; and a
    // planned run never run.
    let changed = planned(&Overrides {
        set: vec![("friction".into(), "0.1".into())],
        sweep: vec![],
    });
    match verdict(&out_dir, &changed[0]) {
        Verdict::Rerun(why) => assert!(why.starts_with("input changed"), "{why}"),
        v => panic!("{v:?}"),
    }
    let manifest_path = run_dir.join("run.toml");
    let good = Manifest::read(&manifest_path).unwrap();
    let mut old = good.clone();
    old.jam_version = "0.0.0-test".into();
    old.write(&manifest_path).unwrap();
    match verdict(&out_dir, &p[0]) {
        Verdict::Rerun(why) => assert!(why.contains("jam version changed (0.0.0-test"), "{why}"),
        v => panic!("{v:?}"),
    }
    assert!(!jam::batch::is_up_to_date(&out_dir, &p[0]));
    let mut failed = good.clone();
    failed.status = jam::output::manifest::RunStatus::Failed;
    failed.message = Some("unstable: test".into());
    failed.write(&manifest_path).unwrap();
    match verdict(&out_dir, &p[0]) {
        Verdict::Rerun(why) => assert_eq!(why, "failed before: unstable: test"),
        v => panic!("{v:?}"),
    }
    assert_eq!(
        folder_state(&run_dir),
        FolderState::Failed("unstable: test".into())
    );
    let lines = report(&out_dir, Some(&p)).unwrap();
    assert_eq!(
        lines,
        vec![
            "frictionless/base: failed: unstable: test".to_string(),
            "would run frictionless/base: failed before: unstable: test".to_string(),
            "plan: 1 runs, 0 up to date, 1 would run".to_string(),
        ]
    );
    let empty = results_dir("interrupt-empty");
    match verdict(&empty, &p[0]) {
        Verdict::Rerun(why) => assert_eq!(why, "missing: never run"),
        v => panic!("{v:?}"),
    }
    let _ = std::fs::remove_dir_all(&reference);
    let _ = std::fs::remove_dir_all(&out_dir);
}
