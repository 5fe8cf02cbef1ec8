//! One run: a compiled [`Run`] driven through the engine stage by stage, with the criteria
//! computed at every record and the tables written as it goes.
//!
//! Owns: the mapping from program stages to engine controls, the record rule, the evaluation of
//! stop conditions and bounds, saves, and the run folder's files. May not touch: physics (the
//! engine computes it, the criteria read it) or file formats (that is [`crate::output`]).

use super::dump::Dumper;
use super::log::RunLog;
use super::progress::{fraction_towards, NoProgress, Progress, RunProgress, UPDATE_INTERVAL_S};
use super::progress_checkpoint::{
    self as progress_ckpt, CheckpointClock, Found, StageProgress, WatchCounters,
};
use super::settle::{is_settle_quantity, slowest_period_steps, RestAction, RestTest, SettleWatch};
use crate::criteria::detect::{detect_run, split_stages, DetectConfig, PressureScale, Transition};
use crate::criteria::inertial::{mass_median_diameter_m, RateMeasure};
use crate::criteria::quantities::{compute_row, CyclicClock, RowContext};
use crate::criteria::series::SeriesRow;
use crate::criteria::stress_strain::strains;
use crate::engine::record::Record;
use crate::engine::sample::{self, Packing};
use crate::engine::stability::LARGE_OVERLAP_RATIO;
use crate::engine::{self, Engine, EngineError};
use crate::math::Matrix;
use crate::output::checkpoint_file::{read_checkpoint, write_checkpoint};
use crate::output::checksum::{verify_all, FileRecord};
use crate::output::layout::{
    RunFolder, CONTACTS, FINAL_STATE, FRAMES, PARTICLES, SAMPLE, SERIES, TRANSITIONS,
};
use crate::output::manifest::{Manifest, RunStatus};
use crate::output::sample::write_sample;
use crate::output::series::SeriesWriter;
use crate::output::transitions::write_transitions;
use crate::output::Provenance;
use crate::program::{
    self, AxisControl, Compare, MaterialChange, RecordRule, Run, SampleSpec, Stage, StageKind,
    StopAtom,
};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Steps between two looks at the stop flag (a relaxed atomic load).
const STOP_CHECK_STEPS: u64 = 1000;

/// What a run reports to and listens to while it runs: the progress display and the stop flag
/// (set by the Ctrl-C handler).
#[derive(Clone, Copy)]
pub struct RunHooks<'a> {
    /// Where progress goes (at most every [`UPDATE_INTERVAL_S`]).
    pub progress: &'a dyn Progress,
    /// The run stops, interrupted, soon after this becomes true (checked every
    /// [`STOP_CHECK_STEPS`] steps).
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

fn err(message: impl Into<String>) -> RunError {
    RunError {
        message: message.into(),
        interrupted: false,
    }
}

/// The name of a save's checkpoint inside a run folder.
pub fn save_path(run_dir: &Path, label: &str) -> PathBuf {
    run_dir.join("saves").join(format!("{label}.ckpt"))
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
    remove_old_outputs(&folder)?;
    remove_partial_files(&folder.dir);
    let log_path = folder.dir.join("log.txt");
    let log = RunLog::create(&log_path, &run.id, target.echo)
        .map_err(|e| err(format!("{}: {e}", log_path.display())))?;
    let parameters = toml::Value::try_from(run).map_err(|e| err(format!("run.toml: {e}")))?;
    let seed = match &run.sample {
        SampleSpec::Generate { seed, .. } => *seed,
        _ => 0,
    };
    let mut manifest = Manifest::new(
        &run.id,
        &target.experiment,
        seed,
        &target.input_hash,
        parameters,
        RunStatus::Completed,
    );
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
    // A finished run (completed or failed) is not resumed: its progress checkpoint goes before
    // its manifest, so that no completed run leaves one.
    progress_ckpt::remove(&folder.dir).map_err(err)?;
    if result.is_ok() {
        manifest.files = output_records(&folder).map_err(err)?;
    }
    match &result {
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
    result
}

/// Removes what an earlier attempt wrote that this one writes again: `run.toml`, the series
/// (final and partial), the transitions.
fn remove_old_outputs(folder: &RunFolder) -> Result<(), RunError> {
    for p in [
        folder.manifest(),
        folder.series(),
        folder.series_partial(),
        folder.transitions(),
        folder.dir.join(FRAMES),
        folder.dir.join(PARTICLES),
        folder.dir.join(CONTACTS),
        folder.dir.join(FINAL_STATE),
    ] {
        match std::fs::remove_file(&p) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(err(format!("{}: cannot remove ({e})", p.display())));
            }
            _ => {}
        }
    }
    Ok(())
}

/// The size and checksum of every file a completed run leaves (its tables and saves), for
/// `run.toml`.
fn output_records(folder: &RunFolder) -> Result<Vec<FileRecord>, String> {
    let mut names: Vec<String> = [SERIES, TRANSITIONS, SAMPLE]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for n in [FRAMES, PARTICLES, CONTACTS, FINAL_STATE] {
        if folder.dir.join(n).is_file() {
            names.push(n.to_string());
        }
    }
    if let Ok(entries) = std::fs::read_dir(folder.dir.join("saves")) {
        let mut saves: Vec<String> = entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".ckpt") && !n.starts_with('.'))
            .map(|n| format!("saves/{n}"))
            .collect();
        saves.sort();
        names.extend(saves);
    }
    names
        .iter()
        .map(|n| FileRecord::of(&folder.dir, n).map_err(|e| format!("{n}: {e}")))
        .collect()
}

/// Removes the temporary files (`.<name>.tmp-<pid>-<n>`, see [`crate::output::atomic`]) that
/// a killed attempt left in a run folder and its `saves/`.
fn remove_partial_files(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join("saves")] {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// The state of one run in progress.
struct Runner<'a> {
    program: &'a program::Program,
    run: &'a Run,
    folder: &'a RunFolder,
    log: RunLog,
    engine: Engine,
    provenance: Provenance,
    writer: Option<SeriesWriter>,
    dumper: Option<Dumper>,
    rows: Vec<SeriesRow>,
    d50_m: f64,
    mean_radius_m: f64,
    warnings: Vec<String>,
    started: Instant,
    steps_at_start: u64,
    hooks: RunHooks<'a>,
    /// When the next progress checkpoint is due.
    checkpoints: CheckpointClock,
    /// Where a resumed run picks up: taken by the stage it names.
    resume: Option<StageProgress>,
    /// The saves this run has written, as written (a progress checkpoint lists them).
    saves: Vec<FileRecord>,
}

/// Where a stage started, for stage-relative coordinates.
#[derive(Clone, Copy, Debug)]
struct StageClock {
    index: u32,
    start_step: u64,
    start_time_s: f64,
    start_cell: Matrix,
    omega_rad_per_s: Option<f64>,
}

impl StageClock {
    fn cycle(&self, time_s: f64) -> Option<f64> {
        self.omega_rad_per_s
            .map(|w| w * (time_s - self.start_time_s) / (2.0 * std::f64::consts::PI))
    }
}

impl<'a> Runner<'a> {
    fn new(
        program: &'a program::Program,
        run: &'a Run,
        target: &RunTarget,
        folder: &'a RunFolder,
        log: RunLog,
        hooks: RunHooks<'a>,
    ) -> Result<Runner<'a>, RunError> {
        let engine = build_engine(run, target)?;
        let provenance = Provenance::new(&target.input_hash, &run.id);
        let rec = engine.record();
        let d50_m =
            mass_median_diameter_m(&rec.radii, &rec.masses).map_err(|e| err(e.to_string()))?;
        let mean_radius_m = rec.radii.iter().sum::<f64>() / rec.radii.len() as f64;
        write_sample(folder.sample(), &rec.radii, &rec.masses, &provenance)
            .map_err(|e| err(e.to_string()))?;
        let writer = SeriesWriter::create(folder.series(), &run.detect.percolation_k, &provenance)
            .map_err(|e| err(e.to_string()))?;
        log.line(&format!(
            "run {} of {}: {} particles, phi = {:.4}, dt = {:.3e} s",
            run.id,
            program.source_file,
            engine.n_particles(),
            engine.solid_fraction(),
            engine.dt_s()
        ));
        let steps_at_start = engine.step_count();
        let dumper = match &run.dump {
            Some(rule) => Some(
                Dumper::create(rule, &folder.dir, &provenance).map_err(|e| err(e.to_string()))?,
            ),
            None => None,
        };
        let mut runner = Runner {
            program,
            run,
            folder,
            log,
            engine,
            provenance,
            writer: Some(writer),
            dumper,
            rows: Vec::new(),
            d50_m,
            mean_radius_m,
            warnings: Vec::new(),
            started: Instant::now(),
            steps_at_start,
            hooks,
            // NOTE: the dumped frames are held until the run's end, not in a progress
            // checkpoint, so a run with a `dump` restarts from its first step after a kill.
            checkpoints: CheckpointClock::new(
                target.checkpoint_every.filter(|_| run.dump.is_none()),
            ),
            resume: None,
            saves: Vec::new(),
        };
        runner.resume_from_checkpoint()?;
        Ok(runner)
    }

    /// Picks up from the run folder's progress checkpoint, if it is one of this input: the
    /// engine, the rows (written again to the series) and the warnings are restored, and the
    /// stage it names resumes from [`Runner::resume`]. Any other checkpoint is removed with a
    /// log line, and the run starts over.
    fn resume_from_checkpoint(&mut self) -> Result<(), RunError> {
        let dir = &self.folder.dir;
        let c = match progress_ckpt::find(dir, &self.provenance.input_hash) {
            Found::Nothing => return Ok(()),
            Found::Ignored(why) => {
                self.log
                    .line(&format!("ignoring the progress checkpoint: {why}"));
                return progress_ckpt::remove(dir).map_err(err);
            }
            Found::Resume(c) => c,
        };
        if let Err(why) = verify_all(dir, &c.saves) {
            self.log.line(&format!(
                "ignoring the progress checkpoint: a save it had written is not as written \
                 ({why}); the run starts over"
            ));
            return progress_ckpt::remove(dir).map_err(err);
        }
        let engine = match Engine::restore(&c.engine) {
            Ok(e) if c.rows.last().map(|r| r.step) == Some(e.step_count()) => e,
            Ok(e) => {
                self.log.line(&format!(
                    "ignoring the progress checkpoint: its last row is not at its engine's step \
                     {}; the run starts over",
                    e.step_count()
                ));
                return progress_ckpt::remove(dir).map_err(err);
            }
            Err(e) => {
                self.log.line(&format!(
                    "ignoring the progress checkpoint: its engine state does not restore \
                     ({e}); the run starts over"
                ));
                return progress_ckpt::remove(dir).map_err(err);
            }
        };
        if let Some(w) = self.writer.as_mut() {
            for row in &c.rows {
                w.push(row).map_err(|e| err(e.to_string()))?;
            }
        }
        self.log.line(&format!(
            "resuming from the progress checkpoint at step {} (stage {}, {} records): {} \
             steps already done",
            engine.step_count(),
            c.stage.index,
            c.rows.len(),
            engine.step_count() - self.steps_at_start
        ));
        self.engine = engine;
        // The overlap guard is a setting of the run, not state the engine saves.
        self.engine
            .set_overlap_limit(self.run.material.max_overlap)
            .map_err(engine_err)?;
        self.steps_at_start = self.engine.step_count();
        self.rows = c.rows;
        self.warnings = c.warnings;
        self.saves = c.saves;
        self.resume = Some(c.stage);
        Ok(())
    }

    /// Writes the progress checkpoint of the stage loop state `at`, just after a record; a
    /// checkpoint that cannot be written is a logged warning, not a failure of the run.
    fn write_progress(&mut self, at: StageProgress) {
        let c = progress_ckpt::ProgressCheckpoint {
            input_hash: self.provenance.input_hash.clone(),
            engine: self.engine.checkpoint(),
            rows: self.rows.clone(),
            warnings: self.warnings.clone(),
            saves: self.saves.clone(),
            stage: at,
        };
        match progress_ckpt::write(&self.folder.dir, &c) {
            Ok(bytes) => self.log.line(&format!(
                "progress checkpoint at step {} (stage {}, {} records, {bytes} bytes)",
                self.engine.step_count(),
                c.stage.index,
                c.rows.len()
            )),
            Err(e) => self
                .log
                .line(&format!("WARNING: no progress checkpoint written: {e}")),
        }
        self.checkpoints.written();
    }

    fn run_all(&mut self) -> Result<RunReport, RunError> {
        // A resumed run skips the stages its checkpoint had finished (their effect is in the
        // restored engine, their rows in the restored series).
        let first_stage = self.resume.as_ref().map_or(0, |r| r.index as usize);
        for (index, stage) in self.run.stages.iter().enumerate().skip(first_stage) {
            if let Err(e) = self.stage(index as u32, stage) {
                // Keep what was recorded up to the failure, under a name that says so: only a
                // completed run has a `series.parquet`.
                if let Some(w) = self.writer.take() {
                    let _ = w.finish_as(self.folder.series_partial());
                }
                return Err(RunError {
                    message: format!(
                        "{}:{}:{}: stage {} ({}): {}",
                        self.program.source_file,
                        stage.span.line,
                        stage.span.column,
                        index + 1,
                        stage.kind.name(),
                        e.message
                    ),
                    interrupted: e.interrupted,
                });
            }
        }
        let writer = self
            .writer
            .take()
            .ok_or_else(|| err("series already closed"))?;
        writer.finish().map_err(|e| err(e.to_string()))?;
        if let Some(d) = self.dumper.take() {
            d.finish().map_err(|e| err(e.to_string()))?;
        }
        // The final state, always: `jam export` reads it when the run has no dump.
        self.engine.settle().map_err(engine_err)?;
        write_checkpoint(
            &self.folder.dir.join(FINAL_STATE),
            &self.engine.checkpoint(),
        )
        .map_err(|e| err(e.to_string()))?;
        let transitions = self.detect()?;
        write_transitions(self.folder.transitions(), &transitions, &self.provenance)
            .map_err(|e| err(e.to_string()))?;
        let steps = self.engine.step_count() - self.steps_at_start;
        let wall = self.started.elapsed().as_secs_f64().max(1e-9);
        Ok(RunReport {
            run_id: self.run.id.clone(),
            records: self.rows.len(),
            steps,
            particle_steps_per_s: steps as f64 * self.engine.n_particles() as f64 / wall,
            transitions,
            warnings: self.warnings.clone(),
        })
    }

    fn detect(&self) -> Result<Vec<Transition>, RunError> {
        let d = &self.run.detect;
        let cfg = DetectConfig {
            p_tol_pa: d.p_tol_pa,
            q_tol_pa: d.q_tol_pa,
            w2_hold: d.w2_hold,
            w2_hold_cycles: d.w2_hold_cycles,
            w2_noise: d.w2_noise,
            w2_vanish_frac: d.w2_vanish_frac,
            persist: d.persist.max(1) as usize,
            percolation_k: d.percolation_k.clone(),
            pressure_scale: Some(PressureScale {
                r0_m: self.mean_radius_m,
                kn_n_per_m: self.engine.material().kn_n_per_m,
            }),
        };
        let stages = split_stages(&self.rows).map_err(err)?;
        Ok(detect_run(&stages, &cfg))
    }

    /// Runs one stage: an instant, or steps until the stop condition or the bound.
    fn stage(&mut self, index: u32, stage: &Stage) -> Result<(), RunError> {
        let number = index + 1; // stages are numbered from 1, as `jam check` shows them
        match stage.kind {
            StageKind::Quench => {
                self.engine.zero_velocities();
                self.log.line(&format!("stage {number}: quench"));
                return Ok(());
            }
            StageKind::Set => {
                if let Some(change) = &stage.material_change {
                    apply_change(&mut self.engine, change)?;
                    self.log.line(&format!("stage {number}: set {change:?}"));
                }
                return Ok(());
            }
            StageKind::Minimize | StageKind::FindPhiJ => {
                let out = super::fire_stage::run_fire_stage(
                    &mut self.engine,
                    stage,
                    number,
                    &self.folder.dir,
                )
                .map_err(err)?;
                self.log.line(&out.line);
                if let Some(w) = out.warning {
                    self.log.line(&format!("WARNING: {w}"));
                    self.warnings.push(w);
                }
                return Ok(());
            }
            StageKind::Save => {
                let label = stage.save_label.as_deref().unwrap_or("save");
                let path = save_path(&self.folder.dir, label);
                if let Some(dir) = path.parent() {
                    std::fs::create_dir_all(dir)
                        .map_err(|e| err(format!("{}: {e}", dir.display())))?;
                }
                write_checkpoint(&path, &self.engine.checkpoint())
                    .map_err(|e| err(e.to_string()))?;
                let rel = format!("saves/{label}.ckpt");
                let record = FileRecord::of(&self.folder.dir, &rel)
                    .map_err(|e| err(format!("{}: {e}", path.display())))?;
                self.saves.retain(|s| s.path != rel);
                self.saves.push(record);
                self.log.line(&format!(
                    "stage {number}: saved \"{label}\" at phi = {:.5}",
                    self.engine.solid_fraction()
                ));
                return Ok(());
            }
            _ => {}
        }
        // A resumed stage's control, and the servo's state, are in the restored engine.
        let resumed = self.resume.take_if(|r| r.index == index);
        let p0 = self.engine.stress_contact_pa().trace() / 3.0;
        let control = engine_control(&stage.control, p0)?;
        if resumed.is_none() {
            self.engine
                .set_control(control)
                .map_err(|e| err(e.to_string()))?;
            self.engine
                .set_servo_gain(servo_gain(&stage.control))
                .map_err(|e| err(e.to_string()))?;
        }
        let omega = stage.control.axes.iter().find_map(|a| match a {
            AxisControl::CyclicDeviator {
                omega_rad_per_s, ..
            } => Some(*omega_rad_per_s),
            _ => None,
        });
        let clock = StageClock {
            index,
            start_step: resumed
                .as_ref()
                .map_or(self.engine.step_count(), |r| r.start_step),
            start_time_s: resumed
                .as_ref()
                .map_or(self.engine.time_s(), |r| r.start_time_s),
            start_cell: resumed
                .as_ref()
                .map_or(*self.engine.cell(), |r| r.start_cell),
            omega_rad_per_s: omega,
        };
        let stop = stage.stop.clone().map(|s| s.any).unwrap_or_default();
        let mut reach_sign: Vec<Option<f64>> = vec![None; stop.len()];
        let needs_energy = stop.iter().any(|a| match a {
            StopAtom::Settled { .. } => true,
            StopAtom::Reach { quantity, .. } | StopAtom::Compare { quantity, .. } => {
                is_settle_quantity(quantity)
            }
            _ => false,
        });
        // A stage whose stop atoms read the stress every step has it summed in every force
        // pass; any other (its stress read at its records, its energies every 16 steps) has
        // each pass leave it, and a read forms it (the same numbers).
        let stress_each_step = stop.iter().any(|a| match a {
            StopAtom::Reach { quantity, .. } | StopAtom::Compare { quantity, .. } => {
                is_stress(quantity)
            }
            _ => false,
        }) || stage
            .max_bound
            .as_ref()
            .is_some_and(|b| is_stress(&b.quantity));
        self.engine.set_elastic_sums_every_step(stress_each_step);
        let rule = RecordSpacing::new(self.run.record, stage.kind);
        let mut watch = JamWatch::new(&self.run.detect, &rule);
        let mut prev: Option<(Record, SeriesRow)> = None;
        // The record before `prev`, whose memory the next record reuses.
        let mut spare: Option<Record> = None;
        let mut last_coord = f64::NAN;
        let mut last_record_step = 0u64;
        let mut last_log = Instant::now();
        let mut last_progress = Instant::now();
        let mut stop_start: Vec<Option<f64>> = stop
            .iter()
            .map(|a| {
                stop_target(a).and_then(|(q, _, abs)| {
                    self.quantity(q, &clock, false)
                        .map(|v| if abs { v.abs() } else { v })
                })
            })
            .collect();
        let mut fired: Option<String> = None;
        let mut first = true;
        let mut overlap_max = 0.0f64;
        let mut settle = SettleWatch::of(&stop);
        let mut rest = RestTest::default();
        // A resumed stage starts just after the record its checkpoint was taken at.
        let mut skip_record = false;
        if let Some(r) = resumed {
            (reach_sign, stop_start) = (r.reach_sign, r.stop_start);
            watch.restore(r.watch);
            (last_coord, last_record_step) = (r.last_coord, r.last_record_step);
            (overlap_max, settle, rest) = (r.overlap_max, r.settle, r.rest);
            prev = Some(self.resumed_record()?);
            (first, skip_record) = (false, true);
        }
        let dump_rule = self.dumper.as_ref().map(|d| d.rule().every);
        let dump_spacing = dump_rule.map(|r| RecordSpacing::new(r, stage.kind));
        let (mut last_dump_coord, mut last_dump_step) = (f64::NAN, 0u64);
        let mut dump_spare: Option<Record> = None;
        loop {
            let steps_stage = self.engine.step_count() - clock.start_step;
            let coord = rule.coordinate(&self.engine, &clock);
            // Record at the stage start, at the spacing of the record rule (or the fallback
            // step spacing where the rule's coordinate does not move), and at the stop.
            let due = !std::mem::take(&mut skip_record)
                && (first
                    || fired.is_some()
                    || (coord - last_coord).abs() >= rule.spacing * (1.0 - 1e-9)
                    || steps_stage - last_record_step >= rule.fallback_steps);
            if due {
                let last = prev.as_ref().map(|(r, s)| (r, s));
                let (rec, row) = self.record(stage, &clock, last, spare.take())?;
                last_coord = coord;
                last_record_step = steps_stage;
                watch.push(&row);
                let row_hits = self.row_atoms(&stop, &mut reach_sign, &row, &watch);
                if let Some((old, _)) = prev.replace((rec, row)) {
                    spare = Some(old);
                }
                if fired.is_none() {
                    fired = row_hits;
                }
                if fired.is_none() && self.checkpoints.due() {
                    let at = StageProgress {
                        index,
                        start_step: clock.start_step,
                        start_time_s: clock.start_time_s,
                        start_cell: clock.start_cell,
                        reach_sign: reach_sign.clone(),
                        stop_start: stop_start.clone(),
                        watch: watch.counters(),
                        last_coord,
                        last_record_step,
                        overlap_max,
                        settle: settle.clone(),
                        rest,
                    };
                    self.write_progress(at);
                }
            }
            // Dumps at the stage start, at their own spacing, and at the stop (once per step);
            // a dump that falls on a record reuses it.
            if let Some(ds) = &dump_spacing {
                let c = ds.coordinate(&self.engine, &clock);
                let dump_due = first
                    || (steps_stage != last_dump_step
                        && (fired.is_some()
                            || (c - last_dump_coord).abs() >= ds.spacing * (1.0 - 1e-9)
                            || steps_stage - last_dump_step >= ds.fallback_steps));
                if dump_due {
                    let reuse = if due {
                        prev.as_ref().map(|p| &p.0)
                    } else {
                        None
                    };
                    dump_spare = self.dump(index, reuse, dump_spare.take())?;
                    last_dump_coord = c;
                    last_dump_step = steps_stage;
                }
            }
            if fired.is_some() && !first {
                break;
            }
            first = false;
            // Cheap stop atoms, every step (energies every 16 steps).
            let check_energy = needs_energy && steps_stage.is_multiple_of(16);
            if check_energy {
                self.engine.settle().map_err(engine_err)?;
                if let Some(v) = settle
                    .quantity()
                    .and_then(|q| self.quantity(q, &clock, true))
                {
                    settle.push(v);
                }
            }
            if check_energy {
                if let Some(hit) = self.rest_test(&stop, &mut rest, &stage.control, &clock)? {
                    fired = Some(hit);
                    continue; // record this point, then stop
                }
            }
            if let Some(hit) = self.cheap_atoms(&stop, &mut reach_sign, &clock, check_energy) {
                fired = Some(hit);
                continue; // record this point, then stop
            }
            if let Some(b) = &stage.max_bound {
                let v = self.quantity(&b.quantity, &clock, false).unwrap_or(0.0);
                if v.abs() > b.value || steps_stage >= b.max_steps {
                    let reached = settle.reached().map_or(String::new(), |r| format!("; {r}"));
                    let w =
                        format!(
                        "stage {number} ({}) reached its bound ({} = {:.4e}, {} steps) before its \
                         stop condition ({}); it reached phi = {:.5}, p = {:.4e} Pa{reached}; \
                         its transitions may be incomplete",
                        stage.kind.name(),
                        b.quantity,
                        v,
                        steps_stage,
                        stop.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(" or "),
                        self.engine.solid_fraction(),
                        self.engine.stress_contact_pa().trace() / 3.0,
                    );
                    self.log.line(&format!("WARNING: {w}"));
                    self.warnings.push(w);
                    fired = Some("bound".into());
                    continue;
                }
            }
            // The step's second half kick is done in the next step's first pass, unless a
            // record or an energy check settles the engine before it (the same numbers).
            self.engine.advance().map_err(engine_err)?;
            overlap_max = overlap_max.max(self.engine.max_overlap_ratio());
            let steps_now = self.engine.step_count() - clock.start_step;
            if steps_now.is_multiple_of(STOP_CHECK_STEPS) && self.hooks.stop.load(Ordering::Relaxed)
            {
                return Err(RunError {
                    message: format!("interrupted after {steps_now} steps of the stage"),
                    interrupted: true,
                });
            }
            if steps_now.is_multiple_of(64)
                && last_progress.elapsed().as_secs_f64() >= UPDATE_INTERVAL_S
            {
                last_progress = Instant::now();
                self.report_progress(index, stage, &clock, &stop, &stop_start, &settle);
            }
            if last_log.elapsed().as_secs_f64() > 5.0 {
                last_log = Instant::now();
                self.progress(index, stage, &clock);
            }
        }
        // (A stage stops after a record, which settles; this keeps it so if that changes.)
        self.engine.settle().map_err(engine_err)?;
        self.warn_large_overlap(index, stage, overlap_max);
        self.log.line(&format!(
            "stage {number} ({}) stopped on {} at phi = {:.5}, p = {:.4e} Pa, q = {:.4e} Pa after {} steps",
            stage.kind.name(),
            fired.unwrap_or_default(),
            self.engine.solid_fraction(),
            self.engine.stress_contact_pa().trace() / 3.0,
            q_of(&self.engine.stress_contact_pa()),
            self.engine.step_count() - clock.start_step
        ));
        Ok(())
    }

    /// The stage's warning, once, when its largest overlap passed
    /// [`LARGE_OVERLAP_RATIO`]: a steady state, but a stress high for `k_n`.
    fn warn_large_overlap(&mut self, index: u32, stage: &Stage, overlap_max: f64) {
        let number = index + 1; // stages are numbered from 1, as `jam check` shows them
        if overlap_max <= LARGE_OVERLAP_RATIO {
            return;
        }
        let w = format!(
            "stage {number} ({}) reached an overlap of {:.2} % of the smaller radius (above {} %): \
             the stress is high for kn = {:e} N/m, far from the rigid-grain limit; stiffen kn if \
             that limit is meant (the series column overlap_max has the values)",
            stage.kind.name(),
            100.0 * overlap_max,
            100.0 * LARGE_OVERLAP_RATIO,
            self.engine.material().kn_n_per_m
        );
        self.log.line(&format!("WARNING: {w}"));
        self.warnings.push(w);
    }

    /// Sends the run's state to the progress display: the first stop atom with a target value
    /// gives the text (`phi 0.6120 → 0.6300`) and the fraction of the way.
    fn report_progress(
        &self,
        index: u32,
        stage: &Stage,
        clock: &StageClock,
        stop: &[StopAtom],
        stop_start: &[Option<f64>],
        settle: &SettleWatch,
    ) {
        let mut stop_text = String::new();
        let mut stop_fraction = None;
        for (atom, start) in stop.iter().zip(stop_start) {
            let Some((q, target, abs)) = stop_target(atom) else {
                continue;
            };
            let Some(v) = self.quantity(q, clock, false) else {
                continue;
            };
            let v = if abs { v.abs() } else { v };
            stop_text = format!("{q} {} → {}", show(q, v), show(q, target));
            stop_fraction = start.and_then(|s| fraction_towards(s, v, target));
            break;
        }
        // A settling stop shows its own way, in decades (with the stress of `consolidate`).
        if let Some((text, fraction)) = settle.progress() {
            stop_text = if stop_text.is_empty() {
                text
            } else {
                format!("{stop_text}, {text}")
            };
            stop_fraction = match (stop_fraction, fraction) {
                (Some(a), Some(b)) => Some(f64::min(a, b)),
                (a, b) => b.or(a),
            };
        }
        let steps = self.engine.step_count() - self.steps_at_start;
        let wall = self.started.elapsed().as_secs_f64().max(1e-9);
        self.hooks.progress.update(
            self.hooks.key,
            &RunProgress {
                stage: index,
                stage_kind: stage.kind.name().to_string(),
                n_stages: self.run.stages.len(),
                stop_text,
                stop_fraction,
                steps_per_s: steps as f64 / wall,
            },
        );
    }

    fn progress(&self, index: u32, stage: &Stage, clock: &StageClock) {
        let number = index + 1; // stages are numbered from 1, as `jam check` shows them
        let steps = self.engine.step_count() - self.steps_at_start;
        let wall = self.started.elapsed().as_secs_f64().max(1e-9);
        let s = self.engine.stress_contact_pa();
        self.log.line(&format!(
            "stage {number} {}: phi {:.5}, p {:.3e} Pa, q {:.3e} Pa, eps_a {:.3} %, steps {} ({:.0} steps/s)",
            stage.kind.name(),
            self.engine.solid_fraction(),
            s.trace() / 3.0,
            q_of(&s),
            100.0 * self.quantity("eps_a_stage", clock, false).unwrap_or(0.0),
            self.engine.step_count() - clock.start_step,
            steps as f64 / wall
        ));
    }

    /// Writes a dump of `rec`, or of a fresh record (into `spare`'s memory) when none is given;
    /// returns the fresh record's memory for the next dump.
    fn dump(
        &mut self,
        stage: u32,
        rec: Option<&Record>,
        spare: Option<Record>,
    ) -> Result<Option<Record>, RunError> {
        let Some(dumper) = self.dumper.as_mut() else {
            return Ok(spare);
        };
        if let Some(r) = rec {
            dumper.push(r, stage).map_err(|e| err(e.to_string()))?;
            return Ok(spare);
        }
        self.engine.settle().map_err(engine_err)?;
        let mut fresh = spare.unwrap_or_else(Record::empty);
        self.engine.record_into(&mut fresh);
        dumper.push(&fresh, stage).map_err(|e| err(e.to_string()))?;
        Ok(Some(fresh))
    }

    /// Takes a record (into `spare`'s memory, if given), computes and writes its row.
    fn record(
        &mut self,
        stage: &Stage,
        clock: &StageClock,
        prev: Option<(&Record, &SeriesRow)>,
        spare: Option<Record>,
    ) -> Result<(Record, SeriesRow), RunError> {
        self.engine.settle().map_err(engine_err)?;
        let mut rec = spare.unwrap_or_else(Record::empty);
        self.engine.record_into(&mut rec);
        let q_target = self.engine.observables().q_target_pa;
        let ctx = RowContext {
            stage: clock.index,
            stage_kind: stage.kind.name().to_string(),
            stage_start_cell: clock.start_cell,
            q_target,
            p_target: stage.p_target_pa,
            cyclic: clock.omega_rad_per_s.map(|w| CyclicClock {
                omega_rad_per_s: w,
                stage_start_time_s: clock.start_time_s,
            }),
            percolation_k: self.run.detect.percolation_k.clone(),
            p_tol_pa: self.run.detect.p_tol_pa,
            d50_m: self.d50_m,
            rate_measure: RateMeasure::for_stage_kind(stage.kind.name()),
        };
        let row = compute_row(&rec, prev, &ctx).map_err(|e| err(e.to_string()))?;
        if let Some(w) = self.writer.as_mut() {
            w.push(&row).map_err(|e| err(e.to_string()))?;
        }
        self.rows.push(row.clone());
        Ok((rec, row))
    }

    /// The record a resumed stage's checkpoint was taken just after, and its row: the restored
    /// engine gives the record again, the restored rows end with its row (checked on load).
    fn resumed_record(&self) -> Result<(Record, SeriesRow), RunError> {
        let rec = self.engine.record();
        let row = self.rows.last().cloned();
        let row = row.ok_or_else(|| err("a resumed stage without its checkpoint's row"))?;
        Ok((rec, row))
    }

    /// Stop atoms that need a record's row (any series column, jammed, unjammed). A Reach
    /// (`=`) on a column the engine does not give every step (`coord_star = 4`) is reached
    /// when the column's value at a record is on the other side of the target from its first
    /// recorded value, or equal to it; `reach_sign` holds that first side (the per-step atoms
    /// never touch these entries).
    fn row_atoms(
        &self,
        stop: &[StopAtom],
        reach_sign: &mut [Option<f64>],
        row: &SeriesRow,
        watch: &JamWatch,
    ) -> Option<String> {
        for (k, atom) in stop.iter().enumerate() {
            match atom {
                StopAtom::Jammed if watch.jammed() => return Some(atom.to_string()),
                StopAtom::Unjammed if watch.unjammed() => return Some(atom.to_string()),
                StopAtom::Reach { quantity, value } if !evaluated_each_step(quantity) => {
                    let Some(v) = row_value(row, quantity) else {
                        continue;
                    };
                    if reached(&mut reach_sign[k], v, *value) {
                        return Some(atom.to_string());
                    }
                }
                StopAtom::Compare {
                    quantity,
                    op,
                    value,
                    abs,
                } if !is_cheap(quantity)
                    && row_value(row, quantity).is_some_and(|v| compared(v, *op, *value, *abs)) =>
                {
                    return Some(atom.to_string());
                }
                _ => {}
            }
        }
        None
    }

    /// Stop atoms evaluated every step from the engine's cheap observables.
    fn cheap_atoms(
        &self,
        stop: &[StopAtom],
        reach_sign: &mut [Option<f64>],
        clock: &StageClock,
        check_energy: bool,
    ) -> Option<String> {
        for (k, atom) in stop.iter().enumerate() {
            match atom {
                StopAtom::Reach { quantity, value } => {
                    // Not available this step (an energy between its checks): the other atoms
                    // still count.
                    let Some(v) = self.quantity(quantity, clock, check_energy) else {
                        continue;
                    };
                    if reached(&mut reach_sign[k], v, *value) {
                        return Some(atom.to_string());
                    }
                }
                StopAtom::Compare {
                    quantity,
                    op,
                    value,
                    abs,
                } if is_cheap(quantity) => {
                    let energy = is_settle_quantity(quantity);
                    if energy && !check_energy {
                        continue;
                    }
                    if self
                        .quantity(quantity, clock, check_energy)
                        .is_some_and(|v| compared(v, *op, *value, *abs))
                    {
                        return Some(atom.to_string());
                    }
                }
                _ => {}
            }
        }
        None
    }

    /// `consolidate`'s stop ([`RestTest`]): p within `rel_tol` of its target and the network
    /// balanced, then held so at fixed volume for a period of the slowest mode. Holds the cell
    /// and gives it back to the stage's servo as the test asks. The atom's text when settled.
    fn rest_test(
        &mut self,
        stop: &[StopAtom],
        rest: &mut RestTest,
        control: &program::CellControl,
        clock: &StageClock,
    ) -> Result<Option<String>, RunError> {
        let Some((atom, p_target_pa, rel_tol, unbalanced_force_below)) =
            stop.iter().find_map(|a| match a {
                StopAtom::Settled {
                    p_target_pa,
                    rel_tol,
                    unbalanced_force_below,
                } => Some((a, p_target_pa, rel_tol, unbalanced_force_below)),
                _ => None,
            })
        else {
            return Ok(None);
        };
        let p = self.engine.stress_contact_pa().trace() / 3.0;
        let in_tolerance = (p - p_target_pa).abs() <= rel_tol * p_target_pa.abs();
        let balanced = self
            .quantity("unbalanced_force", clock, true)
            .is_some_and(|r| r < *unbalanced_force_below);
        let step = self.engine.step_count() - clock.start_step;
        match rest.judge(step, in_tolerance, balanced, self.slowest_period_steps()) {
            RestAction::Keep => Ok(None),
            RestAction::Settled => Ok(Some(atom.to_string())),
            RestAction::Hold => {
                self.engine
                    .set_control(engine::CellControl::hold())
                    .map_err(|e| err(e.to_string()))?;
                Ok(None)
            }
            RestAction::Release => {
                let control = engine_control(control, p)?;
                self.engine
                    .set_control(control)
                    .map_err(|e| err(e.to_string()))?;
                Ok(None)
            }
        }
    }

    /// One period of the packing's slowest mode, in steps ([`slowest_period_steps`]).
    fn slowest_period_steps(&self) -> u64 {
        let e = &self.engine;
        slowest_period_steps(
            e.cell().determinant().abs().cbrt(),
            self.d50_m,
            e.mean_mass_kg(),
            e.material().kn_n_per_m,
            e.dt_s(),
        )
    }

    /// A quantity of the stop conditions from the engine's state (no record built): `None`
    /// when it is not one of the cheap ones (or an energy one with `energy` false).
    fn quantity(&self, name: &str, clock: &StageClock, energy: bool) -> Option<f64> {
        let e = &self.engine;
        // (Read only by the stress quantities: a pass may have left it to be formed.)
        let s = || e.stress_contact_pa();
        let stage_strains = || strains(e.cell(), &clock.start_cell).ok();
        let run_strains = || strains(e.cell(), e.cell_at_run_start()).ok();
        Some(match name {
            "phi" => e.solid_fraction(),
            "p" => s().trace() / 3.0,
            "q" => q_of(&s()),
            "sigma_xx" => s()[(0, 0)],
            "sigma_yy" => s()[(1, 1)],
            "sigma_zz" => s()[(2, 2)],
            "sigma_xy" => s()[(0, 1)],
            "sigma_yz" => s()[(1, 2)],
            "sigma_xz" => s()[(0, 2)],
            "eps_v_stage" => stage_strains()?.eps_v,
            "eps_a_stage" => stage_strains()?.eps_a,
            "eps_q_stage" => stage_strains()?.eps_q,
            "gamma_stage" => stage_strains()?.gamma,
            "eps_v" => run_strains()?.eps_v,
            "eps_a" => run_strains()?.eps_a,
            "eps_q" => run_strains()?.eps_q,
            "gamma" => run_strains()?.gamma,
            "cycle" => clock.cycle(e.time_s())?,
            "time_stage" => e.time_s() - clock.start_time_s,
            "steps_stage" => (e.step_count() - clock.start_step) as f64,
            "time" => e.time_s(),
            "step" => e.step_count() as f64,
            "coord_cr" => 2.0 * e.n_contacts() as f64 / e.n_particles() as f64,
            "e_kin" if energy => e.kinetic_energy_j(),
            "e_pot" if energy => e.potential_energy_j(),
            "unbalanced_force" if energy => e.unbalanced_force_ratio()?,
            "energy_ratio" if energy => {
                let pot = e.potential_energy_j();
                if pot > 0.0 {
                    e.kinetic_energy_j() / pot
                } else {
                    return None;
                }
            }
            _ => return None,
        })
    }
}

/// The `jammed` / `unjammed` stop conditions. The condition is met where the stress
/// reference holds: `persist` consecutive records jammed (`p ≥ p_tol` with a static network,
/// `energy_ratio < 1`, so a gas whose collisions carry p above `p_tol` is not jammed) or
/// stress-free (`p < p_tol`). The stage then runs on by a margin, so that every detector that
/// can still fire gets its own held run: `2 × persist` records, or `w2_hold` of the stage
/// coordinate (`w2_hold_cycles` in cycles) for the W2 sign rule, whichever is longer.
struct JamWatch {
    p_tol_pa: f64,
    persist: u32,
    margin: u32,
    above: u32,
    below: u32,
    seen: u32,
    jammed_at: Option<u32>,
    unjammed_at: Option<u32>,
}

impl JamWatch {
    fn new(detect: &program::DetectSpec, spacing: &RecordSpacing) -> JamWatch {
        let persist = detect.persist.max(1);
        let hold = match spacing.measure {
            Measure::Phi | Measure::StageStrain => Some(detect.w2_hold),
            Measure::Cycle => Some(detect.w2_hold_cycles),
            Measure::Time | Measure::Steps => None,
        };
        let hold_records = hold
            .filter(|_| spacing.spacing > 0.0)
            .map_or(0, |h| (h / spacing.spacing).ceil().min(1e6) as u32);
        JamWatch {
            p_tol_pa: detect.p_tol_pa,
            persist,
            margin: (2 * persist).max(hold_records),
            above: 0,
            below: 0,
            seen: 0,
            jammed_at: None,
            unjammed_at: None,
        }
    }

    fn push(&mut self, row: &SeriesRow) {
        self.seen += 1;
        if crate::criteria::detect::is_jammed(row, self.p_tol_pa) {
            self.above += 1;
        } else {
            self.above = 0;
        }
        if row.p < self.p_tol_pa {
            self.below += 1;
        } else {
            self.below = 0;
        }
        if self.above >= self.persist {
            self.jammed_at.get_or_insert(self.seen);
        }
        if self.below >= self.persist {
            self.unjammed_at.get_or_insert(self.seen);
        }
    }

    fn jammed(&self) -> bool {
        self.jammed_at.is_some_and(|k| self.seen - k >= self.margin)
    }

    /// The counters a progress checkpoint keeps.
    fn counters(&self) -> WatchCounters {
        WatchCounters {
            above: self.above,
            below: self.below,
            seen: self.seen,
            jammed_at: self.jammed_at,
            unjammed_at: self.unjammed_at,
        }
    }

    /// The counters of a resumed stage.
    fn restore(&mut self, c: WatchCounters) {
        self.above = c.above;
        self.below = c.below;
        self.seen = c.seen;
        self.jammed_at = c.jammed_at;
        self.unjammed_at = c.unjammed_at;
    }

    fn unjammed(&self) -> bool {
        self.unjammed_at
            .is_some_and(|k| self.seen - k >= self.margin)
    }
}

/// Whether `Runner::quantity` gives this quantity from the engine (the cheap ones and the
/// contact count's `coord_cr`): a Reach atom on it is checked every step, any other waits for
/// a record's row.
/// A `quantity = value` stop: true once `v` has crossed or hit `target`; the first value seen
/// fixes the side it starts on (`sign`).
fn reached(sign: &mut Option<f64>, v: f64, target: f64) -> bool {
    let s = (v - target).signum();
    match *sign {
        None => {
            *sign = Some(s);
            false
        }
        Some(s0) => s != s0 || v == target,
    }
}

/// A `quantity < value` / `> value` stop (on |quantity| with `abs`).
fn compared(v: f64, op: Compare, value: f64, abs: bool) -> bool {
    let v = if abs { v.abs() } else { v };
    match op {
        Compare::Less => v < value,
        Compare::Greater => v > value,
    }
}

fn evaluated_each_step(name: &str) -> bool {
    is_cheap(name) || name == "coord_cr"
}

/// Whether the quantity is read from the contact stress.
fn is_stress(name: &str) -> bool {
    matches!(
        name,
        "p" | "q" | "sigma_xx" | "sigma_yy" | "sigma_zz" | "sigma_xy" | "sigma_yz" | "sigma_xz"
    )
}

/// Quantities the runner evaluates every step from the engine (the rest wait for a record).
fn is_cheap(name: &str) -> bool {
    is_stress(name)
        || matches!(
            name,
            "phi"
                | "eps_v_stage"
                | "eps_a_stage"
                | "eps_q_stage"
                | "gamma_stage"
                | "eps_v"
                | "eps_a"
                | "eps_q"
                | "gamma"
                | "cycle"
                | "time_stage"
                | "steps_stage"
                | "time"
                | "step"
                | "e_kin"
                | "e_pot"
                | "energy_ratio"
                | "unbalanced_force"
        )
}

/// The quantity and target value of a stop atom that has one (and whether it is an absolute
/// value); only quantities the runner evaluates from the engine.
fn stop_target(atom: &StopAtom) -> Option<(&str, f64, bool)> {
    match atom {
        StopAtom::Reach { quantity, value } if is_cheap(quantity) => {
            Some((quantity.as_str(), *value, false))
        }
        StopAtom::Compare {
            quantity,
            value,
            abs,
            ..
        } if is_cheap(quantity) => Some((quantity.as_str(), *value, *abs)),
        StopAtom::Settled { p_target_pa, .. } => Some(("p", *p_target_pa, false)),
        _ => None,
    }
}

/// A stop quantity's value for the progress display: strains in percent, stresses in Pa.
fn show(quantity: &str, v: f64) -> String {
    if quantity.starts_with("eps_") || quantity.starts_with("gamma") {
        format!("{:.3} %", 100.0 * v)
    } else if quantity.starts_with("sigma_") || matches!(quantity, "p" | "q") {
        format!("{v:.3e} Pa")
    } else {
        format!("{v:.4}")
    }
}

/// A series column by name, for stop conditions on any column.
fn row_value(row: &SeriesRow, name: &str) -> Option<f64> {
    let v = match name {
        "coord_cr" => row.coord_cr,
        "coord_star" => row.coord_star,
        "coord_mech" => row.coord_mech?,
        "coord_mech_thornton" => row.coord_mech_thornton?,
        "sliding_fraction" => row.sliding_fraction,
        "coord_iso" => row.coord_iso,
        "n_rattlers" => row.n_rattlers as f64,
        "nonrattler_fraction" => row.nonrattler_fraction,
        "e_kin" => row.e_kin,
        "e_pot" => row.e_pot,
        "energy_ratio" => row.energy_ratio?,
        "w2_micro" => row.w2_micro?,
        "w2_micro_norm" => row.w2_micro_norm?,
        "w2_macro" => row.w2_macro?,
        "w2_macro_norm" => row.w2_macro_norm?,
        "inertial_number" => row.inertial_number?,
        "unbalanced_force" => row.unbalanced_force?,
        "order_q6" => row.order_q6?,
        "q_target" => row.q_target?,
        "p_target" => row.p_target?,
        _ => return None,
    };
    Some(v)
}

fn q_of(s: &Matrix) -> f64 {
    s[(2, 2)] - 0.5 * (s[(0, 0)] + s[(1, 1)])
}

fn engine_err(e: EngineError) -> RunError {
    err(e.to_string())
}

/// The spacing of records in a stage: the rule's coordinate and step, plus a fallback step
/// spacing for stages in which that coordinate does not move (a `relax` under `every … phi`).
struct RecordSpacing {
    measure: Measure,
    spacing: f64,
    fallback_steps: u64,
}

#[derive(Clone, Copy)]
enum Measure {
    Phi,
    StageStrain,
    Cycle,
    Time,
    Steps,
}

/// Steps between records where the rule's coordinate does not move.
const FALLBACK_RECORD_STEPS: u64 = 2000;

impl RecordSpacing {
    fn new(rule: RecordRule, kind: StageKind) -> RecordSpacing {
        let (measure, spacing) = match rule {
            RecordRule::Steps { n } => (Measure::Steps, n.max(1) as f64),
            RecordRule::Phi { dphi } => (Measure::Phi, dphi),
            RecordRule::Strain { dstrain } => (Measure::StageStrain, dstrain),
            RecordRule::Cycles { dcycles } => (Measure::Cycle, dcycles),
            RecordRule::Time { dt_s } => (Measure::Time, dt_s),
        };
        let moves = match (measure, kind) {
            (Measure::Phi, StageKind::Relax | StageKind::Triaxial | StageKind::Cyclic) => false,
            (Measure::Phi, StageKind::Shear) => false,
            (Measure::Cycle, k) => k == StageKind::Cyclic,
            (Measure::StageStrain, StageKind::Relax) => false,
            _ => true,
        };
        RecordSpacing {
            measure,
            spacing,
            fallback_steps: if moves {
                u64::MAX
            } else {
                FALLBACK_RECORD_STEPS
            },
        }
    }

    /// The current value of the rule's coordinate.
    fn coordinate(&self, e: &Engine, clock: &StageClock) -> f64 {
        match self.measure {
            Measure::Phi => e.solid_fraction(),
            Measure::StageStrain => match strains(e.cell(), &clock.start_cell) {
                // The stage's natural strain: the largest of the axial, volumetric and shear
                // measures, so every kind of stage moves it.
                Ok(s) => s.eps_a.abs().max(s.eps_v.abs()).max(s.gamma.abs()),
                Err(_) => 0.0,
            },
            Measure::Cycle => clock.cycle(e.time_s()).unwrap_or(0.0),
            Measure::Time => e.time_s(),
            Measure::Steps => e.step_count() as f64,
        }
    }
}

/// The engine's control for a program stage; `p0_pa` is the mean stress at the stage start
/// (the target of `mean p held`).
fn engine_control(c: &program::CellControl, p0_pa: f64) -> Result<engine::CellControl, RunError> {
    let axis = |a: &AxisControl| match *a {
        AxisControl::Fixed => engine::AxisControl::StrainRate { rate_per_s: 0.0 },
        AxisControl::StrainRate { rate_per_s } => engine::AxisControl::StrainRate { rate_per_s },
        AxisControl::Velocity { velocity_m_per_s } => {
            engine::AxisControl::BoundaryVelocity { velocity_m_per_s }
        }
        AxisControl::StressServo {
            target_pa,
            max_rate_per_s,
        } => engine::AxisControl::Stress {
            target_pa,
            max_rate_per_s,
        },
        AxisControl::HoldMeanStress { max_rate_per_s } => engine::AxisControl::Stress {
            target_pa: p0_pa,
            max_rate_per_s,
        },
        AxisControl::ConstantVolume => engine::AxisControl::ConstantVolume,
        AxisControl::CyclicDeviator {
            amplitude_pa,
            omega_rad_per_s,
            max_rate_per_s,
            ..
        } => engine::AxisControl::CyclicDeviatoric {
            amplitude_pa,
            angular_frequency_rad_per_s: omega_rad_per_s,
            max_rate_per_s,
        },
    };
    let control = engine::CellControl {
        axes: [axis(&c.axes[0]), axis(&c.axes[1]), axis(&c.axes[2])],
        shear_rate_xz_per_s: c.shear_xz_rate_per_s,
    };
    control.validate().map_err(engine_err)?;
    Ok(control)
}

/// The stress servos' gain g of a program stage: its cyclic servo's, or the engine's default.
fn servo_gain(c: &program::CellControl) -> f64 {
    c.axes
        .iter()
        .find_map(|a| match *a {
            AxisControl::CyclicDeviator { gain, .. } => Some(gain),
            _ => None,
        })
        .unwrap_or(engine::params::DEFAULT_SERVO_GAIN)
}

fn engine_damping(d: &program::Damping) -> engine::Damping {
    engine::Damping {
        local_alpha: d.local,
        contact_viscous_ratio: d.viscous,
        background_drag: d.background,
    }
}

fn apply_change(e: &mut Engine, change: &MaterialChange) -> Result<(), RunError> {
    match *change {
        MaterialChange::Friction { value } => e.set_friction(value),
        MaterialChange::Kn { n_per_m } => e.set_stiffness(n_per_m, e.material().ks_n_per_m),
        MaterialChange::Ks { n_per_m } => e.set_stiffness(e.material().kn_n_per_m, n_per_m),
        MaterialChange::Damping { damping } => e.set_damping(engine_damping(&damping)),
    }
    .map_err(engine_err)
}

/// The engine's size distribution for a program's.
fn engine_psd(p: &program::Psd) -> sample::psd::Psd {
    use sample::psd::Psd as E;
    match p {
        program::Psd::Mono { d_m } => E::Mono { d_m: *d_m },
        program::Psd::Uniform { dmin_m, dmax_m } => E::Uniform {
            dmin_m: *dmin_m,
            dmax_m: *dmax_m,
        },
        program::Psd::Bidisperse {
            d_small_m,
            d_large_m,
            number_fraction_small,
        } => E::Bidisperse {
            d_small_m: *d_small_m,
            d_large_m: *d_large_m,
            number_fraction_small: *number_fraction_small,
        },
        program::Psd::Lognormal { median_m, sigma } => E::Lognormal {
            median_m: *median_m,
            sigma: *sigma,
        },
        program::Psd::Table { rows, .. } => E::Table {
            rows: rows
                .iter()
                .map(|r| (r.diameter_m, r.percent_passing))
                .collect(),
        },
    }
}

/// Builds the run's engine: a generated sample, a LAMMPS file, or a producer's save.
pub(super) fn build_engine(run: &Run, target: &RunTarget) -> Result<Engine, RunError> {
    let m = &run.material;
    let material = engine::Material {
        kn_n_per_m: m.kn_n_per_m,
        ks_n_per_m: m.ks_n_per_m,
        friction: m.friction,
    };
    let params = engine::EngineParams {
        time_step: match m.timestep {
            program::Timestep::Auto { fraction } => engine::TimeStep::Auto(fraction),
            program::Timestep::Fixed { seconds } => engine::TimeStep::Fixed(seconds),
        },
        density_scale: m.density_scale,
        damping: engine_damping(&m.damping),
        ..engine::EngineParams::default()
    };
    let packing: Packing = match &run.sample {
        SampleSpec::Generate {
            particles,
            psd,
            density_kg_per_m3,
            phi0,
            seed,
        } => sample::generate::generate(
            *particles as usize,
            &engine_psd(psd),
            *density_kg_per_m3,
            *phi0,
            *seed,
        )
        .map_err(|e| err(format!("sample: {e}")))?,
        SampleSpec::FromLammps { path } => sample::lammps::read_lammps_data(Path::new(path))
            .map_err(|e| err(format!("sample: {e}")))?,
        SampleSpec::FromSave { file, label } => {
            let dep = run.depends_on.as_ref();
            let producer_run = dep.map(|d| d.run_id.as_str()).unwrap_or("base");
            let stem = experiment_stem(file);
            let dir = target.results_dir.join(&stem).join(producer_run);
            let path = save_path(&dir, label);
            let regenerate = format!(
                "run {file} again to regenerate it (jam run FILE reruns a producer whose save \
                 is missing or corrupt, before its consumers)"
            );
            let bytes = read_checkpoint(&path, &regenerate)
                .map_err(|e| err(format!("sample from \"{file}\" save \"{label}\": {e}")))?;
            let mut e = Engine::restore(&bytes).map_err(|e| {
                err(format!(
                    "sample from \"{file}\" save \"{label}\": {}: {e}; {regenerate}",
                    path.display()
                ))
            })?;
            e.set_friction(material.friction).map_err(engine_err)?;
            e.set_stiffness(material.kn_n_per_m, material.ks_n_per_m)
                .map_err(engine_err)?;
            e.set_damping(params.damping).map_err(engine_err)?;
            e.reset_strain_origin();
            e.set_overlap_limit(m.max_overlap).map_err(engine_err)?;
            return Ok(e);
        }
    };
    let mut e = Engine::new(&packing, material, params).map_err(engine_err)?;
    e.set_overlap_limit(m.max_overlap).map_err(engine_err)?;
    Ok(e)
}

/// The experiment name of a `.jam` file in the results layout: its file stem.
pub fn experiment_stem(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "experiment".into())
}
