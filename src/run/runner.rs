//! The state of one run in progress and its two ends: the engine built and the sample and
//! series opened at the start; the series closed, the final state written and the transitions
//! detected at the end.
//!
//! Owns: what a run carries from stage to stage. May not touch: the stages themselves
//! ([`super::stage_loop`]).

use super::dump::Dumper;
use super::log::RunLog;
use super::progress_checkpoint::{CheckpointClock, StageProgress};
use super::{build_engine, err, RunError, RunHooks, RunReport, RunTarget};
use crate::criteria::detect::{detect_run, split_stages, DetectConfig, PressureScale, Transition};
use crate::criteria::inertial::mass_median_diameter_m;
use crate::criteria::series::SeriesRow;
use crate::engine::Engine;
use crate::output::checkpoint_file::write_checkpoint;
use crate::output::checksum::FileRecord;
use crate::output::layout::{RunFolder, FINAL_STATE};
use crate::output::sample::write_sample;
use crate::output::series::SeriesWriter;
use crate::output::transitions::write_transitions;
use crate::output::Provenance;
use crate::program::{self, Run};
use std::time::Instant;

/// The state of one run in progress.
pub(super) struct Runner<'a> {
    pub(super) program: &'a program::Program,
    pub(super) run: &'a Run,
    pub(super) folder: &'a RunFolder,
    pub(super) log: RunLog,
    pub(super) engine: Engine,
    pub(super) provenance: Provenance,
    pub(super) writer: Option<SeriesWriter>,
    pub(super) dumper: Option<Dumper>,
    pub(super) rows: Vec<SeriesRow>,
    pub(super) d50_m: f64,
    pub(super) mean_radius_m: f64,
    pub(super) warnings: Vec<String>,
    pub(super) started: Instant,
    pub(super) steps_at_start: u64,
    pub(super) hooks: RunHooks<'a>,
    /// When the next progress checkpoint is due.
    pub(super) checkpoints: CheckpointClock,
    /// Where a resumed run picks up: taken by the stage it names.
    pub(super) resume: Option<StageProgress>,
    /// The saves this run has written, as written (a progress checkpoint lists them).
    pub(super) saves: Vec<FileRecord>,
}

impl<'a> Runner<'a> {
    pub(super) fn new(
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

    /// Runs the stages (from the resumed one, if any), then closes the series and dumps, writes
    /// the final state and the transitions.
    pub(super) fn run_all(&mut self) -> Result<RunReport, RunError> {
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
        self.engine.settle().map_err(super::convert::engine_err)?;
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

    pub(super) fn detect(&self) -> Result<Vec<Transition>, RunError> {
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
}
