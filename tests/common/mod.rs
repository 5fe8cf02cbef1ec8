//! Helpers shared by the integration tests.

use jam::criteria::series::SeriesRow;

/// A series row of a sample at rest: no stress, no contacts, no strain, every nullable column
/// null, no percolation columns (`coord_iso` = 4, its value with no sliding contact). Tests set
/// the columns they check with struct-update syntax.
pub fn quiet_row(stage: u32, kind: &str, step: u64, time: f64, phi: f64) -> SeriesRow {
    SeriesRow {
        step,
        time,
        stage,
        stage_kind: kind.to_string(),
        phi,
        p: 0.0,
        q: 0.0,
        sigma_xx: 0.0,
        sigma_yy: 0.0,
        sigma_zz: 0.0,
        sigma_xy: 0.0,
        sigma_yz: 0.0,
        sigma_xz: 0.0,
        q_target: None,
        p_target: None,
        eps_v: 0.0,
        eps_a: 0.0,
        eps_q: 0.0,
        gamma: 0.0,
        eps_v_stage: 0.0,
        eps_a_stage: 0.0,
        eps_q_stage: 0.0,
        gamma_stage: 0.0,
        cycle: None,
        coord_cr: 0.0,
        coord_star: 0.0,
        coord_mech: None,
        coord_mech_thornton: None,
        sliding_fraction: 0.0,
        coord_iso: 4.0,
        n_rattlers: 0,
        nonrattler_fraction: 0.0,
        e_kin: 0.0,
        e_pot: 0.0,
        energy_ratio: None,
        percolation: Vec::new(),
        w2_micro: None,
        w2_micro_norm: None,
        w2_macro: None,
        w2_macro_norm: None,
        inertial_number: None,
        unbalanced_force: None,
        order_q6: None,
    }
}
