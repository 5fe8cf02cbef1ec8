//! The `jammed` / `unjammed` stop conditions, counted over a stage's records.

use super::progress_checkpoint::WatchCounters;
use super::record_spacing::{Measure, RecordSpacing};
use crate::criteria::series::SeriesRow;
use crate::program;

/// The `jammed` / `unjammed` stop conditions. The condition is met where the stress
/// reference holds: `persist` consecutive records jammed (`p ≥ p_tol` with a static network,
/// `energy_ratio < 1`, so a gas whose collisions carry p above `p_tol` is not jammed) or
/// stress-free (`p < p_tol`). The stage then runs on by a margin, so that every detector that
/// can still fire gets its own held run: `2 × persist` records, or `w2_hold` of the stage
/// coordinate (`w2_hold_cycles` in cycles) for the W2 sign rule, whichever is longer.
pub(super) struct JamWatch {
    p_tol_pa: f64,
    persist: u32,
    margin: u32,
    above: u32,
    below: u32,
    seen: u32,
    jammed_at: Option<u32>,
    unjammed_at: Option<u32>,
}

impl JamWatch {
    /// The watch of a stage with the run's detect settings and the stage's record spacing.
    pub(super) fn new(detect: &program::DetectSpec, spacing: &RecordSpacing) -> JamWatch {
        let persist = detect.persist.max(1);
        let hold = match spacing.measure {
            Measure::Phi | Measure::StageStrain => Some(detect.w2_hold),
            Measure::Cycle => Some(detect.w2_hold_cycles),
            Measure::Time | Measure::Steps => None,
        };
        let hold_records = hold
            .filter(|_| spacing.spacing > 0.0)
            .map_or(0, |h| (h / spacing.spacing).ceil().min(1e6) as u32);
        JamWatch {
            p_tol_pa: detect.p_tol_pa,
            persist,
            margin: (2 * persist).max(hold_records),
            above: 0,
            below: 0,
            seen: 0,
            jammed_at: None,
            unjammed_at: None,
        }
    }

    /// Counts a record's row.
    pub(super) fn push(&mut self, row: &SeriesRow) {
        self.seen += 1;
        if crate::criteria::detect::is_jammed(row, self.p_tol_pa) {
            self.above += 1;
        } else {
            self.above = 0;
        }
        if row.p < self.p_tol_pa {
            self.below += 1;
        } else {
            self.below = 0;
        }
        if self.above >= self.persist {
            self.jammed_at.get_or_insert(self.seen);
        }
        if self.below >= self.persist {
            self.unjammed_at.get_or_insert(self.seen);
        }
    }

    /// Jammed for `persist` records, and held by the margin since.
    pub(super) fn jammed(&self) -> bool {
        self.jammed_at.is_some_and(|k| self.seen - k >= self.margin)
    }

    /// The counters a progress checkpoint keeps.
    pub(super) fn counters(&self) -> WatchCounters {
        WatchCounters {
            above: self.above,
            below: self.below,
            seen: self.seen,
            jammed_at: self.jammed_at,
            unjammed_at: self.unjammed_at,
        }
    }

    /// The counters of a resumed stage.
    pub(super) fn restore(&mut self, c: WatchCounters) {
        self.above = c.above;
        self.below = c.below;
        self.seen = c.seen;
        self.jammed_at = c.jammed_at;
        self.unjammed_at = c.unjammed_at;
    }

    /// Stress-free for `persist` records, and held by the margin since.
    pub(super) fn unjammed(&self) -> bool {
        self.unjammed_at
            .is_some_and(|k| self.seen - k >= self.margin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::{DetectSpec, RecordRule, StageKind};

    /// A row at mean stress `p_pa`, static (no energy ratio) unless `flowing`.
    fn row(p_pa: f64, flowing: bool) -> SeriesRow {
        SeriesRow {
            p: p_pa,
            energy_ratio: flowing.then_some(2.0),
            ..crate::criteria::detect::test_row(0, "compress", 0, 0.6)
        }
    }

    /// A watch with `persist` 3 and `p_tol` 1 kPa over records spaced in steps (no W2 hold):
    /// its margin is 2 × 3 = 6 records.
    fn step_watch() -> JamWatch {
        let rule = RecordSpacing::new(RecordRule::Steps { n: 100 }, StageKind::Compress);
        JamWatch::new(&DetectSpec::default(), &rule)
    }

    #[test]
    fn jammed_after_persist_records_and_the_margin() {
        let mut w = step_watch();
        assert_eq!(w.margin, 6);
        // Jammed from the first record: held at the third (seen 3), fires at seen 3 + 6.
        for seen in 1..=8 {
            w.push(&row(2e3, false));
            assert!(!w.jammed(), "record {seen}");
        }
        w.push(&row(2e3, false));
        assert!(w.jammed());
        assert!(!w.unjammed());
    }

    #[test]
    fn a_flowing_or_stress_free_record_restarts_the_jammed_count() {
        let mut w = step_watch();
        w.push(&row(2e3, false));
        w.push(&row(2e3, false));
        w.push(&row(2e3, true)); // a gas's collisional pressure is not jammed
        w.push(&row(2e3, false));
        w.push(&row(500.0, false)); // below p_tol
        assert_eq!(w.jammed_at, None);
        for _ in 0..3 {
            w.push(&row(2e3, false));
        }
        // Held from the eighth record on.
        assert_eq!(w.jammed_at, Some(8));
    }

    #[test]
    fn unjammed_after_persist_stress_free_records_and_the_margin() {
        let mut w = step_watch();
        w.push(&row(2e3, false));
        for _ in 0..3 {
            w.push(&row(10.0, false));
        }
        assert_eq!(w.unjammed_at, Some(4));
        for _ in 0..5 {
            w.push(&row(10.0, false));
        }
        assert!(!w.unjammed());
        w.push(&row(10.0, false));
        assert!(w.unjammed());
    }

    #[test]
    fn the_margin_covers_the_w2_hold_in_records() {
        // w2_hold 1e-3 of φ at records every 1e-4: 10 records, more than 2 × persist.
        let rule = RecordSpacing::new(RecordRule::Phi { dphi: 1e-4 }, StageKind::Compress);
        assert_eq!(JamWatch::new(&DetectSpec::default(), &rule).margin, 10);
        // w2_hold_cycles 0.05 at records every 0.01 cycle: 5 records, less than 6.
        let rule = RecordSpacing::new(RecordRule::Cycles { dcycles: 0.01 }, StageKind::Cyclic);
        assert_eq!(JamWatch::new(&DetectSpec::default(), &rule).margin, 6);
        // persist 0 counts as 1.
        let detect = DetectSpec {
            persist: 0,
            ..DetectSpec::default()
        };
        let rule = RecordSpacing::new(RecordRule::Time { dt_s: 1e-3 }, StageKind::Relax);
        let w = JamWatch::new(&detect, &rule);
        assert_eq!((w.persist, w.margin), (1, 2));
    }

    #[test]
    fn a_restored_watch_goes_on_counting_where_it_stopped() {
        let mut w = step_watch();
        for _ in 0..5 {
            w.push(&row(2e3, false));
        }
        let mut restored = step_watch();
        restored.restore(w.counters());
        assert_eq!(restored.counters(), w.counters());
        // Held at seen 3: four more records make 9 = 3 + 6.
        for _ in 0..3 {
            restored.push(&row(2e3, false));
            assert!(!restored.jammed());
        }
        restored.push(&row(2e3, false));
        assert!(restored.jammed());
    }
}
