//! `jam status`: what a results folder holds (done / running / failed / incomplete runs) and,
//! against a plan, which planned runs are missing and why a run would rerun. A folder with a
//! plan file (`.jam-plan/`, written by `jam run --executor slurm`) is a campaign: its planned
//! runs that have no folder yet are listed as missing, with a count of every state.
//!
//! Owns: reading run folders' manifests and `.running` markers and comparing them with a plan,
//! and the caching rule ([`verdict`]: status, input hash, jam version, the files `run.toml`
//! lists). May not touch: the runs themselves (it only reads `run.toml`, the files it lists,
//! `.running`, whether a progress checkpoint is there, and the plan file).

use super::plan_file::PlanFile;
use super::running::RunningMarker;
use super::PlannedRun;
use crate::output::checksum::verify_all;
use crate::output::manifest::{Manifest, RunStatus};
use crate::output::JAM_VERSION;
use std::path::{Path, PathBuf};

/// The state of one run folder.
#[derive(Clone, Debug, PartialEq)]
pub enum FolderState {
    /// `run.toml` says completed (the message holds warnings, e.g. a stage ended on its bound).
    Done(Option<String>),
    /// `run.toml` says failed or stopped, with its message.
    Failed(String),
    /// No `run.toml` and a `.running` marker: a scheduler's task is executing it (job, host,
    /// pid, when it started).
    Running(String),
    /// No `run.toml` (the run was interrupted), or one that cannot be read.
    Incomplete(String),
}

/// One run folder found under `DIR/<experiment>/<run_id>`.
#[derive(Clone, Debug, PartialEq)]
pub struct FoundRun {
    /// The experiment folder's name.
    pub experiment: String,
    /// The run folder's name.
    pub run_id: String,
    /// Its folder.
    pub dir: PathBuf,
    /// What its manifest says.
    pub state: FolderState,
}

/// Every run folder under `results_dir`, sorted by experiment and run id. A folder counts as
/// a run folder when it holds `run.toml`, `log.txt` (what a run writes first) or a `.running`
/// marker.
pub fn scan(results_dir: &Path) -> Result<Vec<FoundRun>, String> {
    let mut found = Vec::new();
    let experiments =
        std::fs::read_dir(results_dir).map_err(|e| format!("{}: {e}", results_dir.display()))?;
    let mut exp_dirs: Vec<PathBuf> = experiments
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    exp_dirs.sort();
    for exp in exp_dirs {
        let Ok(entries) = std::fs::read_dir(&exp) else {
            continue;
        };
        let mut run_dirs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .filter(|p| {
                p.join("run.toml").exists()
                    || p.join("log.txt").exists()
                    || p.join(super::running::MARKER).exists()
            })
            .collect();
        run_dirs.sort();
        for dir in run_dirs {
            found.push(FoundRun {
                experiment: file_name(&exp),
                run_id: file_name(&dir),
                state: folder_state(&dir),
                dir,
            });
        }
    }
    Ok(found)
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The state of a run folder from its `run.toml`, else its `.running` marker. A marker whose
/// process is certainly gone (same host, no such pid) is stale: the run is incomplete.
pub fn folder_state(dir: &Path) -> FolderState {
    let path = dir.join("run.toml");
    if !path.exists() {
        let resumes = if crate::run::progress_checkpoint::checkpoint_path(dir).exists() {
            "; a progress checkpoint is there, which the next run of the same input resumes from"
        } else {
            ""
        };
        return match RunningMarker::read(dir) {
            None => FolderState::Incomplete(format!("no run.toml: interrupted{resumes}")),
            Some(Err(e)) => FolderState::Incomplete(format!("unreadable marker: {e}")),
            Some(Ok(m)) if m.is_stale_here() => FolderState::Incomplete(format!(
                "no run.toml: interrupted (stale .running marker: {}; the process is gone)",
                m.describe()
            )),
            Some(Ok(m)) => FolderState::Running(m.describe()),
        };
    }
    match Manifest::read(&path) {
        Ok(m) => match m.status {
            RunStatus::Completed => match verify_all(dir, &m.files) {
                Ok(()) => FolderState::Done(m.message),
                Err(why) => FolderState::Incomplete(format!(
                    "run.toml says completed, but {why}: reruns next time"
                )),
            },
            RunStatus::Failed | RunStatus::Stopped => {
                FolderState::Failed(m.message.unwrap_or_else(|| "no message".into()))
            }
            RunStatus::Running => FolderState::Incomplete("run.toml says running".into()),
        },
        Err(e) => FolderState::Incomplete(format!("unreadable run.toml: {e}")),
    }
}

/// What `jam run` would do with a planned run.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Completed with the same input and jam version: not run again.
    UpToDate,
    /// Would run: the reason (never run, interrupted, failed before, input or version changed).
    Rerun(String),
}

/// Whether `jam run` would run `r` again, and why.
pub fn verdict(results_dir: &Path, r: &PlannedRun) -> Verdict {
    let dir = results_dir.join(&r.experiment).join(&r.run.id);
    if !dir.exists() {
        return Verdict::Rerun("missing: never run".into());
    }
    let path = dir.join("run.toml");
    if !path.exists() {
        return Verdict::Rerun("incomplete: no run.toml (interrupted)".into());
    }
    let m = match Manifest::read(&path) {
        Ok(m) => m,
        Err(e) => return Verdict::Rerun(format!("unreadable run.toml: {e}")),
    };
    if m.status != RunStatus::Completed {
        return Verdict::Rerun(format!(
            "failed before: {}",
            m.message.unwrap_or_else(|| "no message".into())
        ));
    }
    if m.jam_version != JAM_VERSION {
        return Verdict::Rerun(format!(
            "jam version changed ({} → {JAM_VERSION})",
            m.jam_version
        ));
    }
    if m.input_hash != r.input_hash {
        return Verdict::Rerun(format!(
            "input changed (its program, a producer's input, a file it reads, or the jam \
             build; hash {} → {})",
            short(&m.input_hash),
            short(&r.input_hash)
        ));
    }
    if let Err(why) = verify_all(&dir, &m.files) {
        return Verdict::Rerun(format!("outputs changed: {why}"));
    }
    Verdict::UpToDate
}

/// The first 16 digits of a hash, for messages.
fn short(h: &str) -> &str {
    h.get(..16).unwrap_or(h)
}

/// The lines of `jam status`: every run folder, then (with a plan) each planned run's verdict.
pub fn report(results_dir: &Path, plan: Option<&[PlannedRun]>) -> Result<Vec<String>, String> {
    let mut lines = Vec::new();
    let found = if results_dir.exists() {
        scan(results_dir)?
    } else {
        Vec::new()
    };
    for f in &found {
        let what = match &f.state {
            FolderState::Done(None) => "done".to_string(),
            FolderState::Done(Some(w)) => format!("done (warning: {w})"),
            FolderState::Failed(m) => format!("failed: {m}"),
            FolderState::Running(m) => format!("running: {m}"),
            FolderState::Incomplete(m) => format!("incomplete: {m}"),
        };
        lines.push(format!("{}/{}: {what}", f.experiment, f.run_id));
    }
    let campaign = PlanFile::latest(results_dir);
    if found.is_empty() && campaign.is_none() {
        lines.push(format!("{}: no runs", results_dir.display()));
    }
    if let Some((path, plan_file)) = &campaign {
        lines.extend(campaign_lines(path, plan_file, &found));
    }
    if let Some(plan) = plan {
        let mut rerun = 0;
        for r in plan {
            if let Verdict::Rerun(why) = verdict(results_dir, r) {
                rerun += 1;
                lines.push(format!("would run {}/{}: {why}", r.experiment, r.run.id));
            }
        }
        lines.push(format!(
            "plan: {} runs, {} up to date, {rerun} would run",
            plan.len(),
            plan.len() - rerun
        ));
    }
    Ok(lines)
}

/// The lines of a campaign: each run of the latest plan file without a folder (`missing`),
/// then the count of every state over the plan's runs.
fn campaign_lines(path: &Path, plan_file: &PlanFile, found: &[FoundRun]) -> Vec<String> {
    let mut lines = Vec::new();
    let (mut done, mut running, mut failed, mut incomplete, mut missing) = (0, 0, 0, 0, 0);
    for e in &plan_file.runs {
        match found
            .iter()
            .find(|f| f.experiment == e.experiment && f.run_id == e.run_id)
            .map(|f| &f.state)
        {
            Some(FolderState::Done(_)) => done += 1,
            Some(FolderState::Running(_)) => running += 1,
            Some(FolderState::Failed(_)) => failed += 1,
            Some(FolderState::Incomplete(_)) => incomplete += 1,
            None => {
                missing += 1;
                lines.push(format!("{}: missing: not started", e.key()));
            }
        }
    }
    lines.push(format!(
        "campaign {}: {} runs: {done} done, {running} running, {failed} failed, \
         {incomplete} incomplete, {missing} missing",
        path.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        plan_file.runs.len()
    ));
    lines
}
