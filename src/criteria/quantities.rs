//! One series row from one record: every column of `criteria.md`.
//!
//! Owns: validating a record, and assembling the quantities of the sibling modules into a
//! [`SeriesRow`] with the stage context the record does not carry ([`RowContext`]). May not
//! touch: the record (read only), files, the detectors.

use super::coordination::{contact_counts, coordination, isostatic_coordination, sliding_fraction};
use super::energy::{elastic_energy, energy_ratio, kinetic_energy};
use super::error::CriteriaError;
use super::inertial::{inertial_number, scaled_density_kg_per_m3, strain_rate_per_s, RateMeasure};
use super::order::bond_order_q6;
use super::percolation::{contact_force_norms, percolation};
use super::rattlers::rattlers;
use super::second_order_work::{
    macro_second_order_work, micro_second_order_work, nicot_darve_scale_j, normalised,
};
use super::series::SeriesRow;
use super::stress_strain::{strains, stress_columns};
use super::unbalanced::unbalanced_force;
use crate::engine::record::Record;
use crate::math::Matrix;

/// The clock of a cyclic stage: `cycle = ω (t − t_0) / 2π`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CyclicClock {
    /// Angular loading frequency ω (rad/s), paper Eq. 3.
    pub omega_rad_per_s: f64,
    /// Simulated time at the start of the stage (s).
    pub stage_start_time_s: f64,
}

/// What a row needs beyond the record: the stage it belongs to and the run's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct RowContext {
    /// Index of the path stage (0-based).
    pub stage: u32,
    /// Kind of the path stage (`compress`, `triaxial`, …).
    pub stage_kind: String,
    /// Cell matrix at the start of the stage (for the `*_stage` strains).
    pub stage_start_cell: Matrix,
    /// Servo target of q in stress-controlled stages (Pa).
    pub q_target: Option<f64>,
    /// Servo target of p in stress-controlled stages (Pa).
    pub p_target: Option<f64>,
    /// Cyclic stages only: the loading clock.
    pub cyclic: Option<CyclicClock>,
    /// The threshold multiples k of the percolation analysis, in column order.
    pub percolation_k: Vec<f64>,
    /// Stress threshold `p_tol` (Pa) below which the inertial number is null.
    pub p_tol_pa: f64,
    /// Mass-median diameter d_50 of the sample (m), see
    /// [`super::inertial::mass_median_diameter_m`].
    pub d50_m: f64,
    /// Strain rate entering the inertial number (see [`RateMeasure::for_stage_kind`]).
    pub rate_measure: RateMeasure,
}

impl RowContext {
    /// Checks the settings: k finite and positive, `p_tol ≥ 0`, `d_50 > 0`, ω finite.
    pub fn validate(&self) -> Result<(), CriteriaError> {
        for &k in &self.percolation_k {
            if !(k.is_finite() && k > 0.0) {
                return Err(CriteriaError::new(format!(
                    "percolation threshold k must be finite and positive, got {k}"
                )));
            }
        }
        if !(self.p_tol_pa.is_finite() && self.p_tol_pa >= 0.0) {
            return Err(CriteriaError::new(format!(
                "p_tol must be finite and non-negative, got {} Pa",
                self.p_tol_pa
            )));
        }
        if !(self.d50_m.is_finite() && self.d50_m > 0.0) {
            return Err(CriteriaError::new(format!(
                "d50 must be finite and positive, got {} m",
                self.d50_m
            )));
        }
        if let Some(c) = self.cyclic {
            if !(c.omega_rad_per_s.is_finite() && c.stage_start_time_s.is_finite()) {
                return Err(CriteriaError::new("cyclic clock must be finite"));
            }
        }
        Ok(())
    }
}

/// Checks that a record is self-consistent: one entry per particle in every array, contact
/// indices in range, a cell with positive volume, non-negative stiffnesses and friction.
pub fn validate_record(rec: &Record) -> Result<(), CriteriaError> {
    let n = rec.positions.len();
    if n == 0 {
        return Err(CriteriaError::new("record holds no particle"));
    }
    let lengths = [
        ("wraps", rec.wraps.len()),
        ("velocities", rec.velocities.len()),
        ("spins", rec.spins.len()),
        ("radii", rec.radii.len()),
        ("masses", rec.masses.len()),
        ("contact_force", rec.contact_force.len()),
        ("nonaffine_displacement", rec.nonaffine_displacement.len()),
    ];
    for (name, len) in lengths {
        if len != n {
            return Err(CriteriaError::new(format!(
                "record has {n} positions but {len} {name}"
            )));
        }
    }
    if let Some(c) = rec
        .contacts
        .iter()
        .find(|c| c.i as usize >= n || c.j as usize >= n)
    {
        return Err(CriteriaError::new(format!(
            "contact ({}, {}) refers to a particle beyond the {n} of the record",
            c.i, c.j
        )));
    }
    let v = rec.volume_m3();
    if !(v.is_finite() && v > 0.0) {
        return Err(CriteriaError::new(format!(
            "cell volume must be positive, got {v} m³"
        )));
    }
    for (name, x) in [
        ("kn_n_per_m", rec.kn_n_per_m),
        ("ks_n_per_m", rec.ks_n_per_m),
        ("friction", rec.friction),
    ] {
        if !(x.is_finite() && x >= 0.0) {
            return Err(CriteriaError::new(format!(
                "{name} must be finite and non-negative, got {x}"
            )));
        }
    }
    Ok(())
}

/// Solid fraction `φ = Σ (4/3)π r³ / V_cell` (overlaps not subtracted).
pub fn solid_fraction(rec: &Record) -> f64 {
    let vs: f64 = rec
        .radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    vs / rec.volume_m3()
}

/// Every column of one record's row.
///
/// `prev` is the previous record of the same stage with its row: the increment prev → rec gives
/// `w2_micro`, `w2_micro_norm`, `w2_macro` and `w2_macro_norm` (placed at this record; the
/// detectors place them at the increment's midpoint). Pass `None` at the first record of a
/// stage: increments never span a stage boundary and the four columns are null there.
///
/// The energies are recomputed from the record's arrays (the definition is the criteria's);
/// the stress is the record's Love–Weber contact stress (the kinetic stress is not added).
pub fn compute_row(
    rec: &Record,
    prev: Option<(&Record, &SeriesRow)>,
    ctx: &RowContext,
) -> Result<SeriesRow, CriteriaError> {
    validate_record(rec)?;
    ctx.validate()?;
    let cell_inverse = rec
        .cell
        .try_inverse()
        .ok_or_else(|| CriteriaError::new("cell matrix is singular"))?;

    let stress = stress_columns(&rec.stress_contact);
    let run = strains(&rec.cell, &rec.cell_at_run_start)?;
    let stage = strains(&rec.cell, &ctx.stage_start_cell)?;

    let counts = contact_counts(rec.positions.len(), &rec.contacts);
    let coord = coordination(&counts);
    let f_s = sliding_fraction(&rec.contacts, rec.friction);
    let ratt = rattlers(&counts);

    let e_kin = kinetic_energy(&rec.masses, &rec.radii, &rec.velocities, &rec.spins);
    let e_pot = elastic_energy(&rec.contacts, rec.kn_n_per_m, rec.ks_n_per_m)?;

    let force_norms = contact_force_norms(rec);
    let percolation = ctx
        .percolation_k
        .iter()
        .map(|&k| percolation(rec, &cell_inverse, &force_norms, k))
        .collect();

    let rate = strain_rate_per_s(&rec.velocity_gradient, ctx.rate_measure);
    let rho_s = scaled_density_kg_per_m3(&rec.radii, &rec.masses);

    let mut row = SeriesRow {
        step: rec.step,
        time: rec.time_s,
        stage: ctx.stage,
        stage_kind: ctx.stage_kind.clone(),
        phi: solid_fraction(rec),
        p: stress.p,
        q: stress.q,
        sigma_xx: stress.sigma[0],
        sigma_yy: stress.sigma[1],
        sigma_zz: stress.sigma[2],
        sigma_xy: stress.sigma[3],
        sigma_yz: stress.sigma[4],
        sigma_xz: stress.sigma[5],
        q_target: ctx.q_target,
        p_target: ctx.p_target,
        eps_v: run.eps_v,
        eps_a: run.eps_a,
        eps_q: run.eps_q,
        gamma: run.gamma,
        eps_v_stage: stage.eps_v,
        eps_a_stage: stage.eps_a,
        eps_q_stage: stage.eps_q,
        gamma_stage: stage.gamma,
        cycle: ctx.cyclic.map(|c| {
            c.omega_rad_per_s * (rec.time_s - c.stage_start_time_s) / (2.0 * std::f64::consts::PI)
        }),
        coord_cr: coord.coord_cr,
        coord_star: coord.coord_star,
        coord_mech: coord.coord_mech,
        coord_mech_thornton: coord.coord_mech_thornton,
        sliding_fraction: f_s,
        coord_iso: isostatic_coordination(f_s),
        n_rattlers: ratt.n_rattlers,
        nonrattler_fraction: ratt.nonrattler_fraction,
        e_kin,
        e_pot,
        energy_ratio: energy_ratio(e_kin, e_pot),
        percolation,
        w2_micro: None,
        w2_micro_norm: None,
        w2_macro: None,
        w2_macro_norm: None,
        inertial_number: inertial_number(rate, ctx.d50_m, rho_s, stress.p, ctx.p_tol_pa),
        unbalanced_force: unbalanced_force(&rec.contact_force, &rec.contacts),
        order_q6: bond_order_q6(&rec.contacts),
        overlap_max: overlap_max(rec),
    };

    if let Some((prev_rec, prev_row)) = prev {
        validate_record(prev_rec)?;
        let micro = micro_second_order_work(prev_rec, rec)?;
        let volume = 0.5 * (prev_rec.volume_m3() + rec.volume_m3());
        let macro_ = macro_second_order_work(prev_row, &row, volume);
        let scale = nicot_darve_scale_j(prev_rec, rec, volume);
        row.w2_micro = Some(micro.w2);
        row.w2_micro_norm = normalised(micro.w2, scale);
        row.w2_macro = Some(macro_.w2);
        row.w2_macro_norm = normalised(macro_.w2, scale);
    }
    Ok(row)
}

/// Largest overlap `δ / min(r_i, r_j)` over the record's contacts; `None` with no contact.
fn overlap_max(rec: &Record) -> Option<f64> {
    rec.contacts
        .iter()
        .map(|c| {
            let r_min = rec.radii[c.i as usize].min(rec.radii[c.j as usize]);
            c.overlap_m / r_min
        })
        .reduce(f64::max)
}
