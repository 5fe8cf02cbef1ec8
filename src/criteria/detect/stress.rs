//! The stress reference detector `stress`: p rises above / falls below `p_tol` ("nil stress",
//! the stress–strain column of the paper's Table 3 for GI–GIV, §2.2–2.3).
//!
//! Owns: that one rule. It is also what the `jammed` / `unjammed` stop conditions mean.

use super::crossing::HeldWatch;
use super::{DetectConfig, Direction, Sense, StageView, Transition};

/// Detector id.
pub const ID: &str = "stress";

/// The mean stress p crosses `p_tol`, held for `persist` records, interpolated linearly in p.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Transition {
    let p: Vec<Option<f64>> = view.rows().iter().map(|r| Some(r.p)).collect();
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
