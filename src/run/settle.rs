//! The settling part of a stage's stop, as the runner reads it between records: the values
//! of the quantities that fall over decades (`unbalanced_force`, `energy_ratio`, `e_kin`),
//! their progress on a log scale for the progress bar, and what they reached for the warning
//! of a stage that hits its bound.
//!
//! Owns: the settle quantities' names and their progress. May not touch: the engine (the
//! runner hands it the values).

use crate::program::{Compare, StopAtom};

/// Quantities the runner reads from a settled engine (after the pending kick), every
/// energy check of `run::stage_loop`.
pub fn is_settle_quantity(name: &str) -> bool {
    matches!(
        name,
        "e_kin" | "e_pot" | "energy_ratio" | "unbalanced_force"
    )
}

/// The settle quantity of a stop (the first `quantity < threshold` on one, or the settled
/// state of `consolidate`), its threshold, and its first and latest values of the stage.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// `consolidate`'s proof of rest. A servo holds p at its target on a packing that creeps as
/// well as on one at rest: the unbalanced force of a slowly compacting packing is as small as
/// a static one's. So once p is within tolerance on a balanced network the cell is held still,
/// and the stage is settled when p stays within tolerance, at fixed volume, for one period of
/// the packing's slowest mode ([`slowest_period_steps`]) and the network is balanced at its end.
/// If p leaves the tolerance while held, the servo takes over again.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RestTest {
    held_since_step: Option<u64>,
}

/// What the runner does after a [`RestTest::judge`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RestAction {
    /// Nothing changes (the servo runs, or the cell stays held).
    Keep,
    /// Hold the cell still from now on.
    Hold,
    /// Give the cell back to the stage's servo.
    Release,
    /// The packing held p at fixed volume: the stage is settled.
    Settled,
}

impl RestTest {
    /// Judges the state at an energy check at `step`.
    pub fn judge(
        &mut self,
        step: u64,
        in_tolerance: bool,
        balanced: bool,
        hold_steps: u64,
    ) -> RestAction {
        match self.held_since_step {
            None if in_tolerance && balanced => {
                self.held_since_step = Some(step);
                RestAction::Hold
            }
            None => RestAction::Keep,
            Some(_) if !in_tolerance => {
                self.held_since_step = None;
                RestAction::Release
            }
            Some(since) if step - since >= hold_steps && balanced => RestAction::Settled,
            Some(_) => RestAction::Keep,
        }
    }
}

/// [`crate::engine::balance::slowest_period_steps`] rounded up to whole steps, at least one
/// (one when the inputs give no finite period).
pub fn slowest_period_steps(
    cell_length_m: f64,
    diameter_m: f64,
    mean_mass_kg: f64,
    kn_n_per_m: f64,
    dt_s: f64,
) -> u64 {
    let steps = crate::engine::balance::slowest_period_steps(
        cell_length_m,
        diameter_m,
        mean_mass_kg,
        kn_n_per_m,
        dt_s,
    );
    if steps.is_finite() {
        steps.ceil().max(1.0) as u64
    } else {
        1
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

    #[test]
    fn rest_needs_p_held_at_fixed_volume_for_the_whole_window() {
        let mut t = RestTest::default();
        assert_eq!(
            t.judge(0, false, true, 100),
            RestAction::Keep,
            "p off target"
        );
        assert_eq!(
            t.judge(16, true, false, 100),
            RestAction::Keep,
            "unbalanced"
        );
        assert_eq!(t.judge(32, true, true, 100), RestAction::Hold);
        assert_eq!(
            t.judge(48, true, true, 100),
            RestAction::Keep,
            "held, not long"
        );
        // A creeping packing loses p at fixed volume: the servo comes back.
        assert_eq!(t.judge(64, false, true, 100), RestAction::Release);
        assert_eq!(t.judge(80, true, true, 100), RestAction::Hold);
        assert_eq!(
            t.judge(176, true, false, 100),
            RestAction::Keep,
            "unbalanced at the end"
        );
        assert_eq!(t.judge(192, true, true, 100), RestAction::Settled);
    }

    #[test]
    fn the_slowest_period_scales_with_the_cell_and_the_contact_time() {
        // t_0 = sqrt(1e-3 / 1e5) = 1e-4 s, Δt = 1e-5 s: 10 steps per t_0; L = 10 d.
        assert_eq!(slowest_period_steps(1e-2, 1e-3, 1e-3, 1e5, 1e-5), 1100);
        assert_eq!(slowest_period_steps(2e-2, 1e-3, 4e-3, 1e5, 1e-5), 4400);
    }
}
