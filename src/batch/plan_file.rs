//! The plan file of a campaign handed to a scheduler: `DIR/.jam-plan/<unix s>-<hash>.json`.
//!
//! It records what `jam run --executor slurm` planned (every run of the plan with its id,
//! experiment, input hash, dependency level and producer), the files and overrides to plan it
//! again, and how the runs to execute were cut into array tasks: level by level, `K` runs per
//! task. An array task reads it, plans the same files again and checks that every run of its
//! slice still has the input hash written here, so that a `.jam` file edited after the
//! submission is an error, not a silently different campaign.
//!
//! Owns: the plan file's format, its name, the slicing into tasks and the check of a task's
//! runs against a new plan. May not touch: planning itself ([`super::plan`]) or the caching
//! rule ([`super::is_up_to_date`]).

use super::{is_up_to_date, PlannedRun};
use crate::output::atomic::write_atomic;
use crate::output::JAM_VERSION;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The folder of the plan files inside a results folder.
pub const PLAN_DIR: &str = ".jam-plan";

/// Version of the plan file's format.
pub const PLAN_FORMAT: u32 = 1;

/// One run of the plan, as the plan file lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanEntry {
    /// The experiment (the `.jam` file's stem).
    pub experiment: String,
    /// The run's id (its folder's name).
    pub run_id: String,
    /// Hash of the resolved run and jam version ([`super::input_hash`]).
    pub input_hash: String,
    /// Dependency level: 0 for runs that start from a generated or read sample.
    pub level: usize,
    /// The producing run, `<experiment>/<run id>`, for a run that starts from a save.
    pub depends_on: Option<String>,
    /// Whether it is executed by this submission (false: it was up to date when planned).
    pub submitted: bool,
}

impl PlanEntry {
    /// `<experiment>/<run id>`: the run folder relative to the results folder.
    pub fn key(&self) -> String {
        format!("{}/{}", self.experiment, self.run_id)
    }
}

/// The array tasks of one dependency level: task `i` executes the runs `tasks[i]` (indices
/// into [`PlanFile::runs`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanLevel {
    /// The dependency level.
    pub level: usize,
    /// For each array task, the indices of its runs (at most `runs_per_task` of them).
    pub tasks: Vec<Vec<usize>>,
}

/// The contents of a plan file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    /// [`PLAN_FORMAT`].
    pub format: u32,
    /// The jam version that planned it; a task of another version refuses to run.
    pub jam_version: String,
    /// When it was written (seconds since the Unix epoch).
    pub created_unix_s: u64,
    /// The folder `jam run` was started in: the `.jam` paths below are relative to it, and
    /// the tasks run there.
    pub cwd: PathBuf,
    /// The `.jam` files named on the command line, as given.
    pub files: Vec<PathBuf>,
    /// The `--set key=value` overrides, as given.
    pub set: Vec<String>,
    /// The `--sweep key=list` overrides, as given.
    pub sweep: Vec<String>,
    /// Runs per array task (`--runs-per-task`, K).
    pub runs_per_task: usize,
    /// `--force`: the tasks rerun their runs even when they are up to date.
    pub force: bool,
    /// Every run of the plan, in plan order (producers first).
    pub runs: Vec<PlanEntry>,
    /// The levels with runs to execute, in order, each cut into array tasks.
    pub levels: Vec<PlanLevel>,
}

/// What a task of the command line names: `--only-task <plan file>:<level>:<task index>`.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSpec {
    /// The plan file.
    pub plan: PathBuf,
    /// The dependency level.
    pub level: usize,
    /// The array task's index within the level (`SLURM_ARRAY_TASK_ID`).
    pub index: usize,
}

impl TaskSpec {
    /// Parses `<plan file>:<level>:<index>` (the path may itself hold `:`).
    pub fn parse(text: &str) -> Result<TaskSpec, String> {
        let bad = || {
            format!("--only-task {text:?}: expected <plan file>:<level>:<task index>, e.g. DIR/.jam-plan/1700000000-ab12.json:0:3")
        };
        let (rest, index) = text.rsplit_once(':').ok_or_else(bad)?;
        let (plan, level) = rest.rsplit_once(':').ok_or_else(bad)?;
        if plan.is_empty() {
            return Err(bad());
        }
        Ok(TaskSpec {
            plan: PathBuf::from(plan),
            level: level.trim().parse().map_err(|_| bad())?,
            index: index.trim().parse().map_err(|_| bad())?,
        })
    }

    /// The text [`TaskSpec::parse`] reads.
    pub fn render(&self) -> String {
        format!("{}:{}:{}", self.plan.display(), self.level, self.index)
    }
}

/// Seconds since the Unix epoch, now.
pub fn now_unix_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

impl PlanFile {
    /// The plan file of `planned`: every run listed, the runs that are not up to date in
    /// `results_dir` (all of them with `force`) marked submitted and cut, level by level in
    /// plan order, into tasks of at most `runs_per_task` runs. `runs_per_task` 0 counts as 1.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        planned: &[PlannedRun],
        results_dir: &Path,
        force: bool,
        cwd: PathBuf,
        files: &[PathBuf],
        set: &[String],
        sweep: &[String],
        runs_per_task: usize,
    ) -> PlanFile {
        let k = runs_per_task.max(1);
        let runs: Vec<PlanEntry> = planned
            .iter()
            .map(|r| PlanEntry {
                experiment: r.experiment.clone(),
                run_id: r.run.id.clone(),
                input_hash: r.input_hash.clone(),
                level: r.level,
                depends_on: r
                    .run
                    .depends_on
                    .as_ref()
                    .map(|d| format!("{}/{}", crate::run::experiment_stem(&d.file), d.run_id)),
                submitted: force || !is_up_to_date(results_dir, r),
            })
            .collect();
        let mut plan = PlanFile {
            format: PLAN_FORMAT,
            jam_version: JAM_VERSION.to_string(),
            created_unix_s: now_unix_s(),
            cwd,
            files: files.to_vec(),
            set: set.to_vec(),
            sweep: sweep.to_vec(),
            runs_per_task: k,
            force,
            runs,
            levels: Vec::new(),
        };
        plan.slice();
        plan
    }

    /// Cuts the submitted runs, level by level in plan order, into tasks of at most
    /// `runs_per_task` runs.
    fn slice(&mut self) {
        let k = self.runs_per_task.max(1);
        let max_level = self.runs.iter().map(|r| r.level).max().unwrap_or(0);
        self.levels.clear();
        for level in 0..=max_level {
            let todo: Vec<usize> = (0..self.runs.len())
                .filter(|&i| self.runs[i].level == level && self.runs[i].submitted)
                .collect();
            if !todo.is_empty() {
                self.levels.push(PlanLevel {
                    level,
                    tasks: todo.chunks(k).map(<[usize]>::to_vec).collect(),
                });
            }
        }
    }

    /// Runs this submission executes.
    pub fn submitted(&self) -> usize {
        self.runs.iter().filter(|r| r.submitted).count()
    }

    /// The JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Where [`PlanFile::write`] puts it: `DIR/.jam-plan/<created, 10 digits>-<hash of the
    /// contents>.json`, so that names sort by time and two submissions never share a name.
    pub fn path_in(&self, results_dir: &Path) -> PathBuf {
        let hash = crate::program::source_hash(&self.to_json());
        results_dir
            .join(PLAN_DIR)
            .join(format!("{:010}-{}.json", self.created_unix_s, &hash[..8]))
    }

    /// Writes the plan file atomically into `DIR/.jam-plan/`; returns its path.
    pub fn write(&self, results_dir: &Path) -> Result<PathBuf, String> {
        let path = self.path_in(results_dir);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        write_atomic(&path, self.to_json().as_bytes()).map_err(|e| e.to_string())
    }

    /// Reads a plan file.
    pub fn read(path: &Path) -> Result<PlanFile, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let plan: PlanFile = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a jam plan file: {e}", path.display()))?;
        if plan.format != PLAN_FORMAT {
            return Err(format!(
                "{}: plan file format {} (this jam reads {PLAN_FORMAT})",
                path.display(),
                plan.format
            ));
        }
        Ok(plan)
    }

    /// The newest plan file of a results folder (by name, which starts with its time), if any.
    pub fn latest(results_dir: &Path) -> Option<(PathBuf, PlanFile)> {
        let entries = std::fs::read_dir(results_dir.join(PLAN_DIR)).ok()?;
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .filter(|p| {
                !p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
            })
            .collect();
        paths.sort();
        let path = paths.pop()?;
        let plan = PlanFile::read(&path).ok()?;
        Some((path, plan))
    }

    /// The runs of array task `index` of `level`.
    pub fn task(&self, level: usize, index: usize) -> Result<Vec<&PlanEntry>, String> {
        let l = self
            .levels
            .iter()
            .find(|l| l.level == level)
            .ok_or_else(|| format!("the plan has no runs to execute at level {level}"))?;
        let t = l.tasks.get(index).ok_or_else(|| {
            format!(
                "level {level} has {} array tasks; there is no task {index}",
                l.tasks.len()
            )
        })?;
        t.iter()
            .map(|&i| {
                self.runs
                    .get(i)
                    .ok_or_else(|| format!("plan file: run index {i} out of range"))
            })
            .collect()
    }

    /// The runs of a task taken from a fresh plan of the same files: each must be in `planned`
    /// with the input hash written in the plan file, and the jam version must be the one that
    /// planned. Any difference is an error that names the run (the files changed since the
    /// submission, or another jam binary runs the task).
    pub fn select(
        &self,
        level: usize,
        index: usize,
        planned: &[PlannedRun],
    ) -> Result<Vec<PlannedRun>, String> {
        if self.jam_version != JAM_VERSION {
            return Err(format!(
                "the plan was made by jam {} but this is jam {JAM_VERSION}: submit again",
                self.jam_version
            ));
        }
        let mut out = Vec::new();
        for e in self.task(level, index)? {
            let now = planned
                .iter()
                .find(|r| r.experiment == e.experiment && r.run.id == e.run_id)
                .ok_or_else(|| {
                    format!(
                        "run {} is in the plan file but no longer in the plan of {}: the .jam \
                         files changed since the submission; submit again",
                        e.key(),
                        self.files_text()
                    )
                })?;
            if now.input_hash != e.input_hash {
                return Err(format!(
                    "run {}: input hash {} now, {} when submitted: the .jam files (or the \
                     overrides) changed since the submission; submit again",
                    e.key(),
                    now.input_hash,
                    e.input_hash
                ));
            }
            out.push(now.clone());
        }
        Ok(out)
    }

    fn files_text(&self) -> String {
        self.files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_spec_round_trips_and_keeps_colons_in_the_path() {
        let s = TaskSpec::parse("/a:b/.jam-plan/1-x.json:2:17").unwrap();
        assert_eq!(s.plan, PathBuf::from("/a:b/.jam-plan/1-x.json"));
        assert_eq!((s.level, s.index), (2, 17));
        assert_eq!(TaskSpec::parse(&s.render()).unwrap(), s);
    }

    #[test]
    fn task_spec_rejects_what_is_not_path_level_index() {
        for bad in [
            "plan.json",
            "plan.json:1",
            "plan.json:x:1",
            ":1:2",
            "p:1:-1",
        ] {
            let e = TaskSpec::parse(bad).unwrap_err();
            assert!(e.contains("<plan file>:<level>:<task index>"), "{bad}: {e}");
        }
    }
}
