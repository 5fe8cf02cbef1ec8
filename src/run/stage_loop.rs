//! A stage that steps: started (control set, or restored on resume), then step by step
//! recorded when due, dumped when due, checked against its stops and bound, and advanced, until
//! a stop fires; the point it fires at is recorded before the stage finishes.
//!
//! Owns: the order of those phases and what a stage carries between steps. May not touch: the
//! physics (the engine steps) or the rows (the criteria compute them).

use super::convert::{engine_control, engine_err, servo_gain};
use super::jam_watch::JamWatch;
use super::progress::UPDATE_INTERVAL_S;
use super::progress_checkpoint::StageProgress;
use super::quantity::{is_stress, q_of};
use super::record_spacing::RecordSpacing;
use super::runner::Runner;
use super::settle::{is_settle_quantity, RestTest, SettleWatch};
use super::stage_clock::StageClock;
use super::stop::stop_target;
use super::{err, RunError};
use crate::criteria::series::SeriesRow;
use crate::engine::record::Record;
use crate::program::{AxisControl, MaxBound, Stage, StopAtom};
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Steps between two looks at the stop flag (a relaxed atomic load).
const STOP_CHECK_STEPS: u64 = 1000;

/// Steps between two energy checks of a stage whose stop reads an energy.
const ENERGY_CHECK_STEPS: u64 = 16;

/// Wall time between two progress lines in the log (seconds).
const LOG_INTERVAL_S: f64 = 5.0;

/// What a stepping stage carries from one step to the next.
struct StageLoop {
    clock: StageClock,
    stop: Vec<StopAtom>,
    /// The side each `=` atom started on ([`super::stop::reached`]).
    reach_sign: Vec<Option<f64>>,
    /// Each stop atom's quantity at the stage start, for the progress display.
    stop_start: Vec<Option<f64>>,
    /// A stop atom reads an energy (checked every [`ENERGY_CHECK_STEPS`]).
    needs_energy: bool,
    rule: RecordSpacing,
    watch: JamWatch,
    /// The last record and its row.
    prev: Option<(Record, SeriesRow)>,
    /// The record before `prev`, whose memory the next record reuses.
    spare: Option<Record>,
    last_coord: f64,
    last_record_step: u64,
    /// The text of the stop that fired.
    fired: Option<String>,
    first: bool,
    overlap_max: f64,
    settle: SettleWatch,
    rest: RestTest,
    /// A resumed stage starts just after the record its checkpoint was taken at.
    skip_record: bool,
    dump: Option<DumpClock>,
    last_log: Instant,
    last_progress: Instant,
}

/// Where a stage's dumps stand.
struct DumpClock {
    spacing: RecordSpacing,
    last_coord: f64,
    last_step: u64,
    /// The memory of the last fresh record dumped, for the next.
    spare: Option<Record>,
}

impl StageLoop {
    /// The loop's state for a progress checkpoint, just after a record.
    fn progress(&self) -> StageProgress {
        StageProgress {
            index: self.clock.index,
            start_step: self.clock.start_step,
            start_time_s: self.clock.start_time_s,
            start_cell: self.clock.start_cell,
            reach_sign: self.reach_sign.clone(),
            stop_start: self.stop_start.clone(),
            watch: self.watch.counters(),
            last_coord: self.last_coord,
            last_record_step: self.last_record_step,
            overlap_max: self.overlap_max,
            settle: self.settle.clone(),
            rest: self.rest,
        }
    }
}

/// A stop atom reads an energy (settled, or a settle quantity).
fn needs_energy(stop: &[StopAtom]) -> bool {
    stop.iter().any(|a| match a {
        StopAtom::Settled { .. } => true,
        StopAtom::Reach { quantity, .. } | StopAtom::Compare { quantity, .. } => {
            is_settle_quantity(quantity)
        }
        _ => false,
    })
}

/// A stop atom or the bound reads the stress every step.
fn stress_each_step(stop: &[StopAtom], bound: Option<&MaxBound>) -> bool {
    stop.iter().any(|a| match a {
        StopAtom::Reach { quantity, .. } | StopAtom::Compare { quantity, .. } => {
            is_stress(quantity)
        }
        _ => false,
    }) || bound.is_some_and(|b| is_stress(&b.quantity))
}

impl Runner<'_> {
    /// Runs one stage: an instant, or steps until the stop condition or the bound.
    pub(super) fn stage(&mut self, index: u32, stage: &Stage) -> Result<(), RunError> {
        if self.instant_stage(index, stage)? {
            return Ok(());
        }
        let mut s = self.start_stage(index, stage)?;
        loop {
            let recorded = self.record_if_due(&mut s, stage)?;
            self.dump_if_due(&mut s, recorded)?;
            if s.fired.is_some() && !s.first {
                break;
            }
            s.first = false;
            if let Some(hit) = self.check_stops(&mut s, stage)? {
                s.fired = Some(hit);
                continue; // record this point, then stop
            }
            self.step(&mut s, stage)?;
        }
        self.finish_stage(stage, s)
    }

    /// Sets the stage's control (a resumed stage's is in the restored engine) and its loop
    /// state, restored from the progress checkpoint for a resumed stage.
    fn start_stage(&mut self, index: u32, stage: &Stage) -> Result<StageLoop, RunError> {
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
        let clock = self.stage_clock(index, stage, resumed.as_ref());
        let stop = stage.stop.clone().map(|s| s.any).unwrap_or_default();
        // A stage whose stop atoms read the stress every step has it summed in every force
        // pass; any other (its stress read at its records, its energies every 16 steps) has
        // each pass leave it, and a read forms it (the same numbers).
        self.engine
            .set_elastic_sums_every_step(stress_each_step(&stop, stage.max_bound.as_ref()));
        let rule = RecordSpacing::new(self.run.record, stage.kind);
        let stop_start = self.stop_start(&stop, &clock);
        let mut s = StageLoop {
            clock,
            reach_sign: vec![None; stop.len()],
            stop_start,
            needs_energy: needs_energy(&stop),
            watch: JamWatch::new(&self.run.detect, &rule),
            rule,
            prev: None,
            spare: None,
            last_coord: f64::NAN,
            last_record_step: 0,
            fired: None,
            first: true,
            overlap_max: 0.0,
            settle: SettleWatch::of(&stop),
            rest: RestTest::default(),
            skip_record: false,
            dump: None,
            last_log: Instant::now(),
            last_progress: Instant::now(),
            stop,
        };
        if let Some(r) = resumed {
            (s.reach_sign, s.stop_start) = (r.reach_sign, r.stop_start);
            s.watch.restore(r.watch);
            (s.last_coord, s.last_record_step) = (r.last_coord, r.last_record_step);
            (s.overlap_max, s.settle, s.rest) = (r.overlap_max, r.settle, r.rest);
            s.prev = Some(self.resumed_record()?);
            (s.first, s.skip_record) = (false, true);
        }
        s.dump = self.dumper.as_ref().map(|d| DumpClock {
            spacing: RecordSpacing::new(d.rule().every, stage.kind),
            last_coord: f64::NAN,
            last_step: 0,
            spare: None,
        });
        Ok(s)
    }

    /// Each stop atom's quantity now (its absolute value for `|q|`), where it has a target.
    fn stop_start(&self, stop: &[StopAtom], clock: &StageClock) -> Vec<Option<f64>> {
        stop.iter()
            .map(|a| {
                stop_target(a).and_then(|(q, _, abs)| {
                    self.quantity(q, clock, false)
                        .map(|v| if abs { v.abs() } else { v })
                })
            })
            .collect()
    }

    /// Where the stage starts: now, or where the resumed stage had started.
    fn stage_clock(
        &self,
        index: u32,
        stage: &Stage,
        resumed: Option<&StageProgress>,
    ) -> StageClock {
        let omega = stage.control.axes.iter().find_map(|a| match a {
            AxisControl::CyclicDeviator {
                omega_rad_per_s, ..
            } => Some(*omega_rad_per_s),
            _ => None,
        });
        StageClock {
            index,
            start_step: resumed.map_or(self.engine.step_count(), |r| r.start_step),
            start_time_s: resumed.map_or(self.engine.time_s(), |r| r.start_time_s),
            start_cell: resumed.map_or(*self.engine.cell(), |r| r.start_cell),
            omega_rad_per_s: omega,
        }
    }

    /// Records at the stage start, at the spacing of the record rule (or the fallback step
    /// spacing where the rule's coordinate does not move), and at the stop; checks the stop
    /// atoms that read the row, and writes a progress checkpoint when one is due. True if it
    /// recorded.
    fn record_if_due(&mut self, s: &mut StageLoop, stage: &Stage) -> Result<bool, RunError> {
        let steps_stage = self.engine.step_count() - s.clock.start_step;
        let coord = s.rule.coordinate(&self.engine, &s.clock);
        let due = !std::mem::take(&mut s.skip_record)
            && (s.first
                || s.fired.is_some()
                || s.rule
                    .due(coord, s.last_coord, steps_stage, s.last_record_step));
        if !due {
            return Ok(false);
        }
        let last = s.prev.as_ref().map(|(r, row)| (r, row));
        let (rec, row) = self.record(stage, &s.clock, last, s.spare.take())?;
        s.last_coord = coord;
        s.last_record_step = steps_stage;
        s.watch.push(&row);
        let row_hits = self.row_atoms(&s.stop, &mut s.reach_sign, &row, &s.watch);
        if let Some((old, _)) = s.prev.replace((rec, row)) {
            s.spare = Some(old);
        }
        if s.fired.is_none() {
            s.fired = row_hits;
        }
        if s.fired.is_none() && self.checkpoints.due() {
            self.write_progress(s.progress());
        }
        Ok(true)
    }

    /// Dumps at the stage start, at their own spacing, and at the stop (once per step); a dump
    /// that falls on a record (`recorded`) reuses it.
    fn dump_if_due(&mut self, s: &mut StageLoop, recorded: bool) -> Result<(), RunError> {
        let Some(d) = s.dump.as_mut() else {
            return Ok(());
        };
        let steps_stage = self.engine.step_count() - s.clock.start_step;
        let c = d.spacing.coordinate(&self.engine, &s.clock);
        let due = s.first
            || (steps_stage != d.last_step
                && (s.fired.is_some() || d.spacing.due(c, d.last_coord, steps_stage, d.last_step)));
        if !due {
            return Ok(());
        }
        let reuse = if recorded {
            s.prev.as_ref().map(|p| &p.0)
        } else {
            None
        };
        d.spare = self.dump(s.clock.index, reuse, d.spare.take())?;
        d.last_coord = c;
        d.last_step = steps_stage;
        Ok(())
    }

    /// The stops checked between steps: the settling quantity and `consolidate`'s rest test
    /// (every [`ENERGY_CHECK_STEPS`]), the cheap atoms (every step), then the bound. The text of
    /// the one that fired.
    fn check_stops(
        &mut self,
        s: &mut StageLoop,
        stage: &Stage,
    ) -> Result<Option<String>, RunError> {
        let steps_stage = self.engine.step_count() - s.clock.start_step;
        let check_energy = s.needs_energy && steps_stage.is_multiple_of(ENERGY_CHECK_STEPS);
        if check_energy {
            self.engine.settle().map_err(engine_err)?;
            if let Some(v) = s
                .settle
                .quantity()
                .and_then(|q| self.quantity(q, &s.clock, true))
            {
                s.settle.push(v);
            }
            if let Some(hit) = self.rest_test(&s.stop, &mut s.rest, &stage.control, &s.clock)? {
                return Ok(Some(hit));
            }
        }
        if let Some(hit) = self.cheap_atoms(&s.stop, &mut s.reach_sign, &s.clock, check_energy) {
            return Ok(Some(hit));
        }
        Ok(self.bound(s, stage, steps_stage))
    }

    /// The stage's bound (`max …`), once passed: a logged warning, and the stop.
    fn bound(&mut self, s: &StageLoop, stage: &Stage, steps_stage: u64) -> Option<String> {
        let b = stage.max_bound.as_ref()?;
        let v = self.quantity(&b.quantity, &s.clock, false).unwrap_or(0.0);
        if !(v.abs() > b.value || steps_stage >= b.max_steps) {
            return None;
        }
        let reached = s
            .settle
            .reached()
            .map_or(String::new(), |r| format!("; {r}"));
        let w = format!(
            "stage {} ({}) reached its bound ({} = {:.4e}, {} steps) before its stop condition \
             ({}); it reached phi = {:.5}, p = {:.4e} Pa{reached}; its transitions may be \
             incomplete",
            s.clock.index + 1,
            stage.kind.name(),
            b.quantity,
            v,
            steps_stage,
            s.stop
                .iter()
                .map(|a| a.to_string())
                .collect::<Vec<_>>()
                .join(" or "),
            self.engine.solid_fraction(),
            self.engine.stress_contact_pa().trace() / 3.0,
        );
        self.log.line(&format!("WARNING: {w}"));
        self.warnings.push(w);
        Some("bound".into())
    }

    /// One step; then the stop flag (every [`STOP_CHECK_STEPS`]), the progress display and
    /// the log line when their time has come.
    fn step(&mut self, s: &mut StageLoop, stage: &Stage) -> Result<(), RunError> {
        // The step's second half kick is done in the next step's first pass, unless a record
        // or an energy check settles the engine before it (the same numbers).
        self.engine.advance().map_err(engine_err)?;
        s.overlap_max = s.overlap_max.max(self.engine.max_overlap_ratio());
        let steps_now = self.engine.step_count() - s.clock.start_step;
        if steps_now.is_multiple_of(STOP_CHECK_STEPS) && self.hooks.stop.load(Ordering::Relaxed) {
            return Err(RunError {
                message: format!("interrupted after {steps_now} steps of the stage"),
                interrupted: true,
            });
        }
        if steps_now.is_multiple_of(64)
            && s.last_progress.elapsed().as_secs_f64() >= UPDATE_INTERVAL_S
        {
            s.last_progress = Instant::now();
            let index = s.clock.index;
            self.report_progress(index, stage, &s.clock, &s.stop, &s.stop_start, &s.settle);
        }
        if s.last_log.elapsed().as_secs_f64() > LOG_INTERVAL_S {
            s.last_log = Instant::now();
            self.log_progress(s.clock.index, stage, &s.clock);
        }
        Ok(())
    }

    /// The stage's end: the engine settled, the overlap warning, the log line of the stop.
    fn finish_stage(&mut self, stage: &Stage, s: StageLoop) -> Result<(), RunError> {
        // (A stage stops after a record, which settles; this keeps it so if that changes.)
        self.engine.settle().map_err(engine_err)?;
        self.warn_large_overlap(s.clock.index, stage, s.overlap_max);
        self.log.line(&format!(
            "stage {} ({}) stopped on {} at phi = {:.5}, p = {:.4e} Pa, q = {:.4e} Pa after {} \
             steps",
            s.clock.index + 1,
            stage.kind.name(),
            s.fired.unwrap_or_default(),
            self.engine.solid_fraction(),
            self.engine.stress_contact_pa().trace() / 3.0,
            q_of(&self.engine.stress_contact_pa()),
            self.engine.step_count() - s.clock.start_step
        ));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::Compare;

    fn reach(q: &str) -> StopAtom {
        StopAtom::Reach {
            quantity: q.into(),
            value: 1.0,
        }
    }

    #[test]
    fn energies_are_checked_for_settle_quantities_and_consolidate_only() {
        assert!(!needs_energy(&[reach("phi"), StopAtom::Jammed]));
        assert!(needs_energy(&[reach("phi"), reach("e_kin")]));
        let below = StopAtom::Compare {
            quantity: "unbalanced_force".into(),
            op: Compare::Less,
            value: 1e-4,
            abs: false,
        };
        assert!(needs_energy(&[below]));
        let settled = StopAtom::Settled {
            p_target_pa: 1e5,
            rel_tol: 0.01,
            unbalanced_force_below: 1e-4,
        };
        assert!(needs_energy(std::slice::from_ref(&settled)));
        // `consolidate`'s stop reads p from its rest test, not every step.
        assert!(!stress_each_step(&[settled], None));
    }

    #[test]
    fn the_stress_is_summed_every_step_for_a_stress_stop_or_bound() {
        assert!(stress_each_step(&[reach("p")], None));
        assert!(stress_each_step(&[reach("sigma_xz")], None));
        assert!(!stress_each_step(
            &[reach("phi"), reach("coord_star")],
            None
        ));
        let bound = |q: &str| MaxBound {
            quantity: q.into(),
            value: 1e6,
            max_steps: 1000,
        };
        assert!(stress_each_step(&[reach("phi")], Some(&bound("q"))));
        assert!(!stress_each_step(
            &[reach("phi")],
            Some(&bound("eps_a_stage"))
        ));
    }
}
