//! The stress reference detector `stress`: p rises above / falls below `p_tol` ("nil stress",
//! the stress–strain column of the paper's Table 3 for GI–GIV, §2.2–2.3).
//!
//! Owns: that one rule. It is also what the `jammed` / `unjammed` stop conditions mean.

use super::crossing::HeldWatch;
use super::{is_dynamic, DetectConfig, Direction, Sense, StageView, Transition};

/// Detector id.
pub const ID: &str = "stress";

/// The mean stress p crosses `p_tol`, held for `persist` records, interpolated linearly in p.
/// In a jamming stage a record whose network flows ([`is_dynamic`]: a gas whose collisions
/// carry p above `p_tol`) does not count as jammed, so such a crossing is not the transition.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let p: Vec<Option<f64>> = view
        .rows()
        .iter()
        .map(|r| match view.direction {
            // NOTE: a flowing record is held below the threshold rather than dropped, so the
            // crossing is still interpolated in p where the network turns static.
            Direction::Jamming if is_dynamic(r) => Some(r.p.min(0.0)),
            _ => Some(r.p),
        })
        .collect();
    view.threshold_at_records(ID, &p, cfg.p_tol_pa, cfg.persist)
}

/// The stress reference applied during a run, for the `jammed` / `unjammed` stop conditions:
/// the stage direction comes from the first record, and the watch says when p has crossed
/// `p_tol` and held for `persist` records — the record at which [`detect`] run on the finished
/// stage would see its held run complete.
#[derive(Clone, Debug)]
pub struct StressWatch {
    p_tol_pa: f64,
    direction: Option<Direction>,
    watch: HeldWatch,
}

impl StressWatch {
    /// A watch for one stage.
    pub fn new(p_tol_pa: f64, persist: usize) -> StressWatch {
        StressWatch {
            p_tol_pa,
            direction: None,
            watch: HeldWatch::new(persist),
        }
    }

    /// Takes the mean stress (Pa) of the stage's next record; true once the stage has jammed
    /// (if it started stress-free) or unjammed (if it started stressed).
    pub fn push(&mut self, p_pa: f64) -> bool {
        let direction = *self.direction.get_or_insert(if p_pa < self.p_tol_pa {
            Direction::Jamming
        } else {
            Direction::Unjamming
        });
        self.watch
            .push(Sense::of(direction).holds(p_pa, self.p_tol_pa))
    }

    /// The stage's direction, once it has a record.
    pub fn direction(&self) -> Option<Direction> {
        self.direction
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::detect::{split_stages, test_row};

    #[test]
    fn a_gas_then_jam_compression_is_jamming_whatever_its_first_pressure() {
        // A fast compression from φ = 0.45: the gas's collisions carry p = 396 Pa at the first
        // record, above p_tol = 100 Pa, and rise with φ; the kinetic energy dominates
        // (energy_ratio 50) until the network turns static at φ = 0.60, where p leaves the
        // gas and rises elastically, crossing p_tol (again) at φ_J = 0.6025 by construction.
        let cfg = DetectConfig {
            p_tol_pa: 100.0,
            ..DetectConfig::default()
        };
        let rows: Vec<_> = (0..41)
            .map(|i| {
                let phi = 0.45 + 0.005 * i as f64;
                let mut r = test_row(0, "compress", 100 * i, phi);
                r.e_pot = 1.0;
                if phi < 0.6 - 1e-9 {
                    r.p = 396.0 + 1e3 * (phi - 0.45);
                    r.energy_ratio = Some(50.0);
                } else {
                    r.p = 4e4 * (phi - 0.6);
                    r.energy_ratio = Some(1e-3);
                }
                r
            })
            .collect();
        let stages = split_stages(&rows).unwrap();
        let view = StageView::new(&stages[0], &cfg);
        assert_eq!(view.direction, Direction::Jamming);
        let t = detect(&view, &cfg);
        assert!(t.fired && !t.ambiguous, "{t:?}");
        // Not at the gas's first record (0.45) nor anywhere in the gas: at the static network.
        let v = t.value.unwrap();
        assert!((v - 0.6025).abs() < 1e-9, "{v}");
        // The same stressed records with a static network start jammed: unjamming.
        let mut still = rows.clone();
        for r in &mut still {
            r.energy_ratio = Some(1e-3);
        }
        let stages = split_stages(&still).unwrap();
        assert_eq!(
            StageView::new(&stages[0], &cfg).direction,
            Direction::Unjamming
        );
    }

    #[test]
    fn jams_after_p_holds_above_p_tol_for_persist_records() {
        let mut w = StressWatch::new(1e3, 3);
        let p = [0.0, 10.0, 2e3, 10.0, 1.5e3, 2e3, 3e3, 4e3];
        let fired: Vec<bool> = p.iter().map(|&p| w.push(p)).collect();
        assert_eq!(w.direction(), Some(Direction::Jamming));
        // The blip at record 2 does not count; the held run starts at 4, complete at 6.
        assert_eq!(
            fired,
            [false, false, false, false, false, false, true, true]
        );
    }

    #[test]
    fn a_stressed_start_unjams() {
        let mut w = StressWatch::new(1e3, 2);
        let fired: Vec<bool> = [5e4, 2e3, 900.0, 10.0].iter().map(|&p| w.push(p)).collect();
        assert_eq!(w.direction(), Some(Direction::Unjamming));
        assert_eq!(fired, [false, false, false, true]);
    }
}
