//! One run: a compiled [`Run`] driven through the engine stage by stage into its folder of
//! outputs, with the criteria computed at every record and the tables written as it goes.
//!
//! Owns: the stage loop, the stop conditions and bounds, the record spacing, saves, resuming
//! from a progress checkpoint, and the conversion of program settings into engine ones. May
//! not touch: planning, scheduling or caching runs ([`crate::batch`]), computing criteria
//! ([`crate::criteria`]) or file formats ([`crate::output`]).

pub mod build_engine;
mod convert;
pub mod dump;
pub mod fire_stage;
pub mod folder;
mod instant_stage;
mod jam_watch;
pub mod log;
pub mod progress;
pub mod progress_checkpoint;
mod progress_report;
mod quantity;
mod record;
mod record_spacing;
mod resume;
mod runner;
pub mod settle;
mod stage_clock;
mod stage_loop;
mod stop;

pub use build_engine::build_engine;
pub use folder::{experiment_stem, save_path};

use crate::criteria::detect::Transition;
use crate::output::layout::RunFolder;
use crate::output::manifest::{Manifest, RunStatus};
use crate::program::{self, Run, SampleSpec};
use log::RunLog;
use progress::{NoProgress, Progress};
use runner::Runner;
use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// What a run reports to and listens to while it runs: the progress display and the stop flag
/// (set by the Ctrl-C handler).
#[derive(Clone, Copy)]
pub struct RunHooks<'a> {
    /// Where progress goes (at most every [`progress::UPDATE_INTERVAL_S`]).
    pub progress: &'a dyn Progress,
    /// The run stops, interrupted, soon after this becomes true (checked every
    /// thousand steps of a stage).
    pub stop: &'a AtomicBool,
    /// The run's name on the display: `<experiment>/<run id>`.
    pub key: &'a str,
}

static NEVER_STOP: AtomicBool = AtomicBool::new(false);

impl RunHooks<'static> {
    /// No display, no stop flag.
    pub fn none() -> RunHooks<'static> {
        RunHooks {
            progress: &NoProgress,
            stop: &NEVER_STOP,
            key: "",
        }
    }
}

/// Where a run writes and what it is called.
#[derive(Clone, Debug)]
pub struct RunTarget {
    /// The results folder (`results/` by default).
    pub results_dir: PathBuf,
    /// The experiment's name in the layout: the `.jam` file's stem.
    pub experiment: String,
    /// Hash of the resolved input of this run (program of the run + jam version).
    pub input_hash: String,
    /// Print progress lines on stderr as well as into `log.txt`.
    pub echo: bool,
    /// Wall time between two progress checkpoints (`progress.ckpt`, from which a killed run
    /// resumes); `None`: none are written.
    pub checkpoint_every: Option<std::time::Duration>,
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// The run's id.
    pub run_id: String,
    /// Records written.
    pub records: usize,
    /// Integration steps taken.
    pub steps: u64,
    /// Particle-steps per second of wall time, the whole run.
    pub particle_steps_per_s: f64,
    /// The transitions detected.
    pub transitions: Vec<Transition>,
    /// Warnings the run logged (stages that ended on their bound).
    pub warnings: Vec<String>,
}

/// Why a run failed.
#[derive(Clone, Debug)]
pub struct RunError {
    /// The message, naming the stage and the cause.
    pub message: String,
    /// The run was stopped by the stop flag (Ctrl-C), not by a fault: it left no `run.toml`
    /// and reruns next time.
    pub interrupted: bool,
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for RunError {}

pub(crate) fn err(message: impl Into<String>) -> RunError {
    RunError {
        message: message.into(),
        interrupted: false,
    }
}

/// Runs `run` of `program` into `<results>/<experiment>/<run id>/`; the manifest (`run.toml`)
/// is written last, with status `completed` or `failed`. A run stopped by `hooks.stop` returns
/// an error with `interrupted` set and writes no manifest (its folder is then recognisably
/// incomplete and the next `jam run` reruns it).
pub fn execute(
    program: &program::Program,
    run: &Run,
    target: &RunTarget,
    hooks: RunHooks<'_>,
) -> Result<RunReport, RunError> {
    let folder = RunFolder::create(&target.results_dir, &target.experiment, &run.id)
        .map_err(|e| err(e.to_string()))?;
    // A stale manifest of an earlier attempt must not make this one look finished, its
    // outputs must not outlive it if this one fails, and the temporary files of an attempt
    // that was killed are partial: all go.
    folder::remove_old_outputs(&folder)?;
    folder::remove_partial_files(&folder.dir);
    let log_path = folder.dir.join("log.txt");
    let log = RunLog::create(&log_path, &run.id, target.echo)
        .map_err(|e| err(format!("{}: {e}", log_path.display())))?;
    let manifest = new_manifest(run, target)?;
    let result = Runner::new(program, run, target, &folder, log, hooks).and_then(|mut r| {
        let out = r.run_all();
        r.log.line(&match &out {
            Ok(rep) => format!(
                "finished: {} records, {} steps, {:.3e} particle-steps/s",
                rep.records, rep.steps, rep.particle_steps_per_s
            ),
            Err(e) if e.interrupted => format!("INTERRUPTED: {e}; no run.toml, reruns next time"),
            Err(e) => format!("FAILED: {e}"),
        });
        out
    });
    if let Err(e) = &result {
        if e.interrupted {
            return result;
        }
    }
    finish_manifest(&folder, manifest, &result)?;
    result
}

/// The manifest of a run about to start (status `completed` until it fails).
fn new_manifest(run: &Run, target: &RunTarget) -> Result<Manifest, RunError> {
    let parameters = toml::Value::try_from(run).map_err(|e| err(format!("run.toml: {e}")))?;
    let seed = match &run.sample {
        SampleSpec::Generate { seed, .. } => *seed,
        _ => 0,
    };
    Ok(Manifest::new(
        &run.id,
        &target.experiment,
        seed,
        &target.input_hash,
        parameters,
        RunStatus::Completed,
    ))
}

/// Writes the manifest of a finished run (completed or failed) with its files or its error,
/// after removing its progress checkpoint.
fn finish_manifest(
    folder: &RunFolder,
    mut manifest: Manifest,
    result: &Result<RunReport, RunError>,
) -> Result<(), RunError> {
    // A finished run (completed or failed) is not resumed: its progress checkpoint goes before
    // its manifest, so that no completed run leaves one.
    progress_checkpoint::remove(&folder.dir).map_err(err)?;
    if result.is_ok() {
        manifest.files = folder::output_records(folder).map_err(err)?;
    }
    match result {
        Ok(rep) if !rep.warnings.is_empty() => manifest.message = Some(rep.warnings.join("; ")),
        Ok(_) => {}
        Err(e) => {
            manifest.status = RunStatus::Failed;
            manifest.message = Some(e.message.clone());
        }
    }
    manifest
        .write(folder.manifest())
        .map_err(|e| err(e.to_string()))?;
    Ok(())
}
