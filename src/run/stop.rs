//! Stop conditions of a stage: the atoms read every step from the engine, those that wait for
//! a record's row, `consolidate`'s rest test, and the crossing and comparison rules they share.
//!
//! Owns: when an atom fires. May not touch: the engine's state beyond the cell control that
//! the rest test holds and releases.

use super::convert::engine_control;
use super::jam_watch::JamWatch;
use super::quantity::{is_cheap, row_value};
use super::runner::Runner;
use super::settle::{is_settle_quantity, slowest_period_steps, RestAction, RestTest};
use super::stage_clock::StageClock;
use super::{err, RunError};
use crate::criteria::series::SeriesRow;
use crate::engine;
use crate::program::{self, Compare, StopAtom};

/// A `quantity = value` stop: true once `v` has crossed or hit `target`; the first value seen
/// fixes the side it starts on (`sign`).
pub(super) fn reached(sign: &mut Option<f64>, v: f64, target: f64) -> bool {
    let s = (v - target).signum();
    match *sign {
        None => {
            *sign = Some(s);
            false
        }
        Some(s0) => s != s0 || v == target,
    }
}

/// A `quantity < value` / `> value` stop (on |quantity| with `abs`).
pub(super) fn compared(v: f64, op: Compare, value: f64, abs: bool) -> bool {
    let v = if abs { v.abs() } else { v };
    match op {
        Compare::Less => v < value,
        Compare::Greater => v > value,
    }
}

/// Whether `Runner::quantity` gives this quantity from the engine (the cheap ones and the
/// contact count's `coord_cr`): a Reach atom on it is checked every step, any other waits for
/// a record's row.
pub(super) fn evaluated_each_step(name: &str) -> bool {
    is_cheap(name) || name == "coord_cr"
}

/// The quantity and target value of a stop atom that has one (and whether it is an absolute
/// value); only quantities the runner evaluates from the engine.
pub(super) fn stop_target(atom: &StopAtom) -> Option<(&str, f64, bool)> {
    match atom {
        StopAtom::Reach { quantity, value } if is_cheap(quantity) => {
            Some((quantity.as_str(), *value, false))
        }
        StopAtom::Compare {
            quantity,
            value,
            abs,
            ..
        } if is_cheap(quantity) => Some((quantity.as_str(), *value, *abs)),
        StopAtom::Settled { p_target_pa, .. } => Some(("p", *p_target_pa, false)),
        _ => None,
    }
}

impl Runner<'_> {
    /// Stop atoms that need a record's row (any series column, jammed, unjammed). A Reach
    /// (`=`) on a column the engine does not give every step (`coord_star = 4`) is reached
    /// when the column's value at a record is on the other side of the target from its first
    /// recorded value, or equal to it; `reach_sign` holds that first side (the per-step atoms
    /// never touch these entries).
    pub(super) fn row_atoms(
        &self,
        stop: &[StopAtom],
        reach_sign: &mut [Option<f64>],
        row: &SeriesRow,
        watch: &JamWatch,
    ) -> Option<String> {
        for (k, atom) in stop.iter().enumerate() {
            match atom {
                StopAtom::Jammed if watch.jammed() => return Some(atom.to_string()),
                StopAtom::Unjammed if watch.unjammed() => return Some(atom.to_string()),
                StopAtom::Reach { quantity, value } if !evaluated_each_step(quantity) => {
                    let Some(v) = row_value(row, quantity) else {
                        continue;
                    };
                    if reached(&mut reach_sign[k], v, *value) {
                        return Some(atom.to_string());
                    }
                }
                StopAtom::Compare {
                    quantity,
                    op,
                    value,
                    abs,
                } if !is_cheap(quantity)
                    && row_value(row, quantity).is_some_and(|v| compared(v, *op, *value, *abs)) =>
                {
                    return Some(atom.to_string());
                }
                _ => {}
            }
        }
        None
    }

    /// Stop atoms evaluated every step from the engine's cheap observables.
    pub(super) fn cheap_atoms(
        &self,
        stop: &[StopAtom],
        reach_sign: &mut [Option<f64>],
        clock: &StageClock,
        check_energy: bool,
    ) -> Option<String> {
        for (k, atom) in stop.iter().enumerate() {
            match atom {
                StopAtom::Reach { quantity, value } => {
                    // Not available this step (an energy between its checks): the other atoms
                    // still count.
                    let Some(v) = self.quantity(quantity, clock, check_energy) else {
                        continue;
                    };
                    if reached(&mut reach_sign[k], v, *value) {
                        return Some(atom.to_string());
                    }
                }
                StopAtom::Compare {
                    quantity,
                    op,
                    value,
                    abs,
                } if is_cheap(quantity) => {
                    let energy = is_settle_quantity(quantity);
                    if energy && !check_energy {
                        continue;
                    }
                    if self
                        .quantity(quantity, clock, check_energy)
                        .is_some_and(|v| compared(v, *op, *value, *abs))
                    {
                        return Some(atom.to_string());
                    }
                }
                _ => {}
            }
        }
        None
    }

    /// `consolidate`'s stop ([`RestTest`]): p within `rel_tol` of its target and the network
    /// balanced, then held so at fixed volume for a period of the slowest mode. Holds the cell
    /// and gives it back to the stage's servo as the test asks. The atom's text when settled.
    pub(super) fn rest_test(
        &mut self,
        stop: &[StopAtom],
        rest: &mut RestTest,
        control: &program::CellControl,
        clock: &StageClock,
    ) -> Result<Option<String>, RunError> {
        let Some((atom, p_target_pa, rel_tol, unbalanced_force_below)) =
            stop.iter().find_map(|a| match a {
                StopAtom::Settled {
                    p_target_pa,
                    rel_tol,
                    unbalanced_force_below,
                } => Some((a, p_target_pa, rel_tol, unbalanced_force_below)),
                _ => None,
            })
        else {
            return Ok(None);
        };
        let p = self.engine.stress_contact_pa().trace() / 3.0;
        let in_tolerance = (p - p_target_pa).abs() <= rel_tol * p_target_pa.abs();
        let balanced = self
            .quantity("unbalanced_force", clock, true)
            .is_some_and(|r| r < *unbalanced_force_below);
        let step = self.engine.step_count() - clock.start_step;
        match rest.judge(step, in_tolerance, balanced, self.slowest_period_steps()) {
            RestAction::Keep => Ok(None),
            RestAction::Settled => Ok(Some(atom.to_string())),
            RestAction::Hold => {
                self.engine
                    .set_control(engine::CellControl::hold())
                    .map_err(|e| err(e.to_string()))?;
                Ok(None)
            }
            RestAction::Release => {
                let control = engine_control(control, p)?;
                self.engine
                    .set_control(control)
                    .map_err(|e| err(e.to_string()))?;
                Ok(None)
            }
        }
    }

    /// One period of the packing's slowest mode, in steps ([`slowest_period_steps`]).
    pub(super) fn slowest_period_steps(&self) -> u64 {
        let e = &self.engine;
        slowest_period_steps(
            e.cell().determinant().abs().cbrt(),
            self.d50_m,
            e.mean_mass_kg(),
            e.material().kn_n_per_m,
            e.dt_s(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reach_fires_once_the_value_crosses_or_hits_its_target() {
        // φ from below towards 0.64: the first value fixes the side, below.
        let mut sign = None;
        assert!(!reached(&mut sign, 0.60, 0.64));
        assert_eq!(sign, Some(-1.0));
        assert!(!reached(&mut sign, 0.63, 0.64));
        assert!(reached(&mut sign, 0.65, 0.64), "crossed");
        // From above (p falling to 1 kPa): hitting the target exactly fires.
        let mut sign = None;
        assert!(!reached(&mut sign, 5e3, 1e3));
        assert!(!reached(&mut sign, 2e3, 1e3));
        assert!(reached(&mut sign, 1e3, 1e3), "hit");
    }

    #[test]
    fn a_reach_that_starts_exactly_at_its_target_fires_only_below_it_or_back_at_it() {
        // The first value on the target counts as above it (the sign of +0 is +1): going up
        // never fires, coming back to the target or below it does.
        let mut sign = None;
        assert!(
            !reached(&mut sign, 0.64, 0.64),
            "the first value never fires"
        );
        assert_eq!(sign, Some(1.0));
        assert!(!reached(&mut sign, 0.65, 0.64));
        assert!(reached(&mut sign, 0.64, 0.64));
        let mut sign = Some(1.0);
        assert!(reached(&mut sign, 0.63, 0.64));
    }

    #[test]
    fn a_comparison_is_strict_and_reads_the_absolute_value_with_abs() {
        assert!(compared(0.04, Compare::Less, 0.05, false));
        assert!(!compared(0.05, Compare::Less, 0.05, false));
        assert!(!compared(0.05, Compare::Greater, 0.05, false));
        assert!(compared(2.1e6, Compare::Greater, 2e6, false));
        // |eps_a| > 0.05 of an extension.
        assert!(!compared(-0.06, Compare::Greater, 0.05, false));
        assert!(compared(-0.06, Compare::Greater, 0.05, true));
        assert!(!compared(-0.06, Compare::Less, 0.05, true));
    }

    #[test]
    fn stop_targets_are_those_of_cheap_quantities_and_of_consolidate() {
        let reach = |q: &str| StopAtom::Reach {
            quantity: q.into(),
            value: 0.64,
        };
        assert_eq!(stop_target(&reach("phi")), Some(("phi", 0.64, false)));
        // A row's column (a record's value) has no per-step value to show.
        assert_eq!(stop_target(&reach("coord_star")), None);
        assert_eq!(stop_target(&reach("coord_cr")), None);
        let compare = StopAtom::Compare {
            quantity: "eps_a".into(),
            op: Compare::Greater,
            value: 0.05,
            abs: true,
        };
        assert_eq!(stop_target(&compare), Some(("eps_a", 0.05, true)));
        let settled = StopAtom::Settled {
            p_target_pa: 1e5,
            rel_tol: 0.01,
            unbalanced_force_below: 1e-4,
        };
        assert_eq!(stop_target(&settled), Some(("p", 1e5, false)));
        assert_eq!(stop_target(&StopAtom::Jammed), None);
        assert_eq!(stop_target(&StopAtom::Unjammed), None);
    }

    #[test]
    fn the_contact_count_is_read_every_step_though_not_cheap() {
        assert!(evaluated_each_step("coord_cr"));
        assert!(evaluated_each_step("phi"));
        assert!(evaluated_each_step("unbalanced_force"));
        assert!(!evaluated_each_step("coord_star"));
        assert!(!evaluated_each_step("w2_micro"));
    }
}
