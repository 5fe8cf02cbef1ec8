//! The spacing of a stage's records (and dumps): the record rule's coordinate, its spacing, and
//! a fallback step spacing where that coordinate does not move.

use super::stage_clock::StageClock;
use crate::criteria::stress_strain::strains;
use crate::engine::Engine;
use crate::program::{RecordRule, StageKind};

/// The spacing of records in a stage: the rule's coordinate and step, plus a fallback step
/// spacing for stages in which that coordinate does not move (a `relax` under `every … phi`).
pub(super) struct RecordSpacing {
    pub(super) measure: Measure,
    pub(super) spacing: f64,
    pub(super) fallback_steps: u64,
}

/// The coordinate a record rule is spaced in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Measure {
    Phi,
    StageStrain,
    Cycle,
    Time,
    Steps,
}

/// Steps between records where the rule's coordinate does not move.
const FALLBACK_RECORD_STEPS: u64 = 2000;

impl RecordSpacing {
    /// The spacing of `rule` in a stage of `kind`.
    pub(super) fn new(rule: RecordRule, kind: StageKind) -> RecordSpacing {
        let (measure, spacing) = match rule {
            RecordRule::Steps { n } => (Measure::Steps, n.max(1) as f64),
            RecordRule::Phi { dphi } => (Measure::Phi, dphi),
            RecordRule::Strain { dstrain } => (Measure::StageStrain, dstrain),
            RecordRule::Cycles { dcycles } => (Measure::Cycle, dcycles),
            RecordRule::Time { dt_s } => (Measure::Time, dt_s),
        };
        let moves = match (measure, kind) {
            (Measure::Phi, StageKind::Relax | StageKind::Triaxial | StageKind::Cyclic) => false,
            (Measure::Phi, StageKind::Shear) => false,
            (Measure::Cycle, k) => k == StageKind::Cyclic,
            (Measure::StageStrain, StageKind::Relax) => false,
            _ => true,
        };
        RecordSpacing {
            measure,
            spacing,
            fallback_steps: if moves {
                u64::MAX
            } else {
                FALLBACK_RECORD_STEPS
            },
        }
    }

    /// Whether a record is due at coordinate `coord` and stage step `step`, the last one
    /// having been at `last_coord` and `last_step`: the coordinate has moved by the spacing
    /// (less a round-off of 1e-9 of it), or the fallback steps have passed.
    pub(super) fn due(&self, coord: f64, last_coord: f64, step: u64, last_step: u64) -> bool {
        (coord - last_coord).abs() >= self.spacing * (1.0 - 1e-9)
            || step - last_step >= self.fallback_steps
    }

    /// The current value of the rule's coordinate.
    pub(super) fn coordinate(&self, e: &Engine, clock: &StageClock) -> f64 {
        match self.measure {
            Measure::Phi => e.solid_fraction(),
            Measure::StageStrain => match strains(e.cell(), &clock.start_cell) {
                // The stage's natural strain: the largest of the axial, volumetric and shear
                // measures, so every kind of stage moves it.
                Ok(s) => s.eps_a.abs().max(s.eps_v.abs()).max(s.gamma.abs()),
                Err(_) => 0.0,
            },
            Measure::Cycle => clock.cycle(e.time_s()).unwrap_or(0.0),
            Measure::Time => e.time_s(),
            Measure::Steps => e.step_count() as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steps (of `n`) at which a stage records, its coordinate at step k being
    /// `coordinate(k)`: the first step, then each step [`RecordSpacing::due`] says.
    fn record_steps(rule: &RecordSpacing, n: u64, coordinate: impl Fn(u64) -> f64) -> Vec<u64> {
        let mut steps = vec![0];
        let (mut last_coord, mut last_step) = (coordinate(0), 0);
        for k in 1..n {
            if rule.due(coordinate(k), last_coord, k, last_step) {
                steps.push(k);
                (last_coord, last_step) = (coordinate(k), k);
            }
        }
        steps
    }

    #[test]
    fn a_phi_rule_records_every_dphi_of_a_compression() {
        let rule = RecordSpacing::new(RecordRule::Phi { dphi: 1e-3 }, StageKind::Compress);
        assert_eq!(rule.measure, Measure::Phi);
        assert_eq!(rule.fallback_steps, u64::MAX);
        // φ rises by 2.5e-4 a step: a record every fourth step (round-off of 0.601 − 0.600
        // below 1e-3 still counts).
        let steps = record_steps(&rule, 13, |k| 0.600 + 2.5e-4 * k as f64);
        assert_eq!(steps, [0, 4, 8, 12]);
    }

    #[test]
    fn a_time_rule_measures_from_the_last_record_not_a_grid() {
        let rule = RecordSpacing::new(RecordRule::Time { dt_s: 1e-3 }, StageKind::Relax);
        assert_eq!(rule.measure, Measure::Time);
        // 4e-4 s a step: the first record due at 1.2e-3 s (step 3), the next 1e-3 s later,
        // at 2.4e-3 s (step 6), not at 2e-3 s.
        let steps = record_steps(&rule, 10, |k| 4e-4 * k as f64);
        assert_eq!(steps, [0, 3, 6, 9]);
    }

    #[test]
    fn a_strain_rule_in_a_relax_falls_back_to_steps() {
        let rule = RecordSpacing::new(RecordRule::Strain { dstrain: 1e-3 }, StageKind::Relax);
        assert_eq!(rule.measure, Measure::StageStrain);
        assert_eq!(rule.fallback_steps, FALLBACK_RECORD_STEPS);
        // A relax does not strain the cell: records every 2000 steps.
        let steps = record_steps(&rule, 6001, |_| 0.0);
        assert_eq!(steps, [0, 2000, 4000, 6000]);
        // A triaxial stage strains it: no fallback.
        let moving = RecordSpacing::new(RecordRule::Strain { dstrain: 1e-3 }, StageKind::Triaxial);
        assert_eq!(moving.fallback_steps, u64::MAX);
    }

    #[test]
    fn phi_and_cycle_rules_fall_back_where_their_coordinate_stands_still() {
        let phi = |kind| RecordSpacing::new(RecordRule::Phi { dphi: 1e-3 }, kind).fallback_steps;
        for kind in [
            StageKind::Relax,
            StageKind::Triaxial,
            StageKind::Cyclic,
            StageKind::Shear,
        ] {
            assert_eq!(phi(kind), FALLBACK_RECORD_STEPS, "{kind:?}");
        }
        assert_eq!(phi(StageKind::Decompress), u64::MAX);
        let cycles =
            |kind| RecordSpacing::new(RecordRule::Cycles { dcycles: 0.05 }, kind).fallback_steps;
        assert_eq!(cycles(StageKind::Cyclic), u64::MAX);
        assert_eq!(cycles(StageKind::Compress), FALLBACK_RECORD_STEPS);
    }

    #[test]
    fn a_step_rule_of_zero_records_every_step() {
        let rule = RecordSpacing::new(RecordRule::Steps { n: 0 }, StageKind::Compress);
        assert_eq!((rule.measure, rule.spacing), (Measure::Steps, 1.0));
        let steps = record_steps(&rule, 4, |k| k as f64);
        assert_eq!(steps, [0, 1, 2, 3]);
        let rule = RecordSpacing::new(RecordRule::Steps { n: 500 }, StageKind::Compress);
        assert_eq!(record_steps(&rule, 1200, |k| k as f64), [0, 500, 1000]);
    }
}
