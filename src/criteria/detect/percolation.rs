//! Strong-force-network percolation detectors (paper §2.6):
//! - `percolation_k{K}`: the largest strong cluster (`|f| ≥ k ⟨|f|⟩`) wraps the periodic cell in
//!   all three directions (jamming) / stops wrapping in some direction (unjamming),
//! - `percolation_k{K}_fragile`: it wraps in at least one direction (Table 3's "fragile") /
//!   stops wrapping in every direction.
//!
//! `K` is written with `p` for the decimal point, as the series columns are: `percolation_k1`,
//! `percolation_k1p5`, `percolation_k2p2_fragile`.
//!
//! Owns: those rules and the `k` label. The wrap flags are booleans, so nothing is
//! interpolated: the reported point is the first record of the held run itself.

use super::crossing::first_held_crossing;
use super::{DetectConfig, Direction, StageView, Transition};
use crate::criteria::series::SeriesRow;

/// `k` as it appears in column and detector names: `1`, `1p5`, `2p2` (Rust's shortest
/// round-trip decimal, `.` written `p`).
pub fn k_label(k: f64) -> String {
    format!("{k}").replace('.', "p").replace('-', "m")
}

/// Detector id for one `k`: `percolation_k{K}` or `percolation_k{K}_fragile`.
pub fn id(k: f64, fragile: bool) -> String {
    if fragile {
        format!("percolation_k{}_fragile", k_label(k))
    } else {
        format!("percolation_k{}", k_label(k))
    }
}

/// The wrap flags of the row's network for `k`, if the row has it.
fn wraps(row: &SeriesRow, k: f64) -> Option<[bool; 3]> {
    row.percolation.iter().find(|p| p.k == k).map(|p| p.wraps)
}

/// The percolation detector for one `k`, strict (all three directions) or fragile (any).
/// A row without the network of this `k` counts as not past the threshold.
pub fn detect(view: &StageView, k: f64, fragile: bool, cfg: &DetectConfig) -> Transition {
    let id = id(k, fragile);
    let holds: Vec<bool> = view
        .rows()
        .iter()
        .map(|r| {
            wraps(r, k).is_some_and(|w| {
                let percolates = if fragile {
                    w.iter().any(|&b| b)
                } else {
                    w.iter().all(|&b| b)
                };
                match view.direction {
                    Direction::Jamming => percolates,
                    Direction::Unjamming => !percolates,
                }
            })
        })
        .collect();
    match first_held_crossing(&holds, cfg.persist) {
        Some(c) => view.fired_at(&id, c, 1.0, view.at_records()),
        None => view.not_fired(&id),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_follow_the_column_names() {
        assert_eq!(k_label(1.0), "1");
        assert_eq!(k_label(1.5), "1p5");
        assert_eq!(k_label(2.2), "2p2");
        assert_eq!(id(2.2, true), "percolation_k2p2_fragile");
    }
}
