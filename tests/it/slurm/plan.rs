//! The Slurm executor without Slurm: `jam run --executor slurm` against a stand-in `sbatch`
//! that records its command lines and hands out job ids, with the array tasks then run by
//! hand (`bash <script>` with the variables Slurm sets). Checks the dry run's scripts, that
//! the tasks' results equal a local `jam run` byte for byte, that up-to-date runs are not
//! submitted again, that a task refuses a plan whose files changed, and that a consumer whose
//! producer did not complete fails without running. `tests/it/slurm/local.rs` does the same
//! against a real Slurm.

use jam::batch::plan_file::PlanFile;
use jam::batch::{plan, PlannedRun};
use jam::program::Overrides;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CONSUMERS: &str = "tests/slurm/consumers.jam";

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-slurm-plan-slurm-plan-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A stand-in `sbatch` in `dir`: appends its arguments to `dir/sbatch.log` and prints the job
/// id 100 + (the number of submissions so far), as `sbatch --parsable` does.
fn fake_sbatch(dir: &Path) -> String {
    std::fs::create_dir_all(dir).unwrap();
    let script = dir.join("sbatch");
    std::fs::write(
        &script,
        "#!/bin/sh\necho \"$@\" >> \"$(dirname \"$0\")/sbatch.log\"\n\
         n=$(wc -l < \"$(dirname \"$0\")/sbatch.log\")\necho $((100 + n))\n",
    )
    .unwrap();
    Command::new("chmod")
        .arg("+x")
        .arg(&script)
        .status()
        .unwrap();
    format!(
        "{}:{}",
        dir.display(),
        std::env::var("PATH").unwrap_or_default()
    )
}

/// The command lines the stand-in received, one per submission, as words.
fn submissions(dir: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(dir.join("sbatch.log"))
        .unwrap_or_default()
        .lines()
        .map(|l| l.split_whitespace().map(str::to_string).collect())
        .collect()
}

fn jam(args: &[&str], path_env: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_jam"));
    c.args(args);
    if let Some(p) = path_env {
        c.env("PATH", p);
    }
    c.output().expect("jam")
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Runs a submission's array tasks as Slurm would: the script `submission.last()` once per
/// index of `--array=0-N`, with Slurm's variables; returns each task's output.
fn run_array(submission: &[String], job_id: &str, cpus: usize) -> Vec<Output> {
    let script = submission.last().unwrap();
    let n = submission
        .iter()
        .find_map(|w| w.strip_prefix("--array=0-"))
        .map(|n| n.parse::<usize>().unwrap() + 1)
        .unwrap_or(1);
    (0..n)
        .map(|i| {
            Command::new("bash")
                .arg(script)
                .env("SLURM_JOB_ID", format!("{job_id}{i}"))
                .env("SLURM_ARRAY_JOB_ID", job_id)
                .env("SLURM_ARRAY_TASK_ID", i.to_string())
                .env("SLURM_CPUS_PER_TASK", cpus.to_string())
                .output()
                .unwrap()
        })
        .collect()
}

/// Every file under `dir` (relative paths, sorted), except the logs, the run locks and the
/// plan folder.
fn result_files(dir: &Path) -> Vec<PathBuf> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            // The run lock holds its holder's pid: not a result.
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

#[test]
fn dry_run_prints_one_array_per_level_and_a_collect_job() {
    let out = temp("dry");
    let o = jam(
        &[
            "run",
            CONSUMERS,
            "--executor",
            "slurm",
            "--out",
            out.to_str().unwrap(),
            "--runs-per-task",
            "2",
            "--partition",
            "debug",
            "--time",
            "0:05:00",
            "--sbatch-arg=--cpus-per-task=2",
            "--dry-run",
        ],
        None,
    );
    let s = text(&o);
    assert!(o.status.success(), "{s}");
    // 1 producer at level 0 (one task), 3 consumers at level 1 in ⌈3/2⌉ = 2 tasks.
    assert!(s.contains("plan: 4 runs, 4 to submit, 0 up to date"), "{s}");
    assert!(
        s.contains("level 0 of plan") && s.contains("1 runs in 1 array tasks"),
        "{s}"
    );
    assert!(
        s.contains("3 runs in 2 array tasks of at most 2 runs"),
        "{s}"
    );
    assert!(s.contains("sbatch --parsable --array=0-0 /"), "{s}");
    assert!(
        s.contains("--array=0-1 \"--dependency=afterok:$JOB_0\" --kill-on-invalid-dep=yes"),
        "{s}"
    );
    assert!(s.contains("\"--dependency=afterany:$JOB_0:$JOB_1\""), "{s}");
    for line in [
        "#SBATCH --partition=debug",
        "#SBATCH --time=0:05:00",
        "#SBATCH --cpus-per-task=2",
        "export RAYON_NUM_THREADS=\"$cpus\"",
        "cpus=\"${SLURM_CPUS_PER_TASK:-1}\"",
    ] {
        assert!(s.contains(line), "{line}: {s}");
    }
    let plan_dir = out.join(".jam-plan");
    assert!(
        s.contains(&format!(
            "--jobs \"$cpus\" --only-task {}/",
            plan_dir.display()
        )) && s.contains(".json:1:\"${SLURM_ARRAY_TASK_ID"),
        "{s}"
    );
    assert!(
        s.contains(&format!(
            "{} run {CONSUMERS} --out",
            env!("CARGO_BIN_EXE_jam")
        )),
        "the scripts run this jam binary by its absolute path: {s}"
    );
    // Nothing written, nothing submitted.
    assert!(!out.exists(), "a dry run wrote {}", out.display());
}

#[test]
fn tasks_run_by_hand_equal_a_local_run_byte_for_byte_and_only_missing_runs_resubmit() {
    let (out, local, bin) = (temp("cluster"), temp("local"), temp("bin"));
    let path = fake_sbatch(&bin);
    let o = jam(&["run", CONSUMERS, "--out", local.to_str().unwrap()], None);
    assert!(o.status.success(), "{}", text(&o));

    let submit = || {
        jam(
            &[
                "run",
                CONSUMERS,
                "--executor",
                "slurm",
                "--out",
                out.to_str().unwrap(),
                "--runs-per-task",
                "2",
            ],
            Some(&path),
        )
    };
    let o = submit();
    let s = text(&o);
    assert!(o.status.success(), "{s}");
    assert!(s.contains("4 runs submitted, 0 up to date"), "{s}");
    assert!(
        s.contains("level 0: job 101 (1 array tasks, 1 runs)"),
        "{s}"
    );
    assert!(
        s.contains("level 1: job 102 (2 array tasks, 3 runs)"),
        "{s}"
    );
    assert!(s.contains("collect: job 103"), "{s}");
    let subs = submissions(&bin);
    assert_eq!(subs.len(), 3, "{subs:?}");
    assert!(subs[1].contains(&"--dependency=afterok:101".to_string()));
    assert!(subs[2].contains(&"--dependency=afterany:101:102".to_string()));

    // Level 0 with one CPU, level 1 with two (threads do not change results), then collect.
    for (sub, id, cpus) in [(&subs[0], "101", 1), (&subs[1], "102", 2)] {
        for t in run_array(sub, id, cpus) {
            assert!(t.status.success(), "{}", text(&t));
        }
    }
    let c = run_array(&subs[2], "103", 1);
    assert!(c[0].status.success(), "{}", text(&c[0]));
    assert!(
        String::from_utf8_lossy(&c[0].stdout).contains("consumers:"),
        "{}",
        text(&c[0])
    );

    let files = result_files(&out);
    assert_eq!(files, result_files(&local), "the same files");
    // 4 runs × (run.toml, series, transitions, sample, final state) + 1 save + 2 × 3 summary
    // files + the swept consumers' diagram (parquet, csv).
    assert_eq!(files.len(), 4 * 5 + 1 + 2 * 3 + 2, "{files:?}");
    let mut same = 0;
    for f in &files {
        let (a, b) = (
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(local.join(f)).unwrap(),
        );
        assert!(a == b, "{} differs from the local run", f.display());
        same += 1;
    }
    eprintln!("{same}/{} files identical to the local run", files.len());
    for r in [
        "producer/base",
        "consumers/friction=0",
        "consumers/friction=0.1",
    ] {
        assert!(!out.join(r).join(".running").exists(), "{r}: marker left");
    }

    // Everything is up to date: nothing is submitted again.
    let o = submit();
    assert!(
        text(&o).contains("all 4 runs are up to date"),
        "{}",
        text(&o)
    );
    assert_eq!(submissions(&bin).len(), 3);

    // One consumer lost (its run.toml gone, as after a cancelled task): only it is
    // submitted, as the first job (no dependency), then the collect job.
    std::fs::remove_file(out.join("consumers/friction=0.1/run.toml")).unwrap();
    let o = submit();
    let s = text(&o);
    assert!(s.contains("1 runs submitted, 3 up to date"), "{s}");
    assert!(
        s.contains("level 1: job 104 (1 array tasks, 1 runs)"),
        "{s}"
    );
    let subs = submissions(&bin);
    assert_eq!(subs.len(), 5, "{subs:?}");
    assert!(
        subs[3].contains(&"--array=0-0".to_string()),
        "{:?}",
        subs[3]
    );
    assert!(!subs[3].iter().any(|w| w.starts_with("--dependency")));
    for t in run_array(&subs[3], "104", 1) {
        assert!(t.status.success(), "{}", text(&t));
    }
    assert_eq!(
        std::fs::read(out.join("consumers/friction=0.1/series.parquet")).unwrap(),
        std::fs::read(local.join("consumers/friction=0.1/series.parquet")).unwrap()
    );
    for d in [&out, &local, &bin] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_task_refuses_a_plan_whose_files_changed_and_a_consumer_waits_for_its_producer() {
    let (work, bin) = (temp("edit"), temp("edit-bin"));
    let path = fake_sbatch(&bin);
    std::fs::create_dir_all(&work).unwrap();
    for f in ["producer.jam", "consumers.jam"] {
        std::fs::copy(Path::new("tests/slurm").join(f), work.join(f)).unwrap();
    }
    let consumers = work.join("consumers.jam");
    let out = work.join("results");
    let o = jam(
        &[
            "run",
            consumers.to_str().unwrap(),
            "--executor",
            "slurm",
            "--out",
            out.to_str().unwrap(),
        ],
        Some(&path),
    );
    assert!(o.status.success(), "{}", text(&o));
    let subs = submissions(&bin);
    // K = 1: three level-1 tasks.
    assert!(
        subs[1].contains(&"--array=0-2".to_string()),
        "{:?}",
        subs[1]
    );

    // A level-1 task before its producer ran: its consumer fails without running (no
    // run.toml), and the task still ends normally so that Slurm's next level is not held.
    let t = run_array(&subs[1], "102", 1);
    let s = text(&t[0]);
    assert!(t[0].status.success(), "{s}");
    assert!(
        s.contains("failed: consumers/friction=0: its sample comes from run base of producer, which did not complete (missing: never run)"),
        "{s}"
    );
    assert!(!out.join("consumers/friction=0/run.toml").exists());

    // The consumers' file edited after the submission: the producer (unchanged) still runs,
    // the consumers' tasks refuse to.
    let edited = std::fs::read_to_string(&consumers)
        .unwrap()
        .replace("steps = 2000", "steps = 3000");
    std::fs::write(&consumers, edited).unwrap();
    let t = run_array(&subs[0], "101", 1);
    assert!(t[0].status.success(), "{}", text(&t[0]));
    let t = run_array(&subs[1], "102", 1);
    let s = text(&t[1]);
    assert_eq!(t[1].status.code(), Some(1), "{s}");
    assert!(
        s.contains("run consumers/friction=0.1: input hash")
            && s.contains("changed since the submission; submit again"),
        "{s}"
    );
    let _ = std::fs::remove_dir_all(&work);
    let _ = std::fs::remove_dir_all(&bin);
}

#[test]
fn runs_are_cut_into_tasks_of_k_in_plan_order_level_by_level() {
    let planned: Vec<PlannedRun> =
        plan(&[PathBuf::from(CONSUMERS)], &Overrides::default()).unwrap();
    let out = temp("slices");
    let ids: Vec<String> = planned
        .iter()
        .map(|r| format!("{}/{}", r.experiment, r.run.id))
        .collect();
    assert_eq!(
        ids,
        [
            "producer/base",
            "consumers/friction=0",
            "consumers/friction=0.1",
            "consumers/friction=0.2"
        ]
    );
    let cut = |k: usize| {
        let p = PlanFile::new(&planned, &out, false, PathBuf::from("."), &[], &[], &[], k);
        p.levels
            .iter()
            .map(|l| (l.level, l.tasks.clone()))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        cut(1),
        [(0, vec![vec![0]]), (1, vec![vec![1], vec![2], vec![3]])]
    );
    assert_eq!(cut(2), [(0, vec![vec![0]]), (1, vec![vec![1, 2], vec![3]])]);
    assert_eq!(cut(8), [(0, vec![vec![0]]), (1, vec![vec![1, 2, 3]])]);
    // K = 0 counts as 1.
    assert_eq!(cut(0), cut(1));
    let p = PlanFile::new(&planned, &out, false, PathBuf::from("."), &[], &[], &[], 2);
    let task: Vec<String> = p.task(1, 1).unwrap().iter().map(|e| e.key()).collect();
    assert_eq!(task, ["consumers/friction=0.2"]);
    assert!(p
        .task(1, 2)
        .unwrap_err()
        .contains("level 1 has 2 array tasks"));
    assert!(p
        .task(2, 0)
        .unwrap_err()
        .contains("no runs to execute at level 2"));
    // A run whose hash differs from the plan file's is refused by name.
    let mut changed = planned.clone();
    changed[2].input_hash = "0000000000000000".into();
    let e = p.select(1, 0, &changed).unwrap_err();
    assert!(
        e.contains("run consumers/friction=0.1: input hash 0000000000000000 now"),
        "{e}"
    );
    assert_eq!(p.select(1, 0, &planned).unwrap().len(), 2);
}

#[test]
fn a_malformed_only_task_is_a_usage_error() {
    let o = jam(&["run", CONSUMERS, "--only-task", "plan.json:x"], None);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("<plan file>:<level>:<task index>"));
    let o = jam(&["run", CONSUMERS, "--partition", "debug"], None);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("need --executor slurm"));
    let o = jam(
        &[
            "run",
            CONSUMERS,
            "--executor",
            "slurm",
            "--jobs",
            "4",
            "--dry-run",
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--sbatch-arg=--cpus-per-task=N"));
    let spaced = temp("with space").join("a b");
    let o = jam(
        &[
            "run",
            CONSUMERS,
            "--executor",
            "slurm",
            "--out",
            spaced.to_str().unwrap(),
            "--dry-run",
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("has white space in its path"),
        "{}",
        text(&o)
    );
}

#[test]
fn status_of_a_campaign_shows_done_running_stale_and_missing_runs() {
    use jam::batch::running::{hostname, RunningMarker};
    use jam::output::manifest::{Manifest, RunStatus};
    let out = temp("status");
    let planned = plan(&[PathBuf::from(CONSUMERS)], &Overrides::default()).unwrap();
    let p = PlanFile::new(&planned, &out, false, PathBuf::from("."), &[], &[], &[], 1);
    let plan_path = p.write(&out).unwrap();
    // producer/base done; consumers/friction=0 running in this (live) process; friction=0.1
    // marked by a process of this host that is gone; friction=0.2 never started.
    let base = out.join("producer/base");
    std::fs::create_dir_all(&base).unwrap();
    Manifest::new(
        "base",
        "producer",
        3,
        &planned[0].input_hash,
        toml::Value::Table(Default::default()),
        RunStatus::Completed,
    )
    .write(base.join("run.toml"))
    .unwrap();
    let live = RunningMarker {
        job: "41_0".into(),
        host: hostname(),
        pid: std::process::id(),
        started_unix_s: jam::batch::plan_file::now_unix_s(),
    };
    live.write(&out.join("consumers/friction=0")).unwrap();
    let dead = RunningMarker {
        job: "41_1".into(),
        pid: u32::MAX,
        ..live.clone()
    };
    dead.write(&out.join("consumers/friction=0.1")).unwrap();

    let o = jam(&["status", out.to_str().unwrap()], None);
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 5, "{stdout}");
    let host = hostname();
    let pid = std::process::id();
    assert!(
        lines[0].starts_with(&format!(
            "consumers/friction=0: running: job 41_0 on {host}, pid {pid}, started "
        )),
        "{stdout}"
    );
    assert!(
        lines[1].starts_with(&format!(
            "consumers/friction=0.1: incomplete: no run.toml: interrupted (stale .running \
             marker: job 41_1 on {host}, pid {}",
            u32::MAX
        )),
        "{stdout}"
    );
    assert_eq!(lines[2], "producer/base: done");
    assert_eq!(lines[3], "consumers/friction=0.2: missing: not started");
    assert_eq!(
        lines[4],
        format!(
            "campaign {}: 4 runs: 1 done, 1 running, 0 failed, 1 incomplete, 1 missing",
            plan_path.file_name().unwrap().to_string_lossy()
        )
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_run_still_running_in_an_earlier_job_is_not_submitted_twice() {
    use jam::batch::running::{hostname, RunningMarker};
    let (out, bin) = (temp("live"), temp("live-bin"));
    let path = fake_sbatch(&bin);
    // A stand-in squeue: job 555_0 runs, every other job is gone.
    std::fs::write(
        bin.join("squeue"),
        "#!/bin/sh\ncase \"$*\" in *555_0*) echo RUNNING;; esac\n",
    )
    .unwrap();
    Command::new("chmod")
        .arg("+x")
        .arg(bin.join("squeue"))
        .status()
        .unwrap();
    let marker = |job: &str| RunningMarker {
        job: job.into(),
        host: "node7".into(),
        pid: 12,
        started_unix_s: 0,
    };
    marker("555_0")
        .write(&out.join("consumers/friction=0"))
        .unwrap();
    let submit = || {
        jam(
            &[
                "run",
                CONSUMERS,
                "--executor",
                "slurm",
                "--out",
                out.to_str().unwrap(),
            ],
            Some(&path),
        )
    };
    let o = submit();
    let s = text(&o);
    assert_eq!(o.status.code(), Some(1), "{s}");
    assert!(
        s.contains("error: consumers/friction=0 is running (job 555_0 on node7, pid 12"),
        "{s}"
    );
    assert!(submissions(&bin).is_empty(), "nothing submitted");
    // A marker of a job that squeue no longer lists (a lost node): submitted again.
    marker("556_0")
        .write(&out.join("consumers/friction=0"))
        .unwrap();
    let o = submit();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("4 runs submitted"), "{}", text(&o));
    assert_ne!(hostname(), "", "host name known");
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&bin);
}
