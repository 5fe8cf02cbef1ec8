//! The jamming point of frictionless and frictional sphere packings: compressed fast past
//! jamming, relaxed, then decompressed in small relaxed steps; the mean stress vanishes at φ_J,
//! found by a linear fit `p = C (φ − φ_J)` of the last jammed states (linear springs), or
//! from the bracket last jammed / first unjammed state when a frictional packing unjams abruptly.
//!
//! References: O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003): φ_J ≈ 0.639 for fast
//! quenches of frictionless spheres; Agnolin & Roux, PRE 76, 061302 (2007): ≈ 0.593 for μ = 0.3
//! and fast compression. Long version: `cargo test --release --test engine jamming:: -- --ignored`.

use jam::engine::testing::random_gas;
use jam::engine::{CellControl, Damping, Engine, EngineParams, Material, TimeStep};

const KN: f64 = 1.0e5;
const D: f64 = 1.0e-3;

/// Returns φ_J and prints the (φ, p) series.
fn phi_j(n: usize, mu: f64, relax_steps: u64, seed: u64) -> f64 {
    let gas = random_gas(n, 0.3, D, 0.0, 2650.0, seed).unwrap();
    let material = Material {
        kn_n_per_m: KN,
        ks_n_per_m: if mu > 0.0 { KN } else { 0.0 },
        friction: mu,
    };
    // Light drag so that soft modes relax in a few thousand steps; dashpots for the fast ones.
    let params = EngineParams {
        time_step: TimeStep::Auto(0.1),
        damping: Damping {
            background_drag: 0.05,
            contact_viscous_ratio: 0.5,
            ..Damping::default()
        },
        ..EngineParams::default()
    };
    let mut e = Engine::new(&gas, material, params).unwrap();
    let dt = e.dt_s();
    let p_unit = KN / D; // p d / kn is the dimensionless pressure
    let p_cap = 1e-3 * p_unit;
    // Fast compression (Δε = 3e-5 per step) that pauses whenever the pressure exceeds p_cap,
    // until the packing holds p_cap without compressing for 3000 steps: jammed.
    let compress = CellControl::isotropic_strain_rate(3e-5 / dt);
    let mut held = 0;
    while held < 3000 {
        if e.observables().p_pa < p_cap {
            e.set_control(compress).unwrap();
            held = 0;
        } else {
            e.set_control(CellControl::hold()).unwrap();
            held += 1;
        }
        e.step().unwrap();
    }
    e.set_control(CellControl::hold()).unwrap();
    e.run(relax_steps).unwrap();
    // Decompression in relaxed steps of Δφ/φ = 4e-4 or less.
    let mut series: Vec<(f64, f64)> = Vec::new();
    let mut dphi_rel = 4e-4;
    loop {
        let o = e.observables();
        let p = o.p_pa / p_unit;
        series.push((o.phi, p));
        if p < 1e-7 || series.len() > 200 {
            break;
        }
        // Halve the step while one step drops p by more than 15 % of p_cap (stiff frictional
        // packings), so that the fit sees several jammed states.
        if let [.., a, b] = series[..] {
            if a.1 - b.1 > 1.5e-4 && dphi_rel > 2.5e-5 {
                dphi_rel *= 0.5;
            }
        }
        let per_step = dphi_rel / 3.0 / 200.0;
        e.set_control(CellControl::isotropic_strain_rate(-per_step / dt))
            .unwrap();
        e.run(200).unwrap();
        e.set_control(CellControl::hold()).unwrap();
        e.run(relax_steps).unwrap();
    }
    // Fit p = C (φ − φ_J) on the jammed states below p = 6e-4 kn/d.
    let pts: Vec<(f64, f64)> = series
        .iter()
        .cloned()
        .filter(|&(_, p)| p > 1e-7 && p < 6e-4)
        .collect();
    // The last jammed state and the first unjammed one bracket φ_J.
    let k = series
        .iter()
        .position(|&(_, p)| p <= 1e-7)
        .unwrap_or(series.len() - 1);
    assert!(
        k >= 1,
        "the packing was not jammed after compression: {series:?}"
    );
    let bracket = (series[k].0, series[k - 1].0);
    let (phi_j, c) = if pts.len() >= 3 {
        let m = pts.len() as f64;
        let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (mx, my) = (sx / m, sy / m);
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
        let c = sxy / sxx;
        (mx - my / c, c)
    } else {
        // Frictional packings can unjam within one or two decompression steps: then φ_J is
        // the middle of the bracket, which is narrower than 4e-4 φ.
        (0.5 * (bracket.0 + bracket.1), f64::NAN)
    };
    println!("  phi_J bracketed by [{:.5}, {:.5}]", bracket.0, bracket.1);
    assert!(
        phi_j > bracket.0 - 2e-3 && phi_j < bracket.1 + 2e-3,
        "fit outside its bracket"
    );
    println!(
        "N = {n}, mu = {mu}: phi_J = {phi_j:.4} (fit on {} states, C = {c:.3e})",
        pts.len()
    );
    for (phi, p) in &series {
        println!("  phi {phi:.5}  p d/kn {p:.3e}");
    }
    phi_j
}

#[test]
fn frictionless_and_frictional_jamming_points_short() {
    let phi0 = phi_j(1000, 0.0, 2000, 1);
    assert!(
        (0.635..=0.650).contains(&phi0),
        "frictionless phi_J = {phi0}"
    );
    let phi3 = phi_j(1000, 0.3, 2000, 1);
    assert!(phi3 < phi0 - 0.02, "mu = 0.3: phi_J = {phi3} vs {phi0}");
    assert!((0.57..=0.625).contains(&phi3), "mu = 0.3: phi_J = {phi3}");
}

#[test]
#[ignore]
fn frictionless_and_frictional_jamming_points_long() {
    let phi0 = phi_j(4000, 0.0, 4000, 2);
    assert!(
        (0.635..=0.650).contains(&phi0),
        "frictionless phi_J = {phi0}"
    );
    let phi3 = phi_j(4000, 0.3, 4000, 2);
    assert!(phi3 < phi0 - 0.02, "mu = 0.3: phi_J = {phi3} vs {phi0}");
    assert!((0.57..=0.625).contains(&phi3), "mu = 0.3: phi_J = {phi3}");
}
