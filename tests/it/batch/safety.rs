//! What `jam run` guarantees about its results folder (docs/running.md, "Guarantees"): a
//! result is reused only while its inputs, its producers' inputs and its files are unchanged;
//! a corrupt save is refused and regenerated; one writer per run folder; two runs never share
//! a folder; a failed run leaves no `series.parquet`; nothing is written through a link; a run
//! that cannot fit in memory is refused before it starts.

use jam::batch::lock::RunLock;
use jam::batch::{execute_plan, plan, BatchOptions, Outcome, PlannedRun};
use jam::output::manifest::{Manifest, RunStatus};
use jam::output::series::read_series;
use jam::program::Overrides;
use std::path::{Path, PathBuf};

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-batch-safety-safety-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn options(out: &Path) -> BatchOptions {
    BatchOptions::new(out)
}

/// The outcomes of a `jam run` of `files` into `out`, as `experiment/run: word`.
fn run(files: &[PathBuf], out: &Path) -> Vec<(String, String)> {
    let planned = plan(files, &Overrides::default()).unwrap_or_else(|e| panic!("{}", e.message));
    outcomes(&execute_plan(&planned, &options(out)))
}

fn outcomes(r: &[(PlannedRun, Outcome)]) -> Vec<(String, String)> {
    r.iter()
        .map(|(p, o)| {
            let word = match o {
                Outcome::Done(_) => "done".to_string(),
                Outcome::Cached => "cached".to_string(),
                Outcome::Failed(m) => format!("failed: {m}"),
                Outcome::Interrupted(m) => format!("interrupted: {m}"),
            };
            (format!("{}/{}", p.experiment, p.run.id), word)
        })
        .collect()
}

/// The producer and a consumer of its save, copied into `dir`.
fn producer_and_consumer(dir: &Path) -> (PathBuf, PathBuf) {
    let p = dir.join("producer.jam");
    let c = dir.join("consumer_a.jam");
    std::fs::copy("tests/batch/producer.jam", &p).unwrap();
    std::fs::copy("tests/batch/consumer_a.jam", &c).unwrap();
    (p, c)
}

fn words(r: &[(String, String)]) -> Vec<&str> {
    r.iter().map(|(_, w)| w.as_str()).collect()
}

#[test]
fn editing_a_producer_reruns_its_consumers() {
    let d = temp("producer-edit");
    let out = d.join("out");
    let (p, c) = producer_and_consumer(&d);
    assert_eq!(
        words(&run(std::slice::from_ref(&c), &out)),
        ["done", "done"]
    );
    assert_eq!(
        words(&run(std::slice::from_ref(&c), &out)),
        ["cached", "cached"]
    );
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, text.replace("p > 200 kPa", "p > 150 kPa")).unwrap();
    // The producer's save changes, so the consumer's results are stale too.
    assert_eq!(
        words(&run(std::slice::from_ref(&c), &out)),
        ["done", "done"]
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_deleted_or_truncated_output_makes_its_run_rerun() {
    let d = temp("outputs");
    let out = d.join("out");
    let f = PathBuf::from("tests/batch/producer.jam");
    assert_eq!(words(&run(std::slice::from_ref(&f), &out)), ["done"]);
    let series = out.join("producer/base/series.parquet");
    let good = std::fs::read(&series).unwrap();
    std::fs::write(&series, &good[..good.len() / 2]).unwrap();
    let planned = plan(std::slice::from_ref(&f), &Overrides::default()).unwrap();
    let why = match jam::batch::status::verdict(&out, &planned[0]) {
        jam::batch::status::Verdict::Rerun(w) => w,
        v => panic!("{v:?}"),
    };
    assert!(why.contains("series.parquet"), "{why}");
    assert_eq!(words(&run(std::slice::from_ref(&f), &out)), ["done"]);
    assert_eq!(
        std::fs::read(&series).unwrap(),
        good,
        "the rerun is the same bytes"
    );
    std::fs::remove_file(&series).unwrap();
    assert_eq!(words(&run(std::slice::from_ref(&f), &out)), ["done"]);
    assert!(series.exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_corrupt_save_is_refused_by_name_and_its_producer_reruns() {
    let d = temp("corrupt-save");
    let out = d.join("out");
    let (_, c) = producer_and_consumer(&d);
    assert_eq!(
        words(&run(std::slice::from_ref(&c), &out)),
        ["done", "done"]
    );
    let ckpt = out.join("producer/base/saves/dense.ckpt");
    let good = std::fs::read(&ckpt).unwrap();
    let mut bad = good.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 16] {
        *b ^= 0x5a;
    }
    std::fs::write(&ckpt, &bad).unwrap();
    // The consumer alone, forced: it refuses the save, naming it and how to regenerate it.
    let planned = plan(std::slice::from_ref(&c), &Overrides::default()).unwrap();
    let consumer: Vec<PlannedRun> = planned.iter().filter(|r| r.level == 1).cloned().collect();
    let mut o = options(&out);
    o.force = true;
    let r = outcomes(&execute_plan(&consumer, &o));
    assert!(
        r[0].1.contains("dense.ckpt") && r[0].1.contains("checksum") && r[0].1.contains("again"),
        "{r:?}"
    );
    // A truncated save: the same, named.
    std::fs::write(&ckpt, &good[..good.len() - 100]).unwrap();
    let r = outcomes(&execute_plan(&consumer, &o));
    assert!(
        r[0].1.contains("dense.ckpt") && r[0].1.contains("truncated"),
        "{r:?}"
    );
    // A plain `jam run`: the producer's save is not as its run.toml lists it, so the producer
    // reruns, and the consumer after it.
    assert_eq!(
        words(&run(std::slice::from_ref(&c), &out)),
        ["done", "done"]
    );
    assert_eq!(std::fs::read(&ckpt).unwrap(), good);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_run_folder_has_one_writer_and_a_dead_holders_lock_is_taken_over() {
    let d = temp("lock");
    let out = d.join("out");
    let f = PathBuf::from("tests/batch/producer.jam");
    let dir = out.join("producer/base");
    let held = RunLock::acquire(&dir, false).unwrap();
    let r = run(std::slice::from_ref(&f), &out);
    assert!(
        r[0].1.contains("another jam") && r[0].1.contains("--wait"),
        "{r:?}"
    );
    assert!(!dir.join("run.toml").exists());
    // With --wait: it starts once the holder lets go.
    let planned = plan(std::slice::from_ref(&f), &Overrides::default()).unwrap();
    let mut o = options(&out);
    o.wait = true;
    let waiter = std::thread::spawn(move || outcomes(&execute_plan(&planned, &o)));
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(!waiter.is_finished());
    drop(held);
    assert_eq!(words(&waiter.join().unwrap()), ["done"]);
    // A lock file left by a process that is gone holds no lock: it is taken over.
    std::fs::write(dir.join(".lock"), "pid 999999 on elsewhere").unwrap();
    let mut o = options(&out);
    o.force = true;
    let planned = plan(std::slice::from_ref(&f), &Overrides::default()).unwrap();
    assert_eq!(words(&outcomes(&execute_plan(&planned, &o))), ["done"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn two_runs_that_would_share_a_folder_are_an_error_before_anything_runs() {
    let d = temp("keys");
    for sub in ["A", "B"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
    }
    let a = d.join("A/exp.jam");
    let b = d.join("B/exp.jam");
    std::fs::copy("tests/batch/producer.jam", &a).unwrap();
    let text = std::fs::read_to_string("tests/batch/producer.jam").unwrap();
    std::fs::write(&b, text.replace("seed = 3", "seed = 4")).unwrap();
    let e = plan(&[a.clone(), b.clone()], &Overrides::default()).unwrap_err();
    assert!(
        e.message.contains("A/exp.jam") && e.message.contains("B/exp.jam"),
        "{}",
        e.message
    );
    // Sweep values that make one run id.
    let tags = d.join("tags.jam");
    std::fs::write(
        &tags,
        text.replace(
            "experiment \"producer\"",
            "experiment \"tags\"\nlet tag = \"x\"",
        ) + "sweep { tag = [\"a b\", \"ab\", \"a/b\", \"a_b\"] }\n",
    )
    .unwrap();
    let e = plan(&[tags], &Overrides::default()).unwrap_err();
    assert!(e.message.contains("\"a b\" and \"ab\""), "{}", e.message);
    assert!(e.message.contains("share one folder"), "{}", e.message);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_failed_rerun_leaves_a_partial_series_and_no_stale_one() {
    let d = temp("failed");
    let out = d.join("out");
    for sub in ["good", "bad"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
    }
    let good = d.join("good/x.jam");
    let bad = d.join("bad/x.jam");
    std::fs::copy("tests/batch/producer.jam", &good).unwrap();
    // The same experiment (same file name, same folder) failing mid-run: it records a first
    // compression, then sets a stiffness its time step cannot resolve. Its sample is read from
    // a file, so that only the run (not `jam check`) knows its masses and refuses the `set`.
    let text = "experiment \"x\"\n\
        sample from lammps \"unstable.data\"\n\
        material { kn = 1e5 N/m; ks = 6.67e4 N/m; friction = 0; damping = local 0.1; \
        timestep = 2e-6 s; density_scale = 1e3 }\n\
        path { compress rate 10/s to phi = 0.2; set kn = 1e9 N/m; \
        compress rate 10/s until p > 200 kPa; }\n\
        record every 0.002 phi\n";
    std::fs::write(&bad, text).unwrap();
    std::fs::copy("tests/batch/unstable.data", d.join("bad/unstable.data")).unwrap();
    assert_eq!(words(&run(&[good], &out)), ["done"]);
    let dir = out.join("x/base");
    assert!(dir.join("series.parquet").exists());
    let r = run(&[bad], &out);
    assert!(r[0].1.starts_with("failed"), "{r:?}");
    let m = Manifest::read(dir.join("run.toml")).unwrap();
    assert_eq!(m.status, RunStatus::Failed);
    assert!(
        !dir.join("series.parquet").exists(),
        "the old series outlived its run"
    );
    assert!(!dir.join("transitions.parquet").exists());
    // It failed on its time step at the `set`, after the first compression's records: those
    // are kept, under the name of a partial series.
    assert!(r[0].1.contains("time step"), "{r:?}");
    let partial = read_series(dir.join("series.partial.parquet")).unwrap();
    assert!(partial.len() > 10, "{} rows kept", partial.len());
    assert!(partial
        .iter()
        .all(|row| row.stage == 0 && row.phi <= 0.2 + 1e-3));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_log_that_is_a_link_is_replaced_not_written_through() {
    let d = temp("symlink");
    let out = d.join("out");
    let dir = out.join("producer/base");
    std::fs::create_dir_all(&dir).unwrap();
    let victim = d.join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    std::os::unix::fs::symlink(&victim, dir.join("log.txt")).unwrap();
    std::os::unix::fs::symlink(&victim, dir.join("series.parquet")).unwrap();
    let f = PathBuf::from("tests/batch/producer.jam");
    assert_eq!(words(&run(&[f], &out)), ["done"]);
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    for name in ["log.txt", "series.parquet"] {
        let m = std::fs::symlink_metadata(dir.join(name)).unwrap();
        assert!(m.file_type().is_file(), "{name} is still a link");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_run_too_large_for_memory_is_refused_before_it_starts() {
    let d = temp("memory");
    let f = d.join("huge.jam");
    let text = std::fs::read_to_string("tests/batch/producer.jam").unwrap();
    std::fs::write(&f, text.replace("particles = 300", "particles = 1e8")).unwrap();
    let jam = |extra: &[&str]| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_jam"));
        c.arg("run")
            .arg(&f)
            .arg("--out")
            .arg(d.join("out"))
            .args(extra);
        c.output().unwrap()
    };
    let need = jam::batch::memory::estimate_bytes(1e8);
    if jam::batch::memory::available_bytes().is_some_and(|a| a > need) {
        eprintln!("skipped: this machine has room for {need} bytes");
        return;
    }
    let o = jam(&["--dry-run"]);
    let s = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{s}");
    assert!(s.contains("memory ~") && s.contains("N = 100000000"), "{s}");
    let t = std::time::Instant::now();
    let o = jam(&[]);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("need about") && e.contains("available (MemAvailable)"),
        "{e}"
    );
    assert!(t.elapsed().as_secs() < 20, "{:?}", t.elapsed());
    assert!(!d.join("out/huge/base/log.txt").exists(), "it started");
    let _ = std::fs::remove_dir_all(&d);
}
