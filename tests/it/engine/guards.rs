//! The stability guard tells a runaway from a dense state: a time step ten times too large
//! stops with the runaway cause within a few hundred steps, while a packing held at a large
//! steady overlap runs on; `max_overlap` makes the overlap check strict.

use jam::engine::stability::{ENERGY_WINDOW_STEPS, RUNAWAY_OVERLAP_RATIO};
use jam::engine::testing::random_gas;
use jam::engine::{CellControl, Engine, EngineError, EngineParams, Material, TimeStep};

const KN: f64 = 1.0e5;
const D: f64 = 1.0e-3;

fn engine(n: usize, mu: f64) -> Engine {
    let gas = random_gas(n, 0.3, D, 0.2, 2650.0, 3).unwrap();
    let material = Material {
        kn_n_per_m: KN,
        ks_n_per_m: KN,
        friction: mu,
    };
    let params = EngineParams {
        time_step: TimeStep::Auto(0.2),
        ..EngineParams::default()
    };
    Engine::new(&gas, material, params).unwrap()
}

/// Compresses to a mean stress `p_pa` (each step 1e-5 strain) and holds the cell.
fn compress_to(e: &mut Engine, p_pa: f64) {
    let dt = e.dt_s();
    e.set_control(CellControl::isotropic_strain_rate(1e-5 / dt))
        .unwrap();
    while e.observables().p_pa < p_pa {
        e.step().unwrap();
        assert!(e.step_count() < 200_000, "no jammed state reached");
    }
    e.set_control(CellControl::hold()).unwrap();
}

#[test]
fn a_time_step_ten_times_too_large_stops_as_a_runaway_within_a_few_hundred_steps() {
    let mut e = engine(300, 0.3);
    // p d / kn = 1e-3: a jammed packing with contacts everywhere.
    compress_to(&mut e, 1e-3 * KN / D);
    e.run(2000).unwrap();
    let start = e.step_count();
    let dt = e.dt_s();
    e.set_time_step_unchecked(10.0 * dt);
    let err = loop {
        if let Err(err) = e.step() {
            break err;
        }
        assert!(e.step_count() - start < 300, "no stop in 300 steps");
    };
    let steps = e.step_count() - start;
    let msg = err.to_string();
    assert!(matches!(err, EngineError::Unstable { .. }), "{msg}");
    assert!(
        msg.contains("runaway") || msg.contains("NaN"),
        "the cause is named: {msg}"
    );
    assert!(msg.contains("fix: reduce the time step"), "{msg}");
    eprintln!("stopped after {steps} steps: {msg}");
}

#[test]
fn a_large_steady_overlap_runs_on_and_a_user_limit_makes_it_strict() {
    let mut e = engine(300, 0.0);
    // p d / kn = 2e-2: mean overlaps near 2 % of r, the largest several times that, beyond
    // the old fixed 5 % limit, far below the runaway bound.
    compress_to(&mut e, 2e-2 * KN / D);
    e.run(3 * ENERGY_WINDOW_STEPS).unwrap();
    let ratio = e.max_overlap_ratio();
    assert!(
        ratio > 0.05 && ratio < RUNAWAY_OVERLAP_RATIO,
        "largest overlap {ratio} between the old limit and the runaway bound"
    );
    // The same state under `max_overlap = 5 %` stops at the next step, naming the limit.
    e.set_overlap_limit(Some(0.05)).unwrap();
    let msg = e.step().unwrap_err().to_string();
    assert!(
        msg.contains("exceeds the material's max_overlap = 5 %"),
        "{msg}"
    );
    assert!(e.set_overlap_limit(Some(0.8)).is_err());
}
