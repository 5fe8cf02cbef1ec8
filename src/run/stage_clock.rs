//! Where a stage started, for stage-relative coordinates (strain, time, steps, cycles).

use crate::math::Matrix;

/// Where a stage started, for stage-relative coordinates.
#[derive(Clone, Copy, Debug)]
pub(super) struct StageClock {
    pub(super) index: u32,
    pub(super) start_step: u64,
    pub(super) start_time_s: f64,
    pub(super) start_cell: Matrix,
    pub(super) omega_rad_per_s: Option<f64>,
}

impl StageClock {
    /// Cycles of the stage's cyclic loading done at `time_s`, if it has one.
    pub(super) fn cycle(&self, time_s: f64) -> Option<f64> {
        self.omega_rad_per_s
            .map(|w| w * (time_s - self.start_time_s) / (2.0 * std::f64::consts::PI))
    }
}
