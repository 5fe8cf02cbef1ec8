//! The held-crossing machinery every threshold detector shares (criteria spec, "Detectors").
//!
//! A crossing counts only when the detector's condition, false at one record, becomes true and
//! stays true for `persist` consecutive records (the first record of the held run included), or
//! stays true to the last record of the stage (a stage that stops a record or two after the
//! crossing, such as one that ends on `p < 1 Pa` with `p_tol = 10 Pa`). The
//! reported point is the first record of the held run, linearly interpolated between it and the
//! record before it. More than one held crossing in a stage: the first is reported and flagged
//! ambiguous.
//!
//! Owns: finding held runs in a boolean sequence, and the interpolation of a coordinate, a time
//! and a threshold crossing between two records. May not touch: what the conditions mean (each
//! detector builds its own).

/// Where a held crossing starts, and how many a stage has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeldCrossing {
    /// Index (within the stage) of the first record of the first held run; always ≥ 1, since a
    /// crossing needs the record before it.
    pub index: usize,
    /// More than one held crossing in the stage.
    pub ambiguous: bool,
}

/// Every start of a held run in `holds`: an index `i ≥ 1` with `holds[i − 1] == false` and
/// `holds[i..i + persist]` all true, or `holds[i..]` all true when fewer than `persist` records
/// are left (held until the stage ends). A condition already true at the first record is not a
/// crossing (nothing was crossed). `persist` 0 is read as 1.
pub fn held_run_starts(holds: &[bool], persist: usize) -> Vec<usize> {
    let persist = persist.max(1);
    (1..holds.len())
        .filter(|&i| {
            let end = (i + persist).min(holds.len());
            !holds[i - 1] && holds[i..end].iter().all(|&h| h)
        })
        .collect()
}

/// The first held crossing of `holds` (see [`held_run_starts`]), ambiguous when there are more.
pub fn first_held_crossing(holds: &[bool], persist: usize) -> Option<HeldCrossing> {
    let starts = held_run_starts(holds, persist);
    starts.first().map(|&index| HeldCrossing {
        index,
        ambiguous: starts.len() > 1,
    })
}

/// The held-crossing rule applied record by record, for decisions taken during a run (the
/// `jammed` / `unjammed` stop conditions): it says, at the record that completes the first held
/// run, that the crossing has happened — the same crossing [`first_held_crossing`] finds
/// afterwards in the whole sequence, except a run still short of `persist` records when the
/// sequence ends (which the watch cannot know to be the end).
#[derive(Clone, Debug)]
pub struct HeldWatch {
    persist: usize,
    seen: usize,
    previous: Option<bool>,
    run_start: Option<usize>,
    run_len: usize,
    found: Option<usize>,
}

impl HeldWatch {
    /// A watch that needs `persist` consecutive records (0 read as 1).
    pub fn new(persist: usize) -> HeldWatch {
        HeldWatch {
            persist: persist.max(1),
            seen: 0,
            previous: None,
            run_start: None,
            run_len: 0,
            found: None,
        }
    }

    /// Takes the condition at the next record; true once the first held crossing is complete
    /// (from this record on).
    pub fn push(&mut self, holds: bool) -> bool {
        let i = self.seen;
        self.seen += 1;
        if self.found.is_none() {
            if holds {
                if self.previous == Some(false) {
                    self.run_start = Some(i);
                    self.run_len = 0;
                }
                if self.run_start.is_some() {
                    self.run_len += 1;
                    if self.run_len >= self.persist {
                        self.found = self.run_start;
                    }
                }
            } else {
                self.run_start = None;
            }
        }
        self.previous = Some(holds);
        self.found.is_some()
    }

    /// Index of the first record of the held run, once found.
    pub fn crossing_index(&self) -> Option<usize> {
        self.found
    }
}

/// Fraction `t ∈ [0, 1]` of the way from record a to record b at which a linear signal going
/// from `s_a` to `s_b` meets `threshold`. Without a value at a (or with a flat signal) the
/// crossing is placed at b (`t = 1`).
pub fn crossing_fraction(s_a: Option<f64>, s_b: Option<f64>, threshold: f64) -> f64 {
    match (s_a, s_b) {
        (Some(a), Some(b)) if a.is_finite() && b.is_finite() && b != a => {
            ((threshold - a) / (b - a)).clamp(0.0, 1.0)
        }
        _ => 1.0,
    }
}

/// `a + t (b − a)`, `None` when either end has no value.
pub fn lerp(a: Option<f64>, b: Option<f64>, t: f64) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a + t * (b - a)),
        _ => None,
    }
}

/// Midpoints `(x_{i−1} + x_i)/2` of consecutive values, the first entry `None`: the place of a
/// quantity that belongs to the increment ending at record i (second-order work, dq/dε).
pub fn midpoints(values: &[Option<f64>]) -> Vec<Option<f64>> {
    (0..values.len())
        .map(|i| {
            if i == 0 {
                None
            } else {
                lerp(values[i - 1], values[i], 0.5)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_record_blip_is_rejected_and_the_held_run_after_it_found() {
        let holds = [false, false, true, false, false, true, true, true, true];
        let c = first_held_crossing(&holds, 3).unwrap();
        assert_eq!(c.index, 5);
        assert!(!c.ambiguous);
    }

    #[test]
    fn two_held_runs_are_ambiguous_and_the_first_is_reported() {
        let holds = [false, true, true, false, true, true];
        let c = first_held_crossing(&holds, 2).unwrap();
        assert_eq!(c.index, 1);
        assert!(c.ambiguous);
    }

    #[test]
    fn true_from_the_start_is_no_crossing_and_held_to_the_end_is_one() {
        assert_eq!(first_held_crossing(&[true, true, true], 1), None);
        assert_eq!(first_held_crossing(&[], 3), None);
        // Two records left in the stage, both past the threshold: held until the stage ends.
        let c = first_held_crossing(&[false, false, true, true], 3).unwrap();
        assert_eq!((c.index, c.ambiguous), (2, false));
        // A blip broken before the end is still no crossing.
        assert_eq!(first_held_crossing(&[false, true, false, false], 3), None);
    }

    #[test]
    fn the_record_by_record_watch_agrees_with_the_whole_sequence() {
        let cases: [&[bool]; 4] = [
            &[false, false, true, false, false, true, true, true, true],
            &[true, true, false, true, true, true],
            &[false, true, true],
            &[
                false, true, false, true, true, false, true, true, true, true,
            ],
        ];
        for holds in cases {
            for persist in 1..4 {
                let mut w = HeldWatch::new(persist);
                let fired_at: Vec<bool> = holds.iter().map(|&h| w.push(h)).collect();
                // Offline, without the runs held only because the sequence ends there.
                let offline = held_run_starts(holds, persist)
                    .into_iter()
                    .find(|&i| i + persist <= holds.len());
                assert_eq!(w.crossing_index(), offline, "{holds:?} persist {persist}");
                // It says so at the record completing the held run, not before.
                let first_true = fired_at.iter().position(|&f| f);
                assert_eq!(first_true, offline.map(|i| i + persist - 1), "{holds:?}");
            }
        }
    }

    #[test]
    fn fraction_of_a_linear_signal() {
        assert_eq!(crossing_fraction(Some(1.0), Some(3.0), 1.5), 0.25);
        assert_eq!(crossing_fraction(None, Some(3.0), 1.5), 1.0);
        assert_eq!(
            midpoints(&[Some(1.0), Some(2.0), None]),
            vec![None, Some(1.5), None]
        );
    }
}
