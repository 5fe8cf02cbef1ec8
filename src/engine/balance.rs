//! The force balance of the load-bearing network, read from the engine between records: the
//! unbalanced-force ratio `⟨|F^p|⟩_p / ⟨|f^c|⟩_c` of the criteria column `unbalanced_force`,
//! the quantity the settling stops judge (rattlers carry no contact force, so they add
//! nothing to the numerator however fast they fly; `docs/engine.md`, "Settling").
//!
//! Also the time scale that settling and the stress servo share: one period of the packing's
//! slowest mode.
//!
//! Owns: the engine-side form of that ratio, and that period. May not touch: the state (read
//! only).

use super::Engine;

/// One period of the slowest mode of a periodic packing, `11 (L/d) t_0 / Δt` steps: the
/// transverse wave of the cell's length L, of speed `c_t ≈ 0.09 d/t_0` near jamming (`G/B ≈
/// 0.05`; O'Hern et al., PRE 68, 011306), with `t_0 = sqrt(m/k_n)` of the mean mass m and a
/// diameter d (`docs/engine.md`, "Settling"). Not rounded; the callers round as they need.
pub fn slowest_period_steps(
    cell_length_m: f64,
    diameter_m: f64,
    mean_mass_kg: f64,
    kn_n_per_m: f64,
    dt_s: f64,
) -> f64 {
    let t0_s = (mean_mass_kg / kn_n_per_m).sqrt();
    11.0 * cell_length_m / diameter_m * t0_s / dt_s
}

impl Engine {
    /// The unbalanced-force ratio `⟨|F^p|⟩_p / ⟨|f^c|⟩_c` of the last force pass: the mean
    /// magnitude of the resultant elastic contact force on a particle (over all particles)
    /// over the mean magnitude of a touching contact's force. `None` without a touching
    /// contact with a force. The criteria's `unbalanced_force` of a record of this state.
    pub fn unbalanced_force_ratio(&self) -> Option<f64> {
        self.assert_settled("unbalanced_force_ratio");
        let p = &self.particles;
        let h = self.cell.h;
        let kn = self.material.kn_n_per_m;
        let (mut sum_n, mut count) = (0.0, 0usize);
        for c in self.store.contacts.iter().filter(|c| c.touching()) {
            // The record's expressions (`Engine::record_into`): f = k_n δ l/|l| + f_t.
            let g = c.geometry(&h, &p.s, &p.r);
            let normal = g.branch * (kn * g.overlap_m / g.dist_m);
            sum_n += (normal + c.ft).norm();
            count += 1;
        }
        if count == 0 || sum_n.is_nan() || sum_n <= 0.0 || p.is_empty() {
            return None;
        }
        let resultant: f64 = p.f_contact.iter().map(|f| f.norm()).sum();
        Some((resultant / p.len() as f64) / (sum_n / count as f64))
    }
}

#[cfg(test)]
mod tests {
    use crate::engine::testing::random_gas;
    use crate::engine::{CellControl, Engine, EngineParams, Material, TimeStep};

    #[test]
    fn ratio_is_the_records_unbalanced_force_and_falls_as_a_packing_settles() {
        let gas = random_gas(200, 0.3, 1e-3, 0.2, 2650.0, 5).unwrap();
        let material = Material {
            kn_n_per_m: 1e5,
            ks_n_per_m: 1e5,
            friction: 0.3,
        };
        let mut params = EngineParams {
            time_step: TimeStep::Auto(0.2),
            ..EngineParams::default()
        };
        params.damping.local_alpha = 0.1;
        let mut e = Engine::new(&gas, material, params).unwrap();
        assert_eq!(e.unbalanced_force_ratio(), None, "a gas has no contact");
        let dt = e.dt_s();
        e.set_control(CellControl::isotropic_strain_rate(1e-5 / dt))
            .unwrap();
        // p d / k_n = 5e-3: well past jamming, so that the held packing stays jammed.
        while e.observables().p_pa < 5e-3 * 1e5 / 1e-3 {
            e.step().unwrap();
        }
        e.set_control(CellControl::hold()).unwrap();
        let moving = e.unbalanced_force_ratio().unwrap();
        let rec = e.record();
        let from_record =
            crate::criteria::unbalanced::unbalanced_force(&rec.contact_force, &rec.contacts)
                .unwrap();
        assert!(
            (moving - from_record).abs() <= 1e-12 * from_record,
            "{moving} vs the record's {from_record}"
        );
        e.run(20_000).unwrap();
        let settled = e.unbalanced_force_ratio().unwrap();
        assert!(
            settled < 1e-2 * moving,
            "held still, the network balances: {moving:.3e} -> {settled:.3e}, p = {}",
            e.observables().p_pa
        );
    }
}
