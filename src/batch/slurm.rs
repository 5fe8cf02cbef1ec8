//! The Slurm executor: a plan handed to Slurm as one job array per dependency level, and the
//! array task that executes its slice of the plan.
//!
//! Owns: the scripts, the sbatch command lines, the submission and the task's selection of its
//! runs. May not touch: planning ([`super::plan`]), the runs ([`super::execute_plan_with`]),
//! the tables ([`super::collect`]). There is no state besides the results folder: the plan
//! file, the scripts, Slurm's logs and the runs' folders all live under it.

use super::plan_file::{PlanFile, TaskSpec, PLAN_DIR};
use super::running::{MarkingProgress, RunningMarker};
use super::status::{verdict, Verdict};
use super::{execute_plan_with, is_up_to_date, BatchOptions, Outcome, PlannedRun};
use crate::program::Overrides;
use crate::run::progress::Progress;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

/// What `--executor slurm` was given besides the plan.
///
/// `jam run FILE… --executor slurm` plans as a local `jam run` does, writes the
/// [`PlanFile`], then for each dependency level with runs to execute writes an sbatch script
/// into `DIR/.jam-plan/` and submits it as `sbatch --parsable --array=0-(T-1)`, T = ⌈runs / K⌉.
/// Level L+1 waits on level L (`--dependency=afterok:<job>`, `--kill-on-invalid-dep=yes`); a
/// last job runs `jam collect DIR` once every level has ended (`afterany` on all of them, so
/// that the summary of what completed is written even when a task failed or was cancelled).
/// Each array task runs `jam run <same files and overrides> --out DIR --jobs $CPUS
/// --only-task <plan>:<level>:$SLURM_ARRAY_TASK_ID` with `RAYON_NUM_THREADS=$CPUS`
/// (`SLURM_CPUS_PER_TASK`, 1 when unset).
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// `--partition`: the partition of every job (Slurm's default partition when `None`).
    pub partition: Option<String>,
    /// `--time`: the time limit of each array task (`HH:MM:SS`, `D-HH`, …; Slurm's syntax).
    pub time: Option<String>,
    /// `--runs-per-task`: runs one array task executes one after the other (K ≥ 1).
    pub runs_per_task: usize,
    /// `--sbatch-arg`: further options, each written as a `#SBATCH` line of every script
    /// (e.g. `--cpus-per-task=4`, `--account=grains`).
    pub sbatch_args: Vec<String>,
    /// The `jam` binary the tasks run (an absolute path).
    pub jam_exe: PathBuf,
}

/// One job to submit: its script and its sbatch command line.
#[derive(Clone, Debug)]
pub struct JobScript {
    /// The dependency level, or `None` for the final `jam collect` job.
    pub level: Option<usize>,
    /// Array tasks (1 for the collect job).
    pub tasks: usize,
    /// Runs it executes (0 for the collect job).
    pub runs: usize,
    /// Where the script is written.
    pub path: PathBuf,
    /// The script.
    pub text: String,
}

/// A campaign ready to submit (or to print, for `--dry-run`).
#[derive(Clone, Debug)]
pub struct Submission {
    /// The plan.
    pub plan: PlanFile,
    /// Where the plan file goes.
    pub plan_path: PathBuf,
    /// The results folder, absolute.
    pub results_dir: PathBuf,
    /// One job per level with runs to execute, in order, then the collect job.
    pub jobs: Vec<JobScript>,
}

/// Quotes a word for a POSIX shell (single quotes; a `'` inside becomes `'\''`).
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=,+:@%".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The stem of the plan file's name (`<unix s>-<hash>`), used to name its scripts and logs.
fn plan_stem(plan_path: &Path) -> String {
    plan_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "plan".into())
}

impl Submission {
    /// The scripts of `plan` for a results folder `results_dir` (absolute).
    pub fn new(plan: PlanFile, results_dir: &Path, opts: &SlurmOptions) -> Submission {
        let plan_path = plan.path_in(results_dir);
        let stem = plan_stem(&plan_path);
        let dir = results_dir.join(PLAN_DIR);
        let mut jobs = Vec::new();
        for l in &plan.levels {
            let runs = l.tasks.iter().map(Vec::len).sum();
            let mut text = header(
                &plan,
                opts,
                &format!("jam-L{}", l.level),
                &format!("{}/logs/{stem}-L{}-%A_%a.out", slurm_literal(&dir), l.level),
            );
            text.insert_str(
                text.find('\n').map_or(0, |i| i + 1),
                &format!(
                    "# jam: level {} of plan {}: {runs} runs in {} array tasks of at most {} runs\n",
                    l.level,
                    plan_path.display(),
                    l.tasks.len(),
                    plan.runs_per_task
                ),
            );
            let mut cmd = vec![sh_quote(&opts.jam_exe.to_string_lossy()), "run".into()];
            cmd.extend(plan.files.iter().map(|f| sh_quote(&f.to_string_lossy())));
            for s in &plan.set {
                cmd.push("--set".into());
                cmd.push(sh_quote(s));
            }
            for s in &plan.sweep {
                cmd.push("--sweep".into());
                cmd.push(sh_quote(s));
            }
            cmd.push("--out".into());
            cmd.push(sh_quote(&results_dir.to_string_lossy()));
            cmd.push("--jobs".into());
            cmd.push("\"$cpus\"".into());
            cmd.push("--only-task".into());
            // `<plan>:<level>:` then the task index (TaskSpec's syntax).
            let spec = format!("{}:{}:", plan_path.display(), l.level);
            cmd.push(format!(
                "{}\"${{SLURM_ARRAY_TASK_ID:?not a Slurm array task}}\"",
                sh_quote(&spec)
            ));
            text.push_str(
                "cpus=\"${SLURM_CPUS_PER_TASK:-1}\"\n\
                 export RAYON_NUM_THREADS=\"$cpus\"\n",
            );
            text.push_str(&format!("exec {}\n", cmd.join(" ")));
            jobs.push(JobScript {
                level: Some(l.level),
                tasks: l.tasks.len(),
                runs,
                path: dir.join(format!("{stem}-L{}.sbatch", l.level)),
                text,
            });
        }
        if !jobs.is_empty() {
            let mut text = header(
                &plan,
                opts,
                "jam-collect",
                &format!("{}/logs/{stem}-collect-%j.out", slurm_literal(&dir)),
            );
            text.push_str(&format!(
                "exec {} collect {}\n",
                sh_quote(&opts.jam_exe.to_string_lossy()),
                sh_quote(&results_dir.to_string_lossy())
            ));
            jobs.push(JobScript {
                level: None,
                tasks: 1,
                runs: 0,
                path: dir.join(format!("{stem}-collect.sbatch")),
                text,
            });
        }
        Submission {
            plan,
            plan_path,
            results_dir: results_dir.to_path_buf(),
            jobs,
        }
    }

    /// The sbatch command line of job `i`, given the ids of the jobs before it (`None`: a
    /// placeholder `$JOB_<i>` as `--dry-run` prints it).
    pub fn command(&self, i: usize, ids: Option<&[String]>) -> Vec<String> {
        let id = |j: usize| match ids {
            Some(ids) => ids[j].clone(),
            None => format!("$JOB_{j}"),
        };
        let job = &self.jobs[i];
        let mut c = vec!["sbatch".to_string(), "--parsable".to_string()];
        match job.level {
            Some(_) => {
                c.push(format!("--array=0-{}", job.tasks.saturating_sub(1)));
                if i > 0 {
                    c.push(format!("--dependency=afterok:{}", id(i - 1)));
                    c.push("--kill-on-invalid-dep=yes".into());
                }
            }
            None => {
                let all: Vec<String> = (0..i).map(id).collect();
                c.push(format!("--dependency=afterany:{}", all.join(":")));
            }
        }
        c.push(job.path.to_string_lossy().into_owned());
        c
    }

    /// What `--dry-run` prints: the plan, then each script and its command line.
    pub fn dry_run_text(&self) -> String {
        let mut s = format!(
            "plan: {} runs, {} to submit, {} up to date; plan file {} (not written)\n",
            self.plan.runs.len(),
            self.plan.submitted(),
            self.plan.runs.len() - self.plan.submitted(),
            self.plan_path.display()
        );
        for (i, j) in self.jobs.iter().enumerate() {
            s.push_str(&format!("\n# {} (not written)\n", j.path.display()));
            s.push_str(&j.text);
            s.push_str(&format!(
                "# JOB_{i}=$({})\n",
                self.command(i, None)
                    .iter()
                    .map(|w| if w.contains("$JOB_") {
                        format!("\"{w}\"")
                    } else {
                        sh_quote(w)
                    })
                    .collect::<Vec<_>>()
                    .join(" ")
            ));
        }
        s
    }

    /// Writes the plan file and the scripts, then submits the jobs in order; returns their
    /// ids. When a submission fails, the error names the jobs already submitted.
    pub fn submit(&self) -> Result<Vec<String>, String> {
        let written = self.plan.write(&self.results_dir)?;
        if written != self.plan_path {
            return Err(format!(
                "plan file written to {} instead of {}",
                written.display(),
                self.plan_path.display()
            ));
        }
        let logs = self.results_dir.join(PLAN_DIR).join("logs");
        std::fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
        for j in &self.jobs {
            crate::output::atomic::write_atomic(&j.path, j.text.as_bytes())
                .map_err(|e| e.to_string())?;
        }
        let mut ids: Vec<String> = Vec::new();
        for i in 0..self.jobs.len() {
            let cmd = self.command(i, Some(&ids));
            match sbatch(&cmd) {
                Ok(id) => ids.push(id),
                Err(e) => {
                    let already = if ids.is_empty() {
                        String::new()
                    } else {
                        format!(
                            "; jobs already submitted: {} (scancel {} cancels them)",
                            ids.join(", "),
                            ids.join(" ")
                        )
                    };
                    return Err(format!("{e}{already}"));
                }
            }
        }
        Ok(ids)
    }
}

impl SlurmOptions {
    /// Refuses what would change the scripts' meaning: a control character (a newline would
    /// end a `#SBATCH` line and start a shell line) in any field, white space or `%` (a Slurm
    /// file pattern) in `--partition` and `--time`, and an `--sbatch-arg` that is not an
    /// option. An `--sbatch-arg` is Slurm's own syntax and is written as given, its `%`
    /// patterns (`--error=e-%j.out`) included.
    pub fn check(&self) -> Result<(), String> {
        for (flag, v) in [("--partition", &self.partition), ("--time", &self.time)] {
            let Some(v) = v else { continue };
            if let Some(c) = v
                .chars()
                .find(|c| c.is_control() || c.is_whitespace() || *c == '%')
            {
                return Err(format!(
                    "{flag} {}: {} is not allowed there (it would change the #SBATCH lines \
                     of the scripts)",
                    escape_controls(v),
                    describe_char(c)
                ));
            }
        }
        for a in &self.sbatch_args {
            if let Some(c) = a.chars().find(|c| c.is_control()) {
                return Err(format!(
                    "--sbatch-arg {}: {} is not allowed (a #SBATCH line ends at a newline, and \
                     what follows would run as a shell command)",
                    escape_controls(a),
                    describe_char(c)
                ));
            }
            if !a.starts_with('-') {
                return Err(format!(
                    "--sbatch-arg {}: an sbatch option starts with '-', e.g. \
                     --sbatch-arg=--account=grains",
                    escape_controls(a)
                ));
            }
        }
        Ok(())
    }
}

/// Refuses a control character in the files, overrides and folders a plan writes into its
/// scripts (they are quoted for the shell, but a newline would still end a comment or a
/// `#SBATCH` line), and `%` in the working folder (`#SBATCH --chdir`).
pub fn check_plan_words(plan: &PlanFile, results_dir: &Path) -> Result<(), String> {
    let mut words: Vec<(&str, String)> = vec![
        (
            "the results folder",
            results_dir.to_string_lossy().into_owned(),
        ),
        (
            "the current folder",
            plan.cwd.to_string_lossy().into_owned(),
        ),
    ];
    words.extend(
        plan.files
            .iter()
            .map(|f| ("the file", f.to_string_lossy().into_owned())),
    );
    words.extend(plan.set.iter().map(|s| ("--set", s.clone())));
    words.extend(plan.sweep.iter().map(|s| ("--sweep", s.clone())));
    for (what, w) in &words {
        if let Some(c) = w.chars().find(|c| c.is_control()) {
            return Err(format!(
                "{what} {} holds {}, which a Slurm script cannot carry safely",
                escape_controls(w),
                describe_char(c)
            ));
        }
    }
    if plan.cwd.to_string_lossy().contains('%') {
        return Err(format!(
            "the current folder {} has a '%' in its path, which Slurm would read as a file \
             pattern in #SBATCH --chdir; submit from a folder without one",
            plan.cwd.display()
        ));
    }
    Ok(())
}

/// `s` with every control character written as an escape (`\n`, `\u{1b}`), for messages.
pub fn escape_controls(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

fn describe_char(c: char) -> String {
    if c.is_control() {
        format!("the control character {}", c.escape_default())
    } else if c.is_whitespace() {
        "white space".into()
    } else {
        format!("'{c}'")
    }
}

/// A path as Slurm's `--output` takes it: `%` written `%%`, so that only the patterns jam
/// adds itself (`%A`, `%a`, `%j`) are expanded.
fn slurm_literal(p: &Path) -> String {
    p.to_string_lossy().replace('%', "%%")
}

/// The first lines of every script: shebang, job name, log file, folder, partition, time,
/// the extra arguments, `set -eu`.
fn header(plan: &PlanFile, opts: &SlurmOptions, name: &str, log: &str) -> String {
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!("#SBATCH --job-name={name}\n"));
    s.push_str(&format!("#SBATCH --output={log}\n"));
    s.push_str(&format!("#SBATCH --chdir={}\n", plan.cwd.display()));
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &opts.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    for a in &opts.sbatch_args {
        s.push_str(&format!("#SBATCH {a}\n"));
    }
    s.push_str("set -eu\n");
    s
}

/// Runs one `sbatch --parsable …` command line; returns the job id it printed.
fn sbatch(cmd: &[String]) -> Result<String, String> {
    let out = Command::new(&cmd[0])
        .args(&cmd[1..])
        .output()
        .map_err(|e| format!("cannot run {}: {e} (is this a Slurm login node?)", cmd[0]))?;
    if !out.status.success() {
        return Err(format!(
            "{} failed ({}): {}",
            cmd.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    parse_job_id(&String::from_utf8_lossy(&out.stdout))
        .ok_or_else(|| format!("{}: no job id in {:?}", cmd.join(" "), out.stdout))
}

/// The runs of `plan` that a job of an earlier submission is executing or will execute: their
/// folder holds a `.running` marker whose job `squeue` lists as pending or running. Each comes
/// with its marker's description. When `squeue` cannot be asked, none (the marker may be
/// stale after a node failure; a live duplicate is then what the user sees in `squeue`).
pub fn live_runs(plan: &PlanFile, results_dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for e in plan.runs.iter().filter(|e| e.submitted) {
        let Some(Ok(m)) = RunningMarker::read(&results_dir.join(e.key())) else {
            continue;
        };
        let Ok(o) = Command::new("squeue")
            .args(["-h", "-o", "%T", "-j", &m.job])
            .output()
        else {
            continue;
        };
        let states = String::from_utf8_lossy(&o.stdout);
        if o.status.success()
            && states
                .lines()
                .any(|s| ["PENDING", "RUNNING", "CONFIGURING", "COMPLETING"].contains(&s.trim()))
        {
            out.push((e.key(), m.describe()));
        }
    }
    out
}

/// The job id of `sbatch --parsable`'s output: `<id>` or `<id>;<cluster>`.
pub fn parse_job_id(stdout: &str) -> Option<String> {
    let id = stdout.trim().split(';').next()?.trim();
    (!id.is_empty() && id.chars().all(|c| c.is_ascii_digit())).then(|| id.to_string())
}

/// The runs an array task executes, and those it cannot (a producer that did not complete),
/// each with the reason.
pub struct TaskRuns {
    /// The runs to execute.
    pub runnable: Vec<PlannedRun>,
    /// Runs whose producer's save is not there: they fail without running, as in a local
    /// `jam run`.
    pub blocked: Vec<(PlannedRun, String)>,
}

/// Selects the runs of task `spec` from a fresh plan of `files` and `overrides`, after
/// checking that the command line is the plan file's and every input hash is unchanged.
pub fn task_runs(
    spec: &TaskSpec,
    files: &[PathBuf],
    set: &[String],
    sweep: &[String],
    overrides: &Overrides,
    results_dir: &Path,
) -> Result<TaskRuns, String> {
    let plan = PlanFile::read(&spec.plan)?;
    if plan.files != files || plan.set != set || plan.sweep != sweep {
        return Err(format!(
            "--only-task {}: the command line's files and overrides are not the plan file's \
             (plan: files {:?}, --set {:?}, --sweep {:?})",
            spec.render(),
            plan.files,
            plan.set,
            plan.sweep
        ));
    }
    let planned = super::plan(files, overrides).map_err(|e| e.message)?;
    let mine = plan.select(spec.level, spec.index, &planned)?;
    let mut runnable = Vec::new();
    let mut blocked = Vec::new();
    for r in mine {
        let producer = r.run.depends_on.as_ref().and_then(|d| {
            let exp = crate::run::experiment_stem(&d.file);
            planned
                .iter()
                .find(|p| p.experiment == exp && p.run.id == d.run_id)
        });
        match producer {
            Some(p) if !is_up_to_date(results_dir, p) => {
                let why = match verdict(results_dir, p) {
                    Verdict::Rerun(why) => why,
                    Verdict::UpToDate => "not up to date".into(),
                };
                blocked.push((
                    r.clone(),
                    format!(
                        "its sample comes from run {} of {}, which did not complete ({why})",
                        p.run.id, p.experiment
                    ),
                ));
            }
            _ => runnable.push(r),
        }
    }
    Ok(TaskRuns { runnable, blocked })
}

/// Executes a task's runnable runs (a `.running` marker in each run folder while it runs);
/// the blocked runs come back failed with their reason, as a local `jam run` reports them.
pub fn execute_task(
    runs: &TaskRuns,
    opts: &BatchOptions,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Vec<(PlannedRun, Outcome)> {
    let marking = MarkingProgress {
        inner: progress,
        results_dir: opts.results_dir.clone(),
    };
    let mut out: Vec<(PlannedRun, Outcome)> = runs
        .blocked
        .iter()
        .map(|(r, why)| (r.clone(), Outcome::Failed(why.clone())))
        .collect();
    out.extend(execute_plan_with(&runs.runnable, opts, &marking, stop));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_quoting_keeps_plain_words_and_quotes_the_rest() {
        assert_eq!(sh_quote("tests/batch/sweep.jam"), "tests/batch/sweep.jam");
        assert_eq!(sh_quote("friction=[0,0.2]"), "'friction=[0,0.2]'");
        assert_eq!(sh_quote("it's"), r"'it'\''s'");
        assert_eq!(sh_quote(""), "''");
    }

    #[test]
    fn job_ids_of_parsable_output() {
        assert_eq!(parse_job_id("1234\n").as_deref(), Some("1234"));
        assert_eq!(parse_job_id("77;cluster\n").as_deref(), Some("77"));
        assert_eq!(parse_job_id("Submitted batch job 5\n"), None);
        assert_eq!(parse_job_id(""), None);
    }
}
