//! The interface a run reports its progress through: a snapshot of the run ([`RunProgress`]),
//! sent at most every [`UPDATE_INTERVAL_S`] of wall time, never per step.
//!
//! Owns: the [`Progress`] trait, [`NoProgress`] and the fraction of a stop's way. May not touch:
//! any display (the batch's bars implement the trait).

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
