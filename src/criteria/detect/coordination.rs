//! Coordination-number detectors (paper §2.1, §5.2):
//! - `coord_cr_6`: `C^r = 2 N_c / N` crosses 6 (frictionless isostatic value; Table 3's column),
//! - `coord_star_6`: `C* = M_4 / N_4` crosses 6 (the text's form),
//! - `coord_mech_iso`: Thornton's mechanical coordination `Z_m`, as the paper writes it, crosses
//!   the isostatic `Z_iso = 12 / (3 − f_s)` of the current sliding fraction,
//! - `coord_mech_thornton_iso`: the same with `(2 N_c − N_p^1) / (N_p − N_p^1 − N_p^0)`.
//!
//! Owns: those four rules. The crossing of `Z_m` with `Z_iso` is found on their difference.

use super::{DetectConfig, StageView, Transition};

/// Detector ids, in report order.
pub const IDS: [&str; 4] = [
    "coord_cr_6",
    "coord_star_6",
    "coord_mech_iso",
    "coord_mech_thornton_iso",
];

/// The isostatic coordination number of frictionless spheres in 3D.
pub const ISOSTATIC_FRICTIONLESS: f64 = 6.0;

/// The four coordination detectors of a stage.
pub fn detect(view: &StageView, cfg: &DetectConfig) -> Vec<Transition> {
    let rows = view.rows();
    let cr: Vec<Option<f64>> = rows.iter().map(|r| Some(r.coord_cr)).collect();
    let star: Vec<Option<f64>> = rows.iter().map(|r| Some(r.coord_star)).collect();
    // NOTE: Z_m is null where no particle has two or more contacts; the difference is then
    // null too and counts as "not past" the threshold in either direction.
    let mech: Vec<Option<f64>> = rows
        .iter()
        .map(|r| r.coord_mech.map(|z| z - r.coord_iso))
        .collect();
    let thornton: Vec<Option<f64>> = rows
        .iter()
        .map(|r| r.coord_mech_thornton.map(|z| z - r.coord_iso))
        .collect();
    vec![
        view.threshold_at_records(IDS[0], &cr, ISOSTATIC_FRICTIONLESS, cfg.persist),
        view.threshold_at_records(IDS[1], &star, ISOSTATIC_FRICTIONLESS, cfg.persist),
        view.threshold_at_records(IDS[2], &mech, 0.0, cfg.persist),
        view.threshold_at_records(IDS[3], &thornton, 0.0, cfg.persist),
    ]
}
