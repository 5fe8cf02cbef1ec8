//! Where a batch stands, for the person watching it: an overall bar (runs done / total, ETA)
//! and one bar per active run (stage, the stop condition's progress, steps per second) on a
//! terminal; nothing extra otherwise (the runs' periodic log lines stay).
//!
//! Owns: the [`Progress`] interface the runner reports through, and its two displays. May not
//! touch: the run itself — the runner calls [`Progress::update`] at most every
//! [`UPDATE_INTERVAL_S`] of wall time, never per step, and does not know about indicatif.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::BTreeMap;
use std::sync::Mutex;

/// Wall time between two progress updates of one run (seconds).
pub const UPDATE_INTERVAL_S: f64 = 0.2;

/// A snapshot of one run in progress.
#[derive(Clone, Debug, PartialEq)]
pub struct RunProgress {
    /// Index of the current stage.
    pub stage: u32,
    /// The current stage's kind (`compress`, `triaxial`, …).
    pub stage_kind: String,
    /// Stages of the run.
    pub n_stages: usize,
    /// The stop condition's progress, e.g. `phi 0.612 → 0.630` (empty when it has no target).
    pub stop_text: String,
    /// Fraction of the stage's way from its start to the stop target, in [0, 1], when known.
    pub stop_fraction: Option<f64>,
    /// Integration steps per second of wall time, the run so far.
    pub steps_per_s: f64,
}

/// What the batch reports to; implementations must be cheap and thread-safe (runs report
/// from rayon's threads).
pub trait Progress: Sync {
    /// The batch will handle `total` runs.
    fn batch_started(&self, _total: usize) {}
    /// A run started executing.
    fn run_started(&self, _key: &str) {}
    /// A running run's state (at most every [`UPDATE_INTERVAL_S`]).
    fn update(&self, _key: &str, _p: &RunProgress) {}
    /// A run ended (done, cached, failed or interrupted): `how` says which.
    fn run_finished(&self, _key: &str, _how: &str) {}
}

/// No display: the runs' `log.txt` lines (and their echo on stderr) are all.
pub struct NoProgress;

impl Progress for NoProgress {}

/// The fraction of the way from `start` to `target` that `value` has gone, clamped to [0, 1];
/// `None` when start and target coincide (no way to go) or a number is not finite.
pub fn fraction_towards(start: f64, value: f64, target: f64) -> Option<f64> {
    let way = target - start;
    if !(way.is_finite() && value.is_finite()) || way == 0.0 {
        return None;
    }
    Some(((value - start) / way).clamp(0.0, 1.0))
}

/// indicatif bars on stderr: one overall, one per active run.
pub struct Bars {
    multi: MultiProgress,
    overall: ProgressBar,
    runs: Mutex<BTreeMap<String, ProgressBar>>,
}

/// Resolution of a run bar (positions per stage's way).
const RUN_BAR_LENGTH: u64 = 1000;

impl Bars {
    /// Bars drawn on stderr (call only when stderr is a terminal).
    pub fn new() -> Bars {
        let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
        let overall = multi.add(ProgressBar::new(0));
        overall.set_style(
            ProgressStyle::with_template(
                "runs {pos}/{len} [{bar:30}] {elapsed_precise} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        // Redraw once a second so that elapsed time and ETA move between run ends.
        overall.enable_steady_tick(std::time::Duration::from_secs(1));
        Bars {
            multi,
            overall,
            runs: Mutex::new(BTreeMap::new()),
        }
    }
}

impl Default for Bars {
    fn default() -> Self {
        Bars::new()
    }
}

impl Progress for Bars {
    fn batch_started(&self, total: usize) {
        self.overall.set_length(total as u64);
    }

    fn run_started(&self, key: &str) {
        let bar = self.multi.add(ProgressBar::new(RUN_BAR_LENGTH));
        bar.set_style(
            ProgressStyle::with_template("  {prefix:24} [{bar:20}] {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(key.to_string());
        bar.set_message("starting");
        if let Ok(mut m) = self.runs.lock() {
            m.insert(key.to_string(), bar);
        }
    }

    fn update(&self, key: &str, p: &RunProgress) {
        let Ok(m) = self.runs.lock() else { return };
        let Some(bar) = m.get(key) else { return };
        bar.set_position((p.stop_fraction.unwrap_or(0.0) * RUN_BAR_LENGTH as f64) as u64);
        bar.set_message(format!(
            "stage {}/{} {}: {}  {:.0} steps/s",
            p.stage + 1,
            p.n_stages,
            p.stage_kind,
            p.stop_text,
            p.steps_per_s
        ));
    }

    fn run_finished(&self, key: &str, how: &str) {
        if let Ok(mut m) = self.runs.lock() {
            if let Some(bar) = m.remove(key) {
                bar.finish_and_clear();
                self.multi.remove(&bar);
            }
        }
        let _ = self.multi.println(format!("{key}: {how}"));
        self.overall.inc(1);
    }
}

impl Drop for Bars {
    fn drop(&mut self) {
        self.overall.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fraction_of_a_compression_and_of_a_decreasing_target() {
        // phi from 0.600 towards 0.640: at 0.610 a quarter of the way.
        let f = fraction_towards(0.600, 0.610, 0.640).unwrap();
        assert!((f - 0.25).abs() < 1e-12, "{f}");
        // p from 1e5 Pa down to 1e3 Pa: at 5.05e4 Pa half way.
        let f = fraction_towards(1e5, 5.05e4, 1e3).unwrap();
        assert!((f - 0.5).abs() < 1e-12, "{f}");
        // Overshoot clamps; no way to go is unknown.
        assert_eq!(fraction_towards(0.0, 2.0, 1.0), Some(1.0));
        assert_eq!(fraction_towards(0.0, -1.0, 1.0), Some(0.0));
        assert_eq!(fraction_towards(1.0, 1.0, 1.0), None);
        assert_eq!(fraction_towards(0.0, f64::NAN, 1.0), None);
    }
}
