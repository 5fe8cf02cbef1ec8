//! The cluster side of the command line: `jam run --executor slurm` (submission), `jam run
//! --only-task` (one array task) and `jam collect`.
//!
//! Owns: what these print and their exit codes. May not touch: the scripts, the plan file or
//! the runs ([`crate::batch::slurm`], [`crate::batch::plan_file`], [`crate::batch`]).

use crate::batch::plan_file::{PlanFile, TaskSpec, PLAN_DIR};
use crate::batch::slurm::{
    check_plan_words, execute_task, live_runs, task_runs, SlurmOptions, Submission,
};
use crate::batch::{plan, BatchOptions, Outcome};
use crate::program::Overrides;
use crate::run::progress::NoProgress;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

/// The exit code of a task whose runs were interrupted (as `jam run`'s Ctrl-C).
const EXIT_INTERRUPTED: u8 = 130;

/// What `jam run` was given, for the cluster paths.
pub struct RunArgs<'a> {
    /// The `.jam` files.
    pub files: &'a [PathBuf],
    /// `--out`.
    pub out: &'a Path,
    /// `--set`, as given.
    pub set: &'a [String],
    /// `--sweep`, as given.
    pub sweep: &'a [String],
    /// The parsed overrides.
    pub overrides: &'a Overrides,
    /// `--force`.
    pub force: bool,
    /// `--dry-run`.
    pub dry_run: bool,
}

/// `jam run --executor slurm`: plans, writes the plan file and the scripts, submits one job
/// array per level and the collect job; prints the job ids and how to watch them.
pub fn submit(
    a: &RunArgs<'_>,
    partition: Option<String>,
    time: Option<String>,
    k: usize,
    sbatch_args: Vec<String>,
) -> ExitCode {
    if k == 0 {
        eprintln!("error: --runs-per-task must be at least 1");
        return ExitCode::from(2);
    }
    let planned = match plan(a.files, a.overrides) {
        Ok(p) => p,
        Err(e) => {
            eprint!("{}", e.message);
            return ExitCode::FAILURE;
        }
    };
    // Absolute paths: the tasks run in other processes, on other nodes. A dry run creates
    // nothing, so the results folder may not exist yet.
    let abs = |p: &Path| -> Result<PathBuf, String> {
        let p = if a.dry_run {
            std::path::absolute(p)
        } else {
            std::fs::create_dir_all(p).and_then(|_| p.canonicalize())
        };
        p.map_err(|e| format!("{}: {e}", a.out.display()))
    };
    let (results_dir, cwd, jam_exe) = match (
        abs(a.out),
        std::env::current_dir().map_err(|e| e.to_string()),
        std::env::current_exe()
            .and_then(|p| p.canonicalize())
            .map_err(|e| e.to_string()),
    ) {
        (Ok(r), Ok(c), Ok(j)) => (r, c, j),
        (r, c, j) => {
            for e in [r.err(), c.err(), j.err()].into_iter().flatten() {
                eprintln!("error: {e}");
            }
            return ExitCode::FAILURE;
        }
    };
    // `#SBATCH` lines are split at white space: the folders written there must have none.
    for (what, p) in [
        ("the results folder", &results_dir),
        ("the current folder", &cwd),
    ] {
        if p.to_string_lossy().chars().any(char::is_whitespace) {
            eprintln!(
                "error: {what} {} has white space in its path, which #SBATCH lines cannot \
                 hold; use a folder without spaces",
                p.display()
            );
            return ExitCode::FAILURE;
        }
    }
    let plan_file = PlanFile::new(
        &planned,
        &results_dir,
        a.force,
        cwd,
        a.files,
        a.set,
        a.sweep,
        k,
    );
    // Two tasks must never write one run folder: runs still executing in an earlier
    // submission's job are not submitted again, and their consumers cannot be either.
    let live = live_runs(&plan_file, &results_dir);
    if !live.is_empty() {
        for (key, m) in &live {
            eprintln!("error: {key} is running ({m})");
        }
        eprintln!(
            "wait for these jobs to end (squeue) or cancel them (scancel), then submit again"
        );
        return ExitCode::FAILURE;
    }
    let up_to_date = plan_file.runs.len() - plan_file.submitted();
    if plan_file.submitted() == 0 {
        println!(
            "all {} runs are up to date in {}: nothing to submit (--force resubmits them)",
            plan_file.runs.len(),
            results_dir.display()
        );
        if a.dry_run {
            return ExitCode::SUCCESS;
        }
        return collect(&results_dir);
    }
    let opts = SlurmOptions {
        partition,
        time,
        runs_per_task: k,
        sbatch_args,
        jam_exe,
    };
    if let Err(e) = opts
        .check()
        .and_then(|()| check_plan_words(&plan_file, &results_dir))
    {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let sub = Submission::new(plan_file, &results_dir, &opts);
    if a.dry_run {
        print!("{}", sub.dry_run_text());
        return ExitCode::SUCCESS;
    }
    match sub.submit() {
        Ok(ids) => {
            println!("plan file: {}", sub.plan_path.display());
            println!(
                "{} runs submitted, {up_to_date} up to date (not submitted)",
                sub.plan.submitted()
            );
            for (j, id) in sub.jobs.iter().zip(&ids) {
                match j.level {
                    Some(l) => println!(
                        "level {l}: job {id} ({} array tasks, {} runs){}",
                        j.tasks,
                        j.runs,
                        if l == sub.jobs[0].level.unwrap_or(0) {
                            String::new()
                        } else {
                            " after the level below".into()
                        }
                    ),
                    None => println!("collect: job {id} (jam collect, after every level)"),
                }
            }
            println!("watch: squeue -j {}", ids.join(","));
            println!("       jam status {}", results_dir.display());
            println!(
                "logs:  {}",
                results_dir.join(PLAN_DIR).join("logs").display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `jam run --only-task <plan>:<level>:<task>`: one array task executes its slice of the plan.
/// Exit 0 when every run of the slice ended (done, up to date or failed with its `run.toml`:
/// the next level then still runs the consumers of the producers that completed, as a local
/// `jam run` does); 1 when the task could not start; 130 when runs were interrupted.
pub fn task(a: &RunArgs<'_>, only_task: &str, jobs: usize) -> ExitCode {
    let spec = match TaskSpec::parse(only_task) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let runs = match task_runs(&spec, a.files, a.set, a.sweep, a.overrides, a.out) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let force = PlanFile::read(&spec.plan).map(|p| p.force).unwrap_or(false);
    let opts = BatchOptions {
        results_dir: a.out.to_path_buf(),
        overrides: a.overrides.clone(),
        force: force || a.force,
        jobs: jobs.max(1),
        echo: true,
        wait: false,
        checkpoint_every: Some(crate::run::progress_checkpoint::DEFAULT_CHECKPOINT_INTERVAL),
    };
    let results = execute_task(&runs, &opts, &NoProgress, &AtomicBool::new(false));
    let mut interrupted = false;
    for (r, o) in &results {
        let key = format!("{}/{}", r.experiment, r.run.id);
        match o {
            Outcome::Failed(m) => eprintln!("failed: {key}: {m}"),
            Outcome::Interrupted(m) => {
                interrupted = true;
                eprintln!("interrupted: {key}: {m}");
            }
            o => println!("{key}: {}", o.describe()),
        }
    }
    if interrupted {
        ExitCode::from(EXIT_INTERRUPTED)
    } else {
        ExitCode::SUCCESS
    }
}

/// `jam collect DIR`: rebuilds every experiment's summary from its finished run folders.
pub fn collect(dir: &Path) -> ExitCode {
    match crate::batch::collect::collect(dir) {
        Ok(tables) => {
            for (exp, table) in tables {
                println!("{exp}:\n{table}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
