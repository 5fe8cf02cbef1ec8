//! The stages that take no simulated time: `quench`, `set`, `save`, and the FIRE stages
//! (`minimize`, `find phi_J`), which minimise without a record.
//!
//! Owns: what each leaves in the engine, the log and the saves. May not touch: the series.

use super::convert::apply_change;
use super::runner::Runner;
use super::{err, fire_stage, save_path, RunError};
use crate::output::checkpoint_file::write_checkpoint;
use crate::output::checksum::FileRecord;
use crate::program::{Stage, StageKind};

impl Runner<'_> {
    /// Runs `stage` if it is an instant one; false (nothing done) for a stage that steps.
    pub(super) fn instant_stage(&mut self, index: u32, stage: &Stage) -> Result<bool, RunError> {
        let number = index + 1; // stages are numbered from 1, as `jam check` shows them
        match stage.kind {
            StageKind::Quench => {
                self.engine.zero_velocities();
                self.log.line(&format!("stage {number}: quench"));
            }
            StageKind::Set => {
                if let Some(change) = &stage.material_change {
                    apply_change(&mut self.engine, change)?;
                    self.log.line(&format!("stage {number}: set {change:?}"));
                }
            }
            StageKind::Minimize | StageKind::FindPhiJ => self.fire(number, stage)?,
            StageKind::Save => self.save(number, stage)?,
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// A `minimize` or `find phi_J` stage ([`fire_stage`]).
    fn fire(&mut self, number: u32, stage: &Stage) -> Result<(), RunError> {
        let out = fire_stage::run_fire_stage(&mut self.engine, stage, number, &self.folder.dir)
            .map_err(err)?;
        self.log.line(&out.line);
        if let Some(w) = out.warning {
            self.log.line(&format!("WARNING: {w}"));
            self.warnings.push(w);
        }
        Ok(())
    }

    /// A `save` stage: the engine's checkpoint under `saves/`, listed for the progress
    /// checkpoint and the manifest.
    fn save(&mut self, number: u32, stage: &Stage) -> Result<(), RunError> {
        let label = stage.save_label.as_deref().unwrap_or("save");
        let path = save_path(&self.folder.dir, label);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| err(format!("{}: {e}", dir.display())))?;
        }
        write_checkpoint(&path, &self.engine.checkpoint()).map_err(|e| err(e.to_string()))?;
        let rel = format!("saves/{label}.ckpt");
        let record = FileRecord::of(&self.folder.dir, &rel)
            .map_err(|e| err(format!("{}: {e}", path.display())))?;
        self.saves.retain(|s| s.path != rel);
        self.saves.push(record);
        self.log.line(&format!(
            "stage {number}: saved \"{label}\" at phi = {:.5}",
            self.engine.solid_fraction()
        ));
        Ok(())
    }
}
