//! Resuming a run from its progress checkpoint, and writing that checkpoint as it runs.
//!
//! Owns: the checks that a checkpoint belongs to this run and the restore of the run's state
//! from it. May not touch: the checkpoint's contents and format
//! ([`super::progress_checkpoint`]).

use super::convert::engine_err;
use super::progress_checkpoint::{self as progress_ckpt, Found, StageProgress};
use super::runner::Runner;
use super::{err, RunError};
use crate::engine::Engine;
use crate::output::checksum::verify_all;

impl Runner<'_> {
    /// Picks up from the run folder's progress checkpoint, if it is one of this input: the
    /// engine, the rows (written again to the series) and the warnings are restored, and the
    /// stage it names resumes from [`Runner::resume`]. Any other checkpoint is removed with a
    /// log line, and the run starts over.
    pub(super) fn resume_from_checkpoint(&mut self) -> Result<(), RunError> {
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
    pub(super) fn write_progress(&mut self, at: StageProgress) {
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
}
