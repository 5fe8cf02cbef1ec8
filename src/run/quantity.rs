//! The quantities of stop conditions, bounds and the progress display, by their series column
//! names: which the engine gives every step, their values from the engine or from a row, and
//! their display.
//!
//! Owns: the cheap (per-step) quantities. May not touch: the series' columns (the criteria
//! compute them).

use super::runner::Runner;
use super::stage_clock::StageClock;
use crate::criteria::series::SeriesRow;
use crate::criteria::stress_strain::strains;
use crate::math::Matrix;

/// Whether the quantity is read from the contact stress.
pub(super) fn is_stress(name: &str) -> bool {
    matches!(
        name,
        "p" | "q" | "sigma_xx" | "sigma_yy" | "sigma_zz" | "sigma_xy" | "sigma_yz" | "sigma_xz"
    )
}

/// Quantities the runner evaluates every step from the engine (the rest wait for a record).
pub(super) fn is_cheap(name: &str) -> bool {
    is_stress(name)
        || matches!(
            name,
            "phi"
                | "eps_v_stage"
                | "eps_a_stage"
                | "eps_q_stage"
                | "gamma_stage"
                | "eps_v"
                | "eps_a"
                | "eps_q"
                | "gamma"
                | "cycle"
                | "time_stage"
                | "steps_stage"
                | "time"
                | "step"
                | "e_kin"
                | "e_pot"
                | "energy_ratio"
                | "unbalanced_force"
        )
}

/// A stop quantity's value for the progress display: strains in percent, stresses in Pa.
pub(super) fn show(quantity: &str, v: f64) -> String {
    if quantity.starts_with("eps_") || quantity.starts_with("gamma") {
        format!("{:.3} %", 100.0 * v)
    } else if quantity.starts_with("sigma_") || matches!(quantity, "p" | "q") {
        format!("{v:.3e} Pa")
    } else {
        format!("{v:.4}")
    }
}

/// A series column by name, for stop conditions on any column.
pub(super) fn row_value(row: &SeriesRow, name: &str) -> Option<f64> {
    let v = match name {
        "coord_cr" => row.coord_cr,
        "coord_star" => row.coord_star,
        "coord_mech" => row.coord_mech?,
        "coord_mech_thornton" => row.coord_mech_thornton?,
        "sliding_fraction" => row.sliding_fraction,
        "coord_iso" => row.coord_iso,
        "n_rattlers" => row.n_rattlers as f64,
        "nonrattler_fraction" => row.nonrattler_fraction,
        "e_kin" => row.e_kin,
        "e_pot" => row.e_pot,
        "energy_ratio" => row.energy_ratio?,
        "w2_micro" => row.w2_micro?,
        "w2_micro_norm" => row.w2_micro_norm?,
        "w2_macro" => row.w2_macro?,
        "w2_macro_norm" => row.w2_macro_norm?,
        "inertial_number" => row.inertial_number?,
        "unbalanced_force" => row.unbalanced_force?,
        "order_q6" => row.order_q6?,
        "q_target" => row.q_target?,
        "p_target" => row.p_target?,
        _ => return None,
    };
    Some(v)
}

/// The deviatoric stress q = σ_zz − (σ_xx + σ_yy)/2 of a stress tensor (Pa).
pub(super) fn q_of(s: &Matrix) -> f64 {
    s[(2, 2)] - 0.5 * (s[(0, 0)] + s[(1, 1)])
}

impl Runner<'_> {
    /// A quantity of the stop conditions from the engine's state (no record built): `None`
    /// when it is not one of the cheap ones (or an energy one with `energy` false).
    pub(super) fn quantity(&self, name: &str, clock: &StageClock, energy: bool) -> Option<f64> {
        let e = &self.engine;
        // (Read only by the stress quantities: a pass may have left it to be formed.)
        let s = || e.stress_contact_pa();
        let stage_strains = || strains(e.cell(), &clock.start_cell).ok();
        let run_strains = || strains(e.cell(), e.cell_at_run_start()).ok();
        Some(match name {
            "phi" => e.solid_fraction(),
            "p" => s().trace() / 3.0,
            "q" => q_of(&s()),
            "sigma_xx" => s()[(0, 0)],
            "sigma_yy" => s()[(1, 1)],
            "sigma_zz" => s()[(2, 2)],
            "sigma_xy" => s()[(0, 1)],
            "sigma_yz" => s()[(1, 2)],
            "sigma_xz" => s()[(0, 2)],
            "eps_v_stage" => stage_strains()?.eps_v,
            "eps_a_stage" => stage_strains()?.eps_a,
            "eps_q_stage" => stage_strains()?.eps_q,
            "gamma_stage" => stage_strains()?.gamma,
            "eps_v" => run_strains()?.eps_v,
            "eps_a" => run_strains()?.eps_a,
            "eps_q" => run_strains()?.eps_q,
            "gamma" => run_strains()?.gamma,
            "cycle" => clock.cycle(e.time_s())?,
            "time_stage" => e.time_s() - clock.start_time_s,
            "steps_stage" => (e.step_count() - clock.start_step) as f64,
            "time" => e.time_s(),
            "step" => e.step_count() as f64,
            "coord_cr" => 2.0 * e.n_contacts() as f64 / e.n_particles() as f64,
            "e_kin" if energy => e.kinetic_energy_j(),
            "e_pot" if energy => e.potential_energy_j(),
            "unbalanced_force" if energy => e.unbalanced_force_ratio()?,
            "energy_ratio" if energy => {
                let pot = e.potential_energy_j();
                if pot > 0.0 {
                    e.kinetic_energy_j() / pot
                } else {
                    return None;
                }
            }
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strains_show_in_percent_stresses_in_pa_the_rest_plain() {
        assert_eq!(show("eps_a", 0.01234), "1.234 %");
        assert_eq!(show("eps_v_stage", -0.002), "-0.200 %");
        assert_eq!(show("gamma_stage", 0.5), "50.000 %");
        assert_eq!(show("p", 12346.0), "1.235e4 Pa");
        assert_eq!(show("q", -2.5e5), "-2.500e5 Pa");
        assert_eq!(show("sigma_xz", 3e3), "3.000e3 Pa");
        assert_eq!(show("phi", 0.612345), "0.6123");
        assert_eq!(show("coord_star", 4.0), "4.0000");
        assert_eq!(show("cycle", 2.25), "2.2500");
    }

    #[test]
    fn q_is_the_axial_stress_less_the_mean_lateral() {
        let s = Matrix::from_diagonal(&crate::math::Vector::new(1e5, 2e5, 6e5));
        assert_eq!(q_of(&s), 4.5e5);
    }

    #[test]
    fn stresses_are_cheap_contact_counts_are_not() {
        for q in ["p", "q", "sigma_xx", "sigma_xz"] {
            assert!(is_stress(q) && is_cheap(q), "{q}");
        }
        for q in [
            "phi",
            "eps_a",
            "gamma_stage",
            "cycle",
            "step",
            "energy_ratio",
        ] {
            assert!(is_cheap(q) && !is_stress(q), "{q}");
        }
        for q in ["coord_cr", "coord_star", "w2_micro", "sigma_zx"] {
            assert!(!is_cheap(q), "{q}");
        }
    }

    #[test]
    fn a_row_gives_its_columns_and_none_where_empty() {
        let row = SeriesRow {
            coord_star: 4.5,
            n_rattlers: 7,
            w2_micro: Some(-1e-3),
            coord_mech: None,
            ..crate::criteria::detect::test_row(0, "compress", 0, 0.6)
        };
        assert_eq!(row_value(&row, "coord_star"), Some(4.5));
        assert_eq!(row_value(&row, "n_rattlers"), Some(7.0));
        assert_eq!(row_value(&row, "w2_micro"), Some(-1e-3));
        assert_eq!(row_value(&row, "coord_mech"), None);
        // φ is a cheap quantity, read from the engine, not a row column here.
        assert_eq!(row_value(&row, "phi"), None);
        assert_eq!(row_value(&row, "no_such_column"), None);
    }
}
