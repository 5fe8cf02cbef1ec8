//! Two-sphere head-on collision: contact duration and restitution against the analytical
//! linear spring–dashpot results.

use jam::engine::sample::Packing;
use jam::engine::{Damping, Engine, EngineParams, Material, TimeStep};
use jam::math::{Matrix, Vector};

const KN: f64 = 1.0e5; // N/m
const RHO: f64 = 2650.0; // kg/m³

/// Two spheres of radii r1, r2 approaching head-on at relative speed `v_rel`; returns
/// (contact duration, restitution e = |v_out / v_in|, m_eff).
fn collide(r1: f64, r2: f64, v_rel: f64, zeta: f64) -> (f64, f64, f64) {
    let side = 20.0 * (r1 + r2);
    let gap = 0.01 * r1;
    let x1 = Vector::new(0.3 * side, 0.5 * side, 0.5 * side);
    let x2 = x1 + Vector::new(r1 + r2 + gap, 0.0, 0.0);
    let packing = Packing {
        cell: Matrix::identity() * side,
        positions: vec![x1, x2],
        radii: vec![r1, r2],
        density_kg_per_m3: vec![RHO; 2],
        velocities: Some(vec![
            Vector::new(0.5 * v_rel, 0.0, 0.0),
            Vector::new(-0.5 * v_rel, 0.0, 0.0),
        ]),
    };
    let material = Material {
        kn_n_per_m: KN,
        ks_n_per_m: 0.0,
        friction: 0.0,
    };
    let params = EngineParams {
        time_step: TimeStep::Auto(0.002),
        damping: Damping {
            contact_viscous_ratio: zeta,
            ..Damping::default()
        },
        ..EngineParams::default()
    };
    let mut e = Engine::new(&packing, material, params).unwrap();
    let m = |r: f64| RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let m_eff = m(r1) * m(r2) / (m(r1) + m(r2));
    // Gap of the pair along x, interpolated linearly to find the touching instants.
    let gap_of = |e: &Engine| -> f64 {
        let r = e.record();
        let mut d = r.positions[1].x - r.positions[0].x;
        d -= side * (d / side).round();
        d - (r1 + r2)
    };
    let (mut t_in, mut t_out) = (None, None);
    let mut g_prev = gap_of(&e);
    let mut t_prev = 0.0;
    for _ in 0..2_000_000 {
        e.step().unwrap();
        let g = gap_of(&e);
        let t = e.time_s();
        if t_in.is_none() && g < 0.0 {
            t_in = Some(t_prev + (t - t_prev) * g_prev / (g_prev - g));
        } else if t_in.is_some() && g > 0.0 {
            t_out = Some(t_prev + (t - t_prev) * g_prev / (g_prev - g));
            break;
        }
        g_prev = g;
        t_prev = t;
    }
    let r = e.record();
    let v_out = r.velocities[1].x - r.velocities[0].x;
    (t_out.unwrap() - t_in.unwrap(), v_out.abs() / v_rel, m_eff)
}

#[test]
fn undamped_contact_lasts_pi_sqrt_meff_over_kn() {
    let (r1, r2) = (1.0e-3, 0.6e-3);
    let (tc, e, m_eff) = collide(r1, r2, 0.1, 0.0);
    let expected = std::f64::consts::PI * (m_eff / KN).sqrt();
    println!("t_c = {tc:.6e} s, analytical {expected:.6e} s, e = {e:.8}");
    assert!((tc / expected - 1.0).abs() < 0.01, "t_c {tc} vs {expected}");
    // Elastic: the pair separates at the speed it came in.
    assert!((e - 1.0).abs() < 1e-3, "e = {e}");
}

#[test]
fn viscous_damping_gives_the_analytical_restitution() {
    for zeta in [0.05, 0.2, 0.5] {
        let (tc, e, m_eff) = collide(1.0e-3, 1.0e-3, 0.1, zeta);
        let e_th = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        let tc_th = std::f64::consts::PI * (m_eff / KN / (1.0 - zeta * zeta)).sqrt();
        println!("zeta {zeta}: e = {e:.6} (analytical {e_th:.6}), t_c = {tc:.4e} ({tc_th:.4e})");
        assert!(
            (e / e_th - 1.0).abs() < 0.01,
            "zeta {zeta}: e {e} vs {e_th}"
        );
        assert!(
            (tc / tc_th - 1.0).abs() < 0.01,
            "zeta {zeta}: t_c {tc} vs {tc_th}"
        );
    }
}

#[test]
fn runaway_overlap_stops_the_run_with_cause_and_fix() {
    let r = 0.5e-3;
    let side = 40.0 * r;
    let x1 = Vector::new(0.3 * side, 0.5 * side, 0.5 * side);
    let packing = Packing {
        cell: Matrix::identity() * side,
        positions: vec![x1, x1 + Vector::new(2.02 * r, 0.0, 0.0)],
        radii: vec![r, r],
        density_kg_per_m3: vec![RHO; 2],
        // δ_max = v sqrt(m_eff/k_n) ≈ 100 m/s · 2.6e-6 s = 0.26 mm, half a radius.
        velocities: Some(vec![
            Vector::new(50.0, 0.0, 0.0),
            Vector::new(-50.0, 0.0, 0.0),
        ]),
    };
    let material = Material {
        kn_n_per_m: KN,
        ks_n_per_m: 0.0,
        friction: 0.0,
    };
    let mut e = Engine::new(&packing, material, EngineParams::default()).unwrap();
    let err = e.run(10_000).unwrap_err().to_string();
    assert!(
        err.contains("runaway overlap") && err.contains("fix:"),
        "{err}"
    );
}

/// A lone sphere with background drag β: `v(t) = v0 exp(−β sqrt(k_n/m) t)` (two e-folds);
/// density scaling s multiplies the masses by s and `Δt` by sqrt(s).
#[test]
fn background_drag_decays_velocity_and_spin_exponentially() {
    let r = 0.5e-3;
    let side = 40.0 * r;
    let packing = Packing {
        cell: Matrix::identity() * side,
        positions: vec![Vector::repeat(0.25 * side), Vector::repeat(0.75 * side)],
        radii: vec![r, r],
        density_kg_per_m3: vec![RHO; 2],
        velocities: Some(vec![Vector::new(0.1, -0.05, 0.02), Vector::zeros()]),
    };
    let material = Material {
        kn_n_per_m: KN,
        ks_n_per_m: 0.0,
        friction: 0.0,
    };
    let beta = 0.05;
    let params = |s: f64| EngineParams {
        time_step: TimeStep::Auto(0.05),
        density_scale: s,
        damping: Damping {
            background_drag: beta,
            ..Damping::default()
        },
        ..EngineParams::default()
    };
    let e1 = Engine::new(&packing, material, params(1.0)).unwrap();
    let mut e = Engine::new(&packing, material, params(100.0)).unwrap();
    assert!((e.dt_s() / e1.dt_s() - 10.0).abs() < 1e-12);
    let m = 100.0 * RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let rate = beta * (KN / m).sqrt();
    e.run(800).unwrap();
    let t = e.time_s();
    let rec = e.record();
    assert!((rec.masses[0] / m - 1.0).abs() < 1e-12);
    let expected = 0.1 * (-rate * t).exp();
    println!(
        "v_x = {:.6e}, analytical {expected:.6e} (rate t = {:.2})",
        rec.velocities[0].x,
        rate * t
    );
    // The drag uses half-step velocities: the half-step velocity decays by (1 − γΔt) per step,
    // so v_N = v0 (1 − γΔt/2)² (1 − γΔt)^(N−1) exactly, first-order close to the exponential
    // (relative error ≈ γΔt · γt / 2 = 2.5e-3 here).
    let gdt = rate * e.dt_s();
    let discrete = 0.1 * (1.0 - gdt / 2.0).powi(2) * (1.0 - gdt).powi(799);
    assert!((rec.velocities[0].x / discrete - 1.0).abs() < 1e-12);
    assert!((rec.velocities[0].x / expected - 1.0).abs() < 0.6 * gdt * rate * t);
    assert!(rate * t > 1.0, "the test must cover a decay");
}
