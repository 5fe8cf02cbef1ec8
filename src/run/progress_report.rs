//! What a stage tells the person watching: the progress display's snapshot, the periodic log
//! line, and the warning of a large overlap.
//!
//! Owns: the texts. May not touch: the run's state (these only read it).

use super::progress::{fraction_towards, RunProgress};
use super::quantity::{q_of, show};
use super::runner::Runner;
use super::settle::SettleWatch;
use super::stage_clock::StageClock;
use super::stop::stop_target;
use crate::engine::stability::LARGE_OVERLAP_RATIO;
use crate::program::{Stage, StopAtom};

impl Runner<'_> {
    /// The stage's warning, once, when its largest overlap passed
    /// [`LARGE_OVERLAP_RATIO`]: a steady state, but a stress high for `k_n`.
    pub(super) fn warn_large_overlap(&mut self, index: u32, stage: &Stage, overlap_max: f64) {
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
    pub(super) fn report_progress(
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

    /// The periodic log line of a stage in progress.
    pub(super) fn log_progress(&self, index: u32, stage: &Stage, clock: &StageClock) {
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
}
