//! Hooks of the integration tests on the engine (feature `testing`, off by default): a time
//! step set without its check, and whether the elastic sums were left to a read.
//!
//! Owns: nothing of the state. May not touch: the step's phases.

use super::Engine;

impl Engine {
    /// Test hook: sets the time step without the up-front check, so that a test can drive
    /// the run into the instability the guard of [`super::stability`] must catch.
    pub fn set_time_step_unchecked(&mut self, dt_s: f64) {
        self.settle_before_change();
        self.dt_s = dt_s;
    }

    /// Test hook: the last pass left its elastic sums to the read that asks for them
    /// ([`Engine::set_elastic_sums_every_step`]) and no read has formed them yet.
    pub fn elastic_sums_left(&self) -> bool {
        self.elastic_sums_left
            .as_ref()
            .is_some_and(|formed| formed.get().is_none())
    }
}
