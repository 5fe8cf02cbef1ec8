//! Kill and resume of `jam run`, on the real binary: a run killed with SIGKILL mid-way and
//! started again with the same command resumes from its last progress checkpoint and ends
//! with the bytes of an uninterrupted run (series, transitions, sample, save, summary), having
//! stepped only what the checkpoint had not; a checkpoint of another input, or a corrupt one,
//! is ignored with a log line and the run starts over.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// An experiment of the tests: its file and its folder under the results.
struct Exp {
    file: &'static str,
    stem: &'static str,
}

/// Compression, quench, save, decompression until unjammed.
const RESUME: Exp = Exp {
    file: "tests/batch/resume.jam",
    stem: "resume",
};

/// `consolidate` (its rest test holds the cell) and a relaxation until settled.
const SETTLE: Exp = Exp {
    file: "tests/batch/resume_settle.jam",
    stem: "resume_settle",
};

fn results_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-batch-resume-resume-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn jam(x: &Exp, out: &Path, checkpoint_every: &str, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_jam"));
    c.args([
        "run",
        x.file,
        "--jobs",
        "1",
        "--threads",
        "1",
        "--checkpoint-every",
    ])
    .arg(checkpoint_every)
    .arg("--out")
    .arg(out)
    .args(extra)
    .stdin(Stdio::null());
    c
}

/// Runs to the end; returns the run's `log.txt`.
fn run_to_end(x: &Exp, out: &Path, checkpoint_every: &str, extra: &[&str]) -> String {
    let o = jam(x, out, checkpoint_every, extra)
        .output()
        .expect("spawn jam");
    assert!(
        o.status.success(),
        "jam run failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    log(x, out)
}

fn run_dir(x: &Exp, out: &Path) -> PathBuf {
    out.join(x.stem).join("base")
}

fn log(x: &Exp, out: &Path) -> String {
    std::fs::read_to_string(run_dir(x, out).join("log.txt")).unwrap_or_default()
}

/// The number after `key` in the first line of `log` that has it.
fn number_after(log: &str, key: &str) -> Option<u64> {
    let rest = &log[log.find(key)? + key.len()..];
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    digits.parse().ok()
}

/// Steps this process stepped, from the closing line `finished: N records, M steps, …`.
fn steps_run(log: &str) -> u64 {
    let line = log
        .lines()
        .find(|l| l.contains("] finished: "))
        .unwrap_or_else(|| panic!("no closing line in\n{log}"));
    number_after(line, "records, ").unwrap_or_else(|| panic!("no step count in {line}"))
}

/// Every file under `dir` (relative paths, sorted) but the log and the lock, whose contents
/// say how the run went (wall times, pids) rather than what it computed.
fn result_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if p.is_dir() {
                stack.push(p);
            } else if name != "log.txt" && name != ".lock" {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// The results folders `a` and `b` hold the same files with the same bytes: series,
/// transitions, sample, saves, `run.toml`, the summaries.
fn assert_same_outputs(a: &Path, b: &Path) {
    let files = result_files(a);
    assert_eq!(files, result_files(b), "not the same files");
    assert!(
        files.iter().any(|f| f.ends_with("series.parquet")),
        "{files:?}"
    );
    for f in &files {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(
            x == y,
            "{} differs ({} vs {} bytes)",
            f.display(),
            x.len(),
            y.len()
        );
    }
}

/// No progress checkpoint, nor a temporary file of one, is left in the run folder.
fn assert_no_checkpoint_left(x: &Exp, out: &Path) {
    let names: Vec<String> = std::fs::read_dir(run_dir(x, out))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("progress.ckpt") || n.contains(".tmp-"))
        .collect();
    assert!(names.is_empty(), "left behind: {names:?}");
}

/// Starts the run with a checkpoint at every record and SIGKILLs it once `n` checkpoints of
/// stage `stage` are logged.
fn kill_mid_run(x: &Exp, out: &Path, stage: u32, n: usize) {
    let tag = format!("(stage {stage},");
    let mut child = jam(x, out, "1ms", &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn jam");
    let t0 = Instant::now();
    loop {
        let seen = log(x, out)
            .lines()
            .filter(|l| l.contains("] progress checkpoint at step") && l.contains(&tag))
            .count();
        if seen >= n {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "the run ended ({status}) before it could be killed:\n{}",
                log(x, out)
            );
        }
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().expect("SIGKILL"); // SIGKILL on Unix: no handler, no cleanup
    child.wait().unwrap();
    let dir = run_dir(x, out);
    assert!(
        !dir.join("run.toml").exists(),
        "the run finished before the kill:\n{}",
        log(x, out)
    );
    assert!(dir.join("progress.ckpt").exists());
}

#[test]
fn a_killed_run_resumes_with_the_bytes_of_an_uninterrupted_run() {
    let x = &RESUME;
    // (a) straight through, no checkpoints.
    let straight = results_dir("straight");
    let full_log = run_to_end(x, &straight, "off", &[]);
    let full_steps = steps_run(&full_log);
    assert!(!full_log.contains("progress checkpoint"), "{full_log}");
    assert!(full_steps > 1000, "{full_log}");

    // (b) killed mid-way through the compression, before the quench and the save, then the
    // same command again.
    let early = results_dir("killed-early");
    kill_mid_run(x, &early, 0, 10);
    let early_log = run_to_end(x, &early, "1ms", &[]);
    let early_before = number_after(&early_log, "resuming from the progress checkpoint at step ")
        .unwrap_or_else(|| panic!("did not resume:\n{early_log}"));
    assert_eq!(
        early_before + steps_run(&early_log),
        full_steps,
        "{early_log}"
    );
    assert_same_outputs(&straight, &early);
    assert_no_checkpoint_left(x, &early);

    // (c) killed mid-way through the decompression, after the quench and the save.
    let killed = results_dir("killed");
    kill_mid_run(x, &killed, 3, 3);
    let kept = std::fs::read(run_dir(x, &killed).join("progress.ckpt")).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_jam"))
        .arg("status")
        .arg(&killed)
        .output()
        .expect("jam status");
    let status = String::from_utf8_lossy(&status.stdout);
    assert!(
        status.contains("resume/base: incomplete: no run.toml: interrupted; a progress checkpoint"),
        "{status}"
    );
    let resumed_log = run_to_end(x, &killed, "1ms", &[]);
    let done_before = number_after(
        &resumed_log,
        "resuming from the progress checkpoint at step ",
    )
    .unwrap_or_else(|| panic!("did not resume:\n{resumed_log}"));
    let resumed_steps = steps_run(&resumed_log);
    assert!(
        done_before > 0 && resumed_steps < full_steps,
        "{resumed_log}"
    );
    assert_eq!(
        done_before + resumed_steps,
        full_steps,
        "the resumed run stepped only what the checkpoint had not"
    );
    assert_same_outputs(&straight, &killed);
    assert_no_checkpoint_left(x, &killed);

    // (d) A checkpoint of another input (friction changed) is ignored: the run starts over.
    let other = results_dir("other-input");
    std::fs::create_dir_all(run_dir(x, &other)).unwrap();
    std::fs::write(run_dir(x, &other).join("progress.ckpt"), &kept).unwrap();
    let log_other = run_to_end(x, &other, "off", &["--set", "friction=0.25"]);
    assert!(
        log_other.contains("ignoring the progress checkpoint")
            && log_other.contains("another input"),
        "{log_other}"
    );
    assert!(!log_other.contains("resuming"), "{log_other}");
    assert_no_checkpoint_left(x, &other);

    // (e) A corrupt checkpoint of this input is ignored: the run starts over, with the same
    // bytes again.
    let mut corrupt = kept.clone();
    let mid = corrupt.len() / 2;
    corrupt[mid] ^= 0x40;
    std::fs::write(run_dir(x, &killed).join("progress.ckpt"), &corrupt).unwrap();
    let log_corrupt = run_to_end(x, &killed, "off", &["--force"]);
    assert!(
        log_corrupt.contains("ignoring the progress checkpoint")
            && log_corrupt.contains("checksum"),
        "{log_corrupt}"
    );
    assert_eq!(steps_run(&log_corrupt), full_steps, "{log_corrupt}");
    assert_same_outputs(&straight, &killed);
    assert_no_checkpoint_left(x, &killed);

    // (f) A checkpoint taken after the save, whose save has gone, is ignored: the stage that
    // wrote it would not run again. The run starts over and writes it anew.
    std::fs::write(run_dir(x, &killed).join("progress.ckpt"), &kept).unwrap();
    std::fs::remove_file(run_dir(x, &killed).join("saves/dense.ckpt")).unwrap();
    let log_no_save = run_to_end(x, &killed, "off", &["--force"]);
    assert!(
        log_no_save.contains("ignoring the progress checkpoint: a save")
            && log_no_save.contains("saves/dense.ckpt is missing"),
        "{log_no_save}"
    );
    assert_eq!(steps_run(&log_no_save), full_steps, "{log_no_save}");
    assert_same_outputs(&straight, &killed);
    assert_no_checkpoint_left(x, &killed);

    for d in [straight, early, killed, other] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Every progress checkpoint of a run, kept as it appears: a hard link to the file renamed
/// into place keeps its contents after the next checkpoint replaces it (and after the
/// completed run removes the last). Returns the kept files, in order.
fn keep_every_checkpoint(x: &Exp, out: &Path, keep: &Path) -> Vec<PathBuf> {
    use std::os::unix::fs::MetadataExt;
    std::fs::create_dir_all(keep).unwrap();
    let ckpt = run_dir(x, out).join("progress.ckpt");
    let mut child = jam(x, out, "1ms", &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn jam");
    let (mut kept, mut last_inode) = (Vec::new(), None);
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        let dest = keep.join(format!("{}.ckpt", kept.len()));
        if std::fs::hard_link(&ckpt, &dest).is_ok() {
            let inode = std::fs::metadata(&dest).unwrap().ino();
            if Some(inode) == last_inode {
                std::fs::remove_file(&dest).unwrap();
            } else {
                last_inode = Some(inode);
                kept.push(dest);
            }
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "the run does not end"
        );
        std::thread::sleep(Duration::from_micros(300));
    }
    assert!(child.wait().unwrap().success(), "{}", log(x, out));
    kept
}

/// Resumes `x` from checkpoints taken all along a run (every `every`-th, and each of the last
/// `last`) and checks each ends with the bytes of a run that was never stopped; at least
/// `min_caught` checkpoints must have been caught.
fn resume_from_any_checkpoint(x: &Exp, every: usize, last: usize, min_caught: usize) {
    let straight = results_dir(&format!("{}-any-straight", x.stem));
    let full_steps = steps_run(&run_to_end(x, &straight, "off", &[]));
    let source = results_dir(&format!("{}-any-source", x.stem));
    let keep = results_dir(&format!("{}-any-kept", x.stem));
    let kept = keep_every_checkpoint(x, &source, &keep);
    // Checkpointing at every record changes no result.
    assert_same_outputs(&straight, &source);
    assert!(
        kept.len() >= min_caught,
        "only {} checkpoints caught",
        kept.len()
    );
    let picks: Vec<&PathBuf> = kept
        .iter()
        .enumerate()
        .filter(|(k, _)| k % every == 0 || k + last >= kept.len())
        .map(|(_, p)| p)
        .collect();
    for ckpt in picks {
        // The run folder as the killed run would have left it: the checkpoint, and the saves
        // (one taken before a save writes it again).
        let out = results_dir(&format!("{}-any-resumed", x.stem));
        std::fs::create_dir_all(run_dir(x, &out)).unwrap();
        std::fs::copy(ckpt, run_dir(x, &out).join("progress.ckpt")).unwrap();
        let saves = run_dir(x, &source).join("saves");
        if let Ok(entries) = std::fs::read_dir(&saves) {
            std::fs::create_dir_all(run_dir(x, &out).join("saves")).unwrap();
            for e in entries.flatten() {
                std::fs::copy(e.path(), run_dir(x, &out).join("saves").join(e.file_name()))
                    .unwrap();
            }
        }
        let log = run_to_end(x, &out, "off", &[]);
        let before = number_after(&log, "resuming from the progress checkpoint at step ")
            .unwrap_or_else(|| panic!("{}: did not resume:\n{log}", ckpt.display()));
        assert_eq!(before + steps_run(&log), full_steps, "{log}");
        assert_same_outputs(&straight, &out);
        assert_no_checkpoint_left(x, &out);
        let _ = std::fs::remove_dir_all(&out);
    }
    for d in [straight, source, keep] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Resuming from a checkpoint taken at any record — early or late in a stage, in the
/// `unjammed` hold at the end of the decompression, before or after the quench and the save —
/// ends with the same bytes as a run that was never stopped.
#[test]
fn resuming_from_any_checkpoint_gives_the_bytes_of_an_uninterrupted_run() {
    resume_from_any_checkpoint(&RESUME, 6, 8, 30);
}

/// The same through `consolidate` (while its rest test holds the cell) and a relaxation
/// that stops once settled: every checkpoint caught is resumed.
#[test]
fn resuming_a_settling_run_from_any_checkpoint_gives_the_same_bytes() {
    resume_from_any_checkpoint(&SETTLE, 1, 0, 15);
}

/// Options of an in-process run. It waits for a run folder's lock: a child that the other
/// tests of this binary fork holds this process's lock files until it executes `jam`.
fn options(out: &Path, checkpoint_every: Option<Duration>) -> jam::batch::BatchOptions {
    jam::batch::BatchOptions {
        wait: true,
        checkpoint_every,
        ..jam::batch::BatchOptions::new(out)
    }
}

/// A run stopped by the stop flag (Ctrl-C) keeps its last progress checkpoint, and the next
/// `jam run` resumes from it, with the bytes of an uninterrupted run.
#[test]
fn an_interrupted_run_keeps_its_checkpoint_and_resumes_from_it() {
    let x = &RESUME;
    use jam::batch::{execute_plan, execute_plan_with, plan, Outcome};
    use jam::run::progress::NoProgress;
    use std::sync::atomic::{AtomicBool, Ordering};
    let planned = plan(&[PathBuf::from(x.file)], &Default::default()).expect("plan");
    let straight = results_dir("flag-straight");
    let out = execute_plan(&planned, &options(&straight, None));
    assert!(matches!(out[0].1, Outcome::Done(_)), "{:?}", out[0].1);

    let stopped = results_dir("flag-stopped");
    let every = Some(Duration::from_millis(1));
    let stop = AtomicBool::new(false);
    let out = std::thread::scope(|s| {
        s.spawn(|| {
            let t0 = Instant::now();
            while !log(x, &stopped).contains("progress checkpoint at step")
                && t0.elapsed() < Duration::from_secs(300)
            {
                std::thread::sleep(Duration::from_millis(1));
            }
            stop.store(true, Ordering::Relaxed);
        });
        execute_plan_with(&planned, &options(&stopped, every), &NoProgress, &stop)
    });
    assert!(
        matches!(out[0].1, Outcome::Interrupted(_)),
        "{:?}",
        out[0].1
    );
    let dir = run_dir(x, &stopped);
    assert!(!dir.join("run.toml").exists());
    assert!(dir.join("progress.ckpt").exists(), "{}", log(x, &stopped));

    let out = execute_plan(&planned, &options(&stopped, every));
    assert!(matches!(out[0].1, Outcome::Done(_)), "{:?}", out[0].1);
    let resumed = log(x, &stopped);
    assert!(
        number_after(&resumed, "resuming from the progress checkpoint at step ").is_some(),
        "{resumed}"
    );
    assert_same_outputs(&straight, &stopped);
    assert_no_checkpoint_left(x, &stopped);
    for d in [straight, stopped] {
        let _ = std::fs::remove_dir_all(d);
    }
}
