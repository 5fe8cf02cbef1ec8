//! Records and dumps: the engine's state taken (into reused memory), its series row computed
//! and written, and the particle frames handed to the dumper.
//!
//! Owns: when a record's memory is reused. May not touch: the row's contents (the criteria
//! compute it) or the tables' format.

use super::convert::engine_err;
use super::runner::Runner;
use super::stage_clock::StageClock;
use super::{err, RunError};
use crate::criteria::inertial::RateMeasure;
use crate::criteria::quantities::{compute_row, CyclicClock, RowContext};
use crate::criteria::series::SeriesRow;
use crate::engine::record::Record;
use crate::program::Stage;

impl Runner<'_> {
    /// Writes a dump of `rec`, or of a fresh record (into `spare`'s memory) when none is given;
    /// returns the fresh record's memory for the next dump.
    pub(super) fn dump(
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
    pub(super) fn record(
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
            rate_measure: RateMeasure::for_stage_kind(stage.kind),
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
    pub(super) fn resumed_record(&self) -> Result<(Record, SeriesRow), RunError> {
        let rec = self.engine.record();
        let row = self.rows.last().cloned();
        let row = row.ok_or_else(|| err("a resumed stage without its checkpoint's row"))?;
        Ok((rec, row))
    }
}
