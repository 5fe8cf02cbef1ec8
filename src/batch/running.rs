//! The `.running` marker: a small file a run folder holds while a run executes in a scheduler's
//! task, so that `jam status` can say which runs of a campaign are running (and where) by
//! reading the output folder only.
//!
//! The task writes `<run>/.running` (job id, host, process id, start time) just before the run
//! starts and removes it when the run ends, whatever the outcome. A task killed by the
//! scheduler (cancelled, out of time, node lost) leaves its marker behind and no `run.toml`:
//! `jam status` reports such a marker as stale when it can tell (same host, the process is
//! gone), and a resubmission runs the run again and removes the marker at its end.
//!
//! Owns: the marker's format and its lifetime around a run ([`MarkingProgress`]). May not
//! touch: the run folder's other files.

use crate::run::progress::{Progress, RunProgress};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The marker's file name inside a run folder.
pub const MARKER: &str = ".running";

/// What a `.running` marker says.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningMarker {
    /// The scheduler's job id (`<array job>_<task>` for an array task), or `local`.
    pub job: String,
    /// The host the run executes on.
    pub host: String,
    /// The process id of the `jam` executing it.
    pub pid: u32,
    /// When the run started (seconds since the Unix epoch).
    pub started_unix_s: u64,
}

impl RunningMarker {
    /// A marker for a run starting now in this process, with the job id Slurm gives the task
    /// (`SLURM_ARRAY_JOB_ID`_`SLURM_ARRAY_TASK_ID`, else `SLURM_JOB_ID`, else `local`).
    pub fn now() -> RunningMarker {
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        let job = match (var("SLURM_ARRAY_JOB_ID"), var("SLURM_ARRAY_TASK_ID")) {
            (Some(a), Some(t)) => format!("{a}_{t}"),
            _ => var("SLURM_JOB_ID").unwrap_or_else(|| "local".into()),
        };
        RunningMarker {
            job,
            host: hostname(),
            pid: std::process::id(),
            started_unix_s: super::plan_file::now_unix_s(),
        }
    }

    /// Writes the marker into `run_dir` (created if needed).
    pub fn write(&self, run_dir: &Path) -> Result<(), String> {
        std::fs::create_dir_all(run_dir).map_err(|e| format!("{}: {e}", run_dir.display()))?;
        let text = toml::to_string(self).map_err(|e| e.to_string())?;
        crate::output::atomic::write_atomic(run_dir.join(MARKER), text.as_bytes())
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// Reads the marker of `run_dir`, if there is one.
    pub fn read(run_dir: &Path) -> Option<Result<RunningMarker, String>> {
        let path = run_dir.join(MARKER);
        let text = std::fs::read_to_string(&path).ok()?;
        Some(toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display())))
    }

    /// Removes the marker of `run_dir` (no error when there is none).
    pub fn remove(run_dir: &Path) {
        let _ = std::fs::remove_file(run_dir.join(MARKER));
    }

    /// Whether the marker certainly belongs to no live process: it was written on this host
    /// and its process is gone. On another host nothing is certain (false).
    pub fn is_stale_here(&self) -> bool {
        self.host == hostname() && !Path::new(&format!("/proc/{}", self.pid)).exists()
    }

    /// `job 12_3 on node1, pid 456, started 40 s ago`.
    pub fn describe(&self) -> String {
        let age = super::plan_file::now_unix_s().saturating_sub(self.started_unix_s);
        format!(
            "job {} on {}, pid {}, started {age} s ago",
            self.job, self.host, self.pid
        )
    }
}

/// This machine's host name (from the kernel, else `$HOSTNAME`, else `unknown`).
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// A [`Progress`] that writes the marker of each run as it starts and removes it as it ends,
/// passing every report on to `inner`.
pub struct MarkingProgress<'a> {
    /// The display the reports go on to.
    pub inner: &'a dyn Progress,
    /// The results folder; a run's key `<experiment>/<run id>` is its folder below it.
    pub results_dir: PathBuf,
}

impl Progress for MarkingProgress<'_> {
    fn batch_started(&self, total: usize) {
        self.inner.batch_started(total);
    }
    fn run_started(&self, key: &str) {
        if let Err(e) = RunningMarker::now().write(&self.results_dir.join(key)) {
            eprintln!("warning: {key}: no .running marker: {e}");
        }
        self.inner.run_started(key);
    }
    fn update(&self, key: &str, p: &RunProgress) {
        self.inner.update(key, p);
    }
    fn run_finished(&self, key: &str, how: &str) {
        RunningMarker::remove(&self.results_dir.join(key));
        self.inner.run_finished(key, how);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::progress::NoProgress;

    #[test]
    fn a_marker_lives_exactly_from_run_start_to_run_end() {
        let dir = std::env::temp_dir().join(format!("jam-marker-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let p = MarkingProgress {
            inner: &NoProgress,
            results_dir: dir.clone(),
        };
        let run = dir.join("exp/seed=1");
        assert!(RunningMarker::read(&run).is_none());
        p.run_started("exp/seed=1");
        let m = RunningMarker::read(&run)
            .expect("marker")
            .expect("readable");
        assert_eq!(m.pid, std::process::id());
        assert_eq!(m.host, hostname());
        // This process is alive: the marker is not stale.
        assert!(!m.is_stale_here());
        p.run_finished("exp/seed=1", "done");
        assert!(RunningMarker::read(&run).is_none());
        // A marker of a process that is gone (pid beyond the kernel's maximum) is stale here.
        let dead = RunningMarker { pid: u32::MAX, ..m };
        assert!(dead.is_stale_here());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
