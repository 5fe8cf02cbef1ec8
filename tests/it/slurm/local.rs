//! `jam run --executor slurm` against a real Slurm: a one-node cluster brought up by
//! `.ci/slurm/local-cluster.sh` (which installs Debian's `slurm-wlm` and `munge` when they are
//! missing), a 4-run sweep with a dependency (one producer saving a packing, three consumers
//! starting from it) submitted as two job arrays and a collect job, every result file compared
//! byte for byte with a local `jam run` of the same sweep; then a second submission with one
//! array task cancelled, which a resubmission completes.
//!
//! Where Slurm cannot be installed or started (not root, no apt-get, no network), the test
//! prints `SKIPPED: slurm unavailable: <reason>` on stderr and returns; `JAM_SKIP_SLURM=1`
//! skips it the same way. The daemons are stopped by their process ids when the test ends,
//! also when it fails (the cluster guard's `Drop`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const CONSUMERS: &str = "tests/slurm/consumers.jam";

/// A line on the process's stderr, past the test harness's capture (which takes `eprintln!`
/// only), so that a skip and the comparison show in `cargo test`'s output.
fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// A running one-node Slurm; dropping it stops the daemons (by pid) and removes its folder.
struct Cluster {
    dir: PathBuf,
}

impl Cluster {
    fn start() -> Result<Cluster, String> {
        let dir =
            std::env::temp_dir().join(format!("jam-slurm-local-slurm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let cluster = Cluster { dir };
        let o = Command::new("bash")
            .arg(".ci/slurm/local-cluster.sh")
            .arg("start")
            .arg(&cluster.dir)
            .output()
            .map_err(|e| format!("cannot run .ci/slurm/local-cluster.sh: {e}"))?;
        if !o.status.success() {
            return Err(format!(
                "local-cluster.sh start: {}: {}",
                o.status,
                String::from_utf8_lossy(&o.stderr).trim()
            ));
        }
        Ok(cluster)
    }

    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }

    /// A Slurm client command (`squeue`, `scancel`, …) of this cluster.
    fn client(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", self.conf());
        c
    }

    /// `jam` with this cluster's configuration in its environment (and its jobs').
    fn jam(&self, args: &[&str]) -> Output {
        let mut c = Command::new(env!("CARGO_BIN_EXE_jam"));
        c.env("SLURM_CONF", self.conf()).args(args);
        c.output().expect("jam")
    }

    /// The state of every job and array task of `ids` (`2_1 COMPLETED`, …).
    fn states(&self, ids: &[String]) -> Vec<(String, String)> {
        let o = self
            .client("squeue")
            .args(["-h", "-t", "all", "-o", "%i %T", "-j", &ids.join(",")])
            .output()
            .expect("squeue");
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter_map(|l| l.split_once(' '))
            .map(|(a, b)| (a.to_string(), b.trim().to_string()))
            .collect()
    }

    /// Waits until no job of `ids` is pending or running (at most `limit`); returns the
    /// final states, sorted.
    fn wait(&self, ids: &[String], limit: Duration) -> Vec<(String, String)> {
        let t0 = Instant::now();
        loop {
            let s = self.states(ids);
            let active = s.iter().any(|(_, st)| {
                ["PENDING", "RUNNING", "CONFIGURING", "COMPLETING"].contains(&st.as_str())
            });
            if !s.is_empty() && !active {
                let mut s = s;
                s.sort();
                return s;
            }
            assert!(
                t0.elapsed() < limit,
                "jobs {ids:?} not finished after {limit:?}: {s:?}\nslurmctld.log:\n{}",
                tail(&self.dir.join("slurmctld.log"))
            );
            std::thread::sleep(Duration::from_millis(300));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let o = Command::new("bash")
            .arg(".ci/slurm/local-cluster.sh")
            .arg("stop")
            .arg(&self.dir)
            .output();
        if let Ok(o) = o {
            eprint!("{}", String::from_utf8_lossy(&o.stdout));
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn tail(path: &Path) -> String {
    let t = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = t.lines().collect();
    lines[lines.len().saturating_sub(15)..].join("\n")
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The job ids `jam run --executor slurm` printed: `level L: job N …` and `collect: job N …`,
/// in order.
fn job_ids(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .filter(|l| l.starts_with("level ") || l.starts_with("collect: "))
        .filter_map(|l| l.split("job ").nth(1))
        .filter_map(|r| r.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

/// Every file under `dir` (relative, sorted), except the runs' logs and the plan folder.
fn result_files(dir: &Path) -> Vec<PathBuf> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if name == ".jam-plan" || name == "log.txt" || name == ".lock" {
                continue;
            }
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Compares every result file of `dir` with `reference` byte for byte; returns the line the
/// test prints (files and series identical).
fn compare(dir: &Path, reference: &Path) -> String {
    let files = result_files(dir);
    assert_eq!(
        files,
        result_files(reference),
        "{}: not the same files",
        dir.display()
    );
    let mut series = 0;
    for f in &files {
        let a = std::fs::read(dir.join(f)).unwrap();
        let b = std::fs::read(reference.join(f)).unwrap();
        assert!(
            a == b,
            "{}: {} differs from the local run",
            dir.display(),
            f.display()
        );
        if f.ends_with("series.parquet") {
            series += 1;
        }
    }
    assert_eq!(series, 4);
    format!(
        "{series}/4 series identical, {n}/{n} result files identical (series, transitions, \
         sample, run.toml, save, summaries)",
        n = files.len()
    )
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-slurm-local-slurm-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_sweep_with_a_dependency_on_a_real_slurm_equals_a_local_run_and_resumes_after_scancel() {
    let t0 = Instant::now();
    if std::env::var("JAM_SKIP_SLURM").is_ok_and(|v| v == "1") {
        say("\n*** SKIPPED: slurm unavailable: JAM_SKIP_SLURM=1 ***\n");
        return;
    }
    let cluster = match Cluster::start() {
        Ok(c) => c,
        Err(reason) => {
            say(&format!("\n*** SKIPPED: slurm unavailable: {reason} ***\n"));
            return;
        }
    };
    say(&format!(
        "slurm_local: one-node Slurm up after {:.1} s",
        t0.elapsed().as_secs_f64()
    ));
    let (local, a, b) = (temp("local"), temp("a"), temp("b"));
    let o = cluster.jam(&[
        "run",
        CONSUMERS,
        "--out",
        local.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let limit = Duration::from_secs(120);

    // 1. The whole sweep through Slurm: level 0 (the producer), level 1 (three consumers,
    // afterok), collect (afterany).
    let o = cluster.jam(&[
        "run",
        CONSUMERS,
        "--executor",
        "slurm",
        "--out",
        a.to_str().unwrap(),
    ]);
    let s = text(&o);
    assert!(o.status.success(), "{s}");
    assert!(s.contains("4 runs submitted, 0 up to date"), "{s}");
    let ids = job_ids(&String::from_utf8_lossy(&o.stdout));
    assert_eq!(ids.len(), 3, "{s}");
    let states = cluster.wait(&ids, limit);
    let tasks: Vec<String> = states.iter().map(|(i, _)| i.clone()).collect();
    assert_eq!(
        tasks,
        [
            ids[0].clone() + "_0",
            ids[1].clone() + "_0",
            ids[1].clone() + "_1",
            ids[1].clone() + "_2",
            ids[2].clone()
        ],
        "{states:?}"
    );
    assert!(states.iter().all(|(_, st)| st == "COMPLETED"), "{states:?}");
    let line = compare(&a, &local);
    say(&format!("slurm_local: slurm submission: {line}"));

    // 2. A second campaign with one consumer's task cancelled while it waits on level 0: the
    // collect job still runs (afterany); the cancelled run is missing; resubmitting runs it
    // alone and the campaign then equals the local run.
    let o = cluster.jam(&[
        "run",
        CONSUMERS,
        "--executor",
        "slurm",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let ids = job_ids(&String::from_utf8_lossy(&o.stdout));
    let victim = format!("{}_1", ids[1]);
    let c = cluster.client("scancel").arg(&victim).output().unwrap();
    assert!(c.status.success(), "scancel {victim}: {}", text(&c));
    let states = cluster.wait(&ids, limit);
    for (id, st) in &states {
        let want = if *id == victim {
            "CANCELLED"
        } else {
            "COMPLETED"
        };
        assert_eq!(st, want, "{id}: {states:?}");
    }
    assert!(!b.join("consumers/friction=0.1/run.toml").exists());
    assert!(b.join("consumers/friction=0.2/run.toml").exists());
    let st = cluster.jam(&["status", b.to_str().unwrap()]);
    let st = String::from_utf8_lossy(&st.stdout).into_owned();
    assert!(
        st.contains("consumers/friction=0.1: missing: not started")
            && st.contains("4 runs: 3 done, 0 running, 0 failed, 0 incomplete, 1 missing"),
        "{st}"
    );
    say(&format!(
        "slurm_local: jam status after scancel {victim}:\n{st}"
    ));
    let o = cluster.jam(&[
        "run",
        CONSUMERS,
        "--executor",
        "slurm",
        "--out",
        b.to_str().unwrap(),
    ]);
    let s = text(&o);
    assert!(o.status.success(), "{s}");
    assert!(s.contains("1 runs submitted, 3 up to date"), "{s}");
    let ids = job_ids(&String::from_utf8_lossy(&o.stdout));
    assert_eq!(ids.len(), 2, "one level and collect: {s}");
    let states = cluster.wait(&ids, limit);
    assert!(states.iter().all(|(_, st)| st == "COMPLETED"), "{states:?}");
    let line = compare(&b, &local);
    say(&format!(
        "slurm_local: after scancel {victim} and a resubmission: {line}"
    ));
    say(&format!(
        "slurm_local: wall time {:.1} s (cluster start included)",
        t0.elapsed().as_secs_f64()
    ));
    for d in [&local, &a, &b] {
        let _ = std::fs::remove_dir_all(d);
    }
}
