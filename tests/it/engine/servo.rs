//! Cell controls: constant-volume triaxial keeps V to round-off, consolidation holds p,
//! drained triaxial holds the lateral stress, cyclic q(t) follows its target.

use jam::engine::sample::Packing;
use jam::engine::testing::{compress_frictionless, random_gas};
use jam::engine::{CellControl, Damping, Engine, EngineParams, Material, TimeStep};

const KN: f64 = 1.0e5;
const D: f64 = 1.0e-3;

fn material() -> Material {
    Material {
        kn_n_per_m: KN,
        ks_n_per_m: 0.5 * KN,
        friction: 0.3,
    }
}

fn params() -> EngineParams {
    EngineParams {
        time_step: TimeStep::Auto(0.1),
        damping: Damping {
            local_alpha: 0.3,
            background_drag: 0.05,
            ..Damping::default()
        },
        ..EngineParams::default()
    }
}

fn dense(seed: u64) -> Packing {
    let gas = random_gas(500, 0.3, D, 0.2, 2650.0, seed).unwrap();
    compress_frictionless(&gas, KN, 1e-3, 2e-5).unwrap()
}

#[test]
fn constant_volume_triaxial_keeps_volume_to_1e_minus_9() {
    // Frictionless: a dense frictional packing sheared at constant volume would dilate against
    // the cell and load itself far beyond the overlaps this test is about.
    let frictionless = Material {
        ks_n_per_m: 0.0,
        friction: 0.0,
        ..material()
    };
    let mut e = Engine::new(&dense(21), frictionless, params()).unwrap();
    let v0 = e.cell().determinant();
    e.set_control(CellControl::constant_volume_triaxial(2e-6 / e.dt_s()))
        .unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..10 {
        e.run(500).unwrap();
        worst = worst.max((e.cell().determinant() / v0 - 1.0).abs());
    }
    let o = e.observables();
    println!(
        "eps_a = {:.4}, |V/V0 - 1| <= {worst:.2e}, q = {:.3e} Pa",
        o.strains[2], o.q_pa
    );
    assert!(
        (o.strains[2] - 0.01).abs() < 1e-4,
        "axial strain {}",
        o.strains[2]
    );
    assert!(worst < 1e-9, "{worst:e}");
    assert!(
        o.q_pa > 0.0,
        "axial compression must build a positive deviator"
    );
}

#[test]
fn consolidation_holds_the_mean_stress_within_1_percent() {
    let mut e = Engine::new(&dense(22), material(), params()).unwrap();
    let p_target = 2.0e4; // Pa, p d / kn = 2e-4
    e.set_control(CellControl::consolidation(p_target, 1e-4 / e.dt_s()))
        .unwrap();
    e.run(30_000).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        e.run(100).unwrap();
        let o = e.observables();
        for a in 0..3 {
            worst = worst.max((o.stress_pa[(a, a)] / p_target - 1.0).abs());
        }
    }
    let o = e.observables();
    println!(
        "p = {:.1} Pa (target {p_target}), worst component error {worst:.2e}, phi {:.4}",
        o.p_pa, o.phi
    );
    assert!(worst < 0.01, "{worst:e}");
}

#[test]
fn drained_triaxial_holds_the_lateral_stress() {
    // A proportional servo lags by e = K ε̇ Δt / g: with K ≈ 1e8 Pa (affine estimate), a lateral
    // rate ~3e-7 per step and g = 0.1 that is ~300 Pa, 1.5 % of the target.
    let params = EngineParams {
        servo_gain: 0.1,
        ..params()
    };
    let mut e = Engine::new(&dense(23), material(), params).unwrap();
    let lateral = 2.0e4;
    e.set_control(CellControl::consolidation(lateral, 1e-4 / e.dt_s()))
        .unwrap();
    e.run(20_000).unwrap();
    e.set_control(CellControl::drained_triaxial(
        5e-7 / e.dt_s(),
        lateral,
        1e-4 / e.dt_s(),
    ))
    .unwrap();
    e.run(20_000).unwrap();
    let o = e.observables();
    let err = [0, 1].map(|a| (o.stress_pa[(a, a)] / lateral - 1.0).abs());
    println!(
        "sigma_xx {:.1}, sigma_yy {:.1}, q {:.1} Pa",
        o.stress_pa[(0, 0)],
        o.stress_pa[(1, 1)],
        o.q_pa
    );
    assert!(err[0] < 0.03 && err[1] < 0.03, "{err:?}");
    assert!(o.q_pa > 0.2 * lateral, "q = {}", o.q_pa);
}

#[test]
fn cyclic_deviator_follows_its_sine_at_constant_volume() {
    let mut e = Engine::new(&dense(24), material(), params()).unwrap();
    e.set_control(CellControl::consolidation(2.0e4, 1e-4 / e.dt_s()))
        .unwrap();
    e.run(20_000).unwrap();
    let v0 = e.cell().determinant();
    let amp = 4.0e3;
    let period = 20_000.0 * e.dt_s();
    e.set_control(CellControl::cyclic_deviatoric(
        amp,
        2.0 * std::f64::consts::PI / period,
        1e-4 / e.dt_s(),
    ))
    .unwrap();
    let mut worst: f64 = 0.0;
    let mut q_max: f64 = 0.0;
    for k in 0..400 {
        e.run(100).unwrap();
        let o = e.observables();
        if k >= 40 {
            worst = worst.max((o.q_pa - o.q_target_pa.unwrap()).abs() / amp);
        }
        q_max = q_max.max(o.q_pa);
    }
    println!("cyclic: worst |q - q(t)|/Q = {worst:.3}, max q = {q_max:.1}");
    assert!(worst < 0.1, "{worst}");
    assert!((q_max / amp - 1.0).abs() < 0.1);
    assert!((e.cell().determinant() / v0 - 1.0).abs() < 1e-9);
}
