//! Strong-force-network percolation detectors (paper §2.6), on the largest strong cluster
//! (`|f| ≥ k ⟨|f|⟩`):
//! - `percolation_k{K}`: the paper's rule, by extent: the indices `perc_k{K}_{x,y,z}` =
//!   `min(1, ξ_i / L_i)` reach 1 in all three directions (jamming) / fall below 1 in some
//!   direction (unjamming),
//! - `percolation_k{K}_fragile`: the index reaches 1 in at least one direction (Table 3's
//!   "fragile", GIII k = 2.2) / falls below 1 in every direction,
//! - `percolation_k{K}_wrap`, `percolation_k{K}_wrap_fragile`: the same two rules on the
//!   topological wrap flags `perc_k{K}_wrap_{x,y,z}`, stricter: a cluster as long as the cell
//!   need not close on itself across the periodic boundary.
//!
//! Owns: those rules and the `k` label. The index is clamped at 1 and the flags are booleans,
//! so nothing is interpolated: the reported point is the first record of the held run itself.

use super::crossing::first_held_crossing;
use super::{DetectConfig, Direction, StageView, Transition};
use crate::criteria::series::SeriesRow;

/// `k` as it appears in column and detector names: `1`, `1p5`, `2p2` (Rust's shortest
/// round-trip decimal, `.` written `p`).
pub fn k_label(k: f64) -> String {
    format!("{k}").replace('.', "p").replace('-', "m")
}

/// Which percolation rule: by extent (the paper's) or by wrapping, in all directions or in
/// one (fragile).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rule {
    /// At least one direction instead of all three.
    pub fragile: bool,
    /// The topological wrap flags instead of the extent indices.
    pub wrap: bool,
}

impl Rule {
    /// The four rules, in the order the detectors report them.
    pub const ALL: [Rule; 4] = [
        Rule {
            fragile: false,
            wrap: false,
        },
        Rule {
            fragile: true,
            wrap: false,
        },
        Rule {
            fragile: false,
            wrap: true,
        },
        Rule {
            fragile: true,
            wrap: true,
        },
    ];
}

/// Detector id for one `k` and rule: `percolation_k{K}`, `…_fragile`, `…_wrap`,
/// `…_wrap_fragile`.
///
/// `K` is written with `p` for the decimal point, as the series columns are: `percolation_k1`,
/// `percolation_k1p5`, `percolation_k2p2_fragile`, `percolation_k1_wrap`.
pub fn rule_id(k: f64, rule: Rule) -> String {
    let mut id = format!("percolation_k{}", k_label(k));
    if rule.wrap {
        id.push_str("_wrap");
    }
    if rule.fragile {
        id.push_str("_fragile");
    }
    id
}

/// Detector id of the extent rules: `percolation_k{K}` or `percolation_k{K}_fragile`.
pub fn id(k: f64, fragile: bool) -> String {
    rule_id(
        k,
        Rule {
            fragile,
            wrap: false,
        },
    )
}

/// Whether the row's network for `k` spans the cell along x, y, z under `rule`; `None`
/// without that network.
fn spans(row: &SeriesRow, k: f64, rule: Rule) -> Option<[bool; 3]> {
    // NOTE: the index is min(1, ξ/L), exactly 1 once the extent reaches the cell; the margin
    // only absorbs rounding in ξ/L.
    let p = row.percolation.iter().find(|p| p.k == k)?;
    Some(if rule.wrap {
        p.wraps
    } else {
        p.index.map(|x| x >= 1.0 - 1e-12)
    })
}

/// The percolation detector for one `k` and rule. A row without the network of this `k`
/// counts as not past the threshold.
pub fn detect(view: &StageView, k: f64, rule: Rule, cfg: &DetectConfig) -> Transition {
    let id = rule_id(k, rule);
    let holds: Vec<bool> = view
        .rows()
        .iter()
        .map(|r| {
            spans(r, k, rule).is_some_and(|w| {
                let percolates = if rule.fragile {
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
        let ids: Vec<String> = Rule::ALL.iter().map(|&r| rule_id(1.0, r)).collect();
        assert_eq!(
            ids,
            [
                "percolation_k1",
                "percolation_k1_fragile",
                "percolation_k1_wrap",
                "percolation_k1_wrap_fragile"
            ]
        );
    }
}
