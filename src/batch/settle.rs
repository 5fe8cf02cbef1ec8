//! The settling part of a stage's stop, as the runner reads it between records: the values
//! of the quantities that fall over decades (`unbalanced_force`, `energy_ratio`, `e_kin`),
//! their progress on a log scale for the progress bar, and what they reached for the warning
//! of a stage that hits its bound.
//!
//! Owns: the settle quantities' names and their progress. May not touch: the engine (the
//! runner hands it the values).

use crate::program::{Compare, StopAtom};

/// Quantities the runner reads from a settled engine (after the pending kick), every
/// [`super::runner`] energy check.
pub fn is_settle_quantity(name: &str) -> bool {
    matches!(
        name,
        "e_kin" | "e_pot" | "energy_ratio" | "unbalanced_force"
    )
}

/// The settle quantity of a stop (the first `quantity < threshold` on one, or the settled
/// state of `consolidate`), its threshold, and its first and latest values of the stage.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SettleWatch {
    quantity: Option<(String, f64)>,
    first: Option<f64>,
    latest: Option<f64>,
}

impl SettleWatch {
    /// The watch of a stage's stop atoms (empty if none settles).
    pub fn of(stop: &[StopAtom]) -> SettleWatch {
        let quantity = stop.iter().find_map(|a| match a {
            StopAtom::Compare {
                quantity,
                op: Compare::Less,
                value,
                abs: false,
            } if is_settle_quantity(quantity) && *value > 0.0 => Some((quantity.clone(), *value)),
            StopAtom::Settled {
                unbalanced_force_below,
                ..
            } => Some(("unbalanced_force".to_string(), *unbalanced_force_below)),
            _ => None,
        });
        SettleWatch {
            quantity,
            ..SettleWatch::default()
        }
    }

    /// The quantity watched, if any.
    pub fn quantity(&self) -> Option<&str> {
        self.quantity.as_ref().map(|(q, _)| q.as_str())
    }

    /// Notes the quantity's value at an energy check.
    pub fn push(&mut self, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            return;
        }
        self.first.get_or_insert(value);
        self.latest = Some(value);
    }

    /// `unbalanced_force 3.1e-2 → 1e-4` and the fraction of the way in decades,
    /// `ln(first / latest) / ln(first / threshold)` in [0, 1].
    pub fn progress(&self) -> Option<(String, Option<f64>)> {
        let (q, target) = self.quantity.as_ref()?;
        let latest = self.latest?;
        let text = format!("{q} {latest:.2e} → {target:.0e}");
        let first = self.first?;
        let way = (first / target).ln();
        let fraction = (way > 0.0).then(|| ((first / latest).ln() / way).clamp(0.0, 1.0));
        Some((text, fraction.or(Some(1.0))))
    }

    /// What the stage reached, for the warning of a stage that hits its bound:
    /// `unbalanced_force = 3.1e-3 (stop below 1e-4)`.
    pub fn reached(&self) -> Option<String> {
        let (q, target) = self.quantity.as_ref()?;
        let latest = self.latest?;
        Some(format!("{q} = {latest:.3e} (stop below {target:.0e})"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_counts_decades_from_the_first_value_to_the_threshold() {
        let stop = [StopAtom::Compare {
            quantity: "unbalanced_force".into(),
            op: Compare::Less,
            value: 1e-4,
            abs: false,
        }];
        let mut w = SettleWatch::of(&stop);
        assert_eq!(w.progress(), None, "nothing read yet");
        w.push(1e-1);
        w.push(1e-2);
        // One decade of three.
        let (text, f) = w.progress().unwrap();
        assert_eq!(text, "unbalanced_force 1.00e-2 → 1e-4");
        assert!((f.unwrap() - 1.0 / 3.0).abs() < 1e-12, "{f:?}");
        w.push(1e-5);
        assert_eq!(w.progress().unwrap().1, Some(1.0));
        assert_eq!(
            w.reached().unwrap(),
            "unbalanced_force = 1.000e-5 (stop below 1e-4)"
        );
        assert_eq!(SettleWatch::of(&[StopAtom::Jammed]).progress(), None);
    }
}
