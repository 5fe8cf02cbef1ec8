//! Detectors on synthetic series with known answers: clean, noisy, interpolated and absent
//! crossings, ambiguous double crossings, the energy-ratio branches, the Göncü fit, the q peak,
//! and which detectors each stage kind gets.

use jam::criteria::detect::pressure_fit::fit;
use jam::criteria::detect::{
    detect_run, detectors_for, split_stages, DetectConfig, Direction, PressureScale, StageSeries,
    Transition,
};
use jam::criteria::series::{Percolation, SeriesRow};
use jam::program::StageKind;

use crate::common;
use common::quiet_row;

/// A stress-free row of `stage` at step `step`; fields a test does not set are physically
/// neutral (no contacts, no stress).
fn row(stage: u32, kind: &str, step: u64, phi: f64) -> SeriesRow {
    SeriesRow {
        n_rattlers: 100,
        percolation: vec![1.0, 1.5, 2.2]
            .into_iter()
            .map(|k| Percolation {
                k,
                index: [0.0; 3],
                wraps: [false; 3],
            })
            .collect(),
        ..quiet_row(stage, kind, step, step as f64 * 1e-6, phi)
    }
}

/// A compression from `phi0` to `phi1` in `n` records, stage 0.
fn compression(phi0: f64, phi1: f64, n: usize) -> Vec<SeriesRow> {
    (0..n)
        .map(|i| {
            let phi = phi0 + (phi1 - phi0) * i as f64 / (n - 1) as f64;
            row(0, "compress", 100 * i as u64, phi)
        })
        .collect()
}

fn one<'a>(ts: &'a [Transition], stage: u32, id: &str) -> &'a Transition {
    let found: Vec<&Transition> = ts
        .iter()
        .filter(|t| t.stage == stage && t.detector == id)
        .collect();
    assert_eq!(found.len(), 1, "exactly one row for ({stage}, {id})");
    found[0]
}

fn run(rows: &[SeriesRow], cfg: &DetectConfig) -> Vec<Transition> {
    detect_run(&split_stages(rows).unwrap(), cfg)
}

const P_TOL: f64 = 1e3;

#[test]
fn clean_linear_crossing_gives_phi_c_to_interpolation_precision() {
    // p(φ) = p_tol + K (φ − φ_c): crosses p_tol exactly at φ_c, between two records.
    let (k_pa, phi_c) = (1e6, 0.64137);
    let mut rows = compression(0.60, 0.70, 201);
    for r in &mut rows {
        r.p = (P_TOL + k_pa * (r.phi - phi_c)).max(0.0);
    }
    let t = run(&rows, &DetectConfig::default());
    let s = one(&t, 0, "stress");
    assert!(s.fired && !s.ambiguous);
    assert_eq!(s.direction, Direction::Jamming);
    assert_eq!(s.coordinate, "phi");
    assert!((s.value.unwrap() - phi_c).abs() < 1e-12, "{:?}", s.value);
    // The first record past φ_c is record 83 (φ = 0.6415); time interpolates linearly too.
    assert_eq!(s.step, Some(8300));
    let t_expected = 1e-4 * (phi_c - 0.60) / 0.0005;
    assert!((s.time.unwrap() - t_expected).abs() < 1e-14);
}

#[test]
fn decompression_unjams_where_p_falls_below_p_tol() {
    let (k_pa, phi_c) = (1e6, 0.62131);
    let mut rows: Vec<SeriesRow> = (0..120)
        .map(|i| row(1, "decompress", i, 0.66 - 0.0005 * i as f64))
        .collect();
    for r in &mut rows {
        r.p = (P_TOL + k_pa * (r.phi - phi_c)).max(0.0);
    }
    let t = run(&rows, &DetectConfig::default());
    let s = one(&t, 1, "stress");
    assert_eq!(s.direction, Direction::Unjamming);
    assert!(s.fired);
    assert!((s.value.unwrap() - phi_c).abs() < 1e-12, "{:?}", s.value);
}

#[test]
fn a_one_record_blip_is_rejected_by_persistence() {
    let phi_c = 0.6437;
    let mut rows = compression(0.60, 0.70, 101); // Δφ = 0.001
    for r in &mut rows {
        r.p = (P_TOL + 1e6 * (r.phi - phi_c)).max(0.0);
    }
    rows[20].p = 2.0 * P_TOL; // φ = 0.62: one noisy record above p_tol
    let held = run(&rows, &DetectConfig::default());
    let s = one(&held, 0, "stress");
    assert!(s.fired && !s.ambiguous);
    assert!((s.value.unwrap() - phi_c).abs() < 1e-12);

    // Without persistence the blip counts: it is reported first, and flagged ambiguous.
    let cfg = DetectConfig {
        persist: 1,
        ..DetectConfig::default()
    };
    let t = run(&rows, &cfg);
    let s = one(&t, 0, "stress");
    assert!(s.fired && s.ambiguous);
    assert!(s.value.unwrap() > 0.619 && s.value.unwrap() <= 0.62);
}

#[test]
fn interpolated_value_lies_between_the_records_at_the_linear_root() {
    // Coarse records (Δφ = 0.01) and a crossing at 30 % of the interval from 0.64 to 0.65.
    let mut rows = compression(0.60, 0.70, 11);
    let p_at = [
        0.0, 0.0, 0.0, 0.0, 700.0, 1700.0, 2700.0, 3700.0, 4700.0, 5700.0, 6700.0,
    ];
    for (r, p) in rows.iter_mut().zip(p_at) {
        r.p = p;
    }
    let t = run(&rows, &DetectConfig::default());
    let s = one(&t, 0, "stress");
    assert!((s.value.unwrap() - 0.643).abs() < 1e-12, "{:?}", s.value);
    assert_eq!(s.step, Some(500));
}

#[test]
fn no_crossing_is_reported_as_not_fired() {
    let mut rows = compression(0.55, 0.60, 50);
    for r in &mut rows {
        r.p = 10.0; // always stress-free
    }
    let t = run(&rows, &DetectConfig::default());
    for id in [
        "stress",
        "coord_cr_6",
        "nonrattler_0.83",
        "percolation_k1",
        "w2_micro",
    ] {
        let s = one(&t, 0, id);
        assert!(!s.fired && !s.ambiguous, "{id}");
        assert_eq!((s.value, s.step, s.time), (None, None, None), "{id}");
    }
}

#[test]
fn two_held_crossings_report_the_first_and_are_ambiguous() {
    let mut rows = compression(0.60, 0.62, 21);
    // Jams at record 3 (5 records), unjams for 4 records, jams again at record 12.
    for (i, r) in rows.iter_mut().enumerate() {
        r.p = if (3..8).contains(&i) || i >= 12 {
            3e3
        } else {
            0.0
        };
    }
    let t = run(&rows, &DetectConfig::default());
    let s = one(&t, 0, "stress");
    assert!(s.fired && s.ambiguous);
    assert_eq!(s.step, Some(300));
    // p goes 0 → 3000 over [φ_2, φ_3]: p_tol is a third of the way.
    assert!((s.value.unwrap() - (0.602 + 0.001 / 3.0)).abs() < 1e-12);
}

#[test]
fn energy_ratio_branches_cross_at_the_known_phi() {
    // ln R_c = −5 − 200 (φ − 0.6) on compression; ln R_d = ln R_c + 40 (φ − φ*) on
    // decompression, on a different φ grid: the branches cross at φ* exactly.
    let phi_star = 0.62131;
    let ln_rc = |phi: f64| -5.0 - 200.0 * (phi - 0.6);
    let mut rows = compression(0.58, 0.68, 101);
    for r in &mut rows {
        r.energy_ratio = Some(ln_rc(r.phi).exp());
    }
    let stressed = rows.len() as u64;
    for i in 0..93 {
        let phi = 0.6777 - 0.00107 * i as f64;
        let mut r = row(1, "decompress", 100 * (stressed + i), phi);
        r.p = 1e5;
        r.energy_ratio = Some((ln_rc(phi) + 40.0 * (phi - phi_star)).exp());
        rows.push(r);
    }
    let t = run(&rows, &DetectConfig::default());
    assert!(t
        .iter()
        .all(|t| t.stage != 0 || t.detector != "energy_ratio"));
    let e = one(&t, 1, "energy_ratio");
    assert!(e.fired && !e.ambiguous);
    assert_eq!(e.direction, Direction::Unjamming);
    assert!((e.value.unwrap() - phi_star).abs() < 1e-12, "{:?}", e.value);
}

#[test]
fn energy_ratio_without_a_preceding_compression_does_not_fire() {
    let rows: Vec<SeriesRow> = (0..30)
        .map(|i| {
            let mut r = row(0, "decompress", i, 0.65 - 0.001 * i as f64);
            r.p = 1e5;
            r.energy_ratio = Some(1e-3);
            r
        })
        .collect();
    let e = run(&rows, &DetectConfig::default());
    assert!(!one(&e, 0, "energy_ratio").fired);
}

#[test]
fn goncu_fit_recovers_phi_c_from_data_on_the_fit_law() {
    // P/(C* φ) = P_ref ln(φ/φ_c) with P = p r0/kn, C* rising with φ like a real packing.
    let (phi_c, p_ref, r0, kn) = (0.63912, 0.0371, 1e-4, 1e8);
    let mut rows = compression(0.60, 0.70, 201);
    for r in &mut rows {
        r.coord_star = if r.phi > phi_c {
            6.0 + 8.0 * (r.phi - phi_c).sqrt()
        } else {
            0.0
        };
        let big_p = if r.phi > phi_c {
            p_ref * r.coord_star * r.phi * (r.phi / phi_c).ln()
        } else {
            0.0
        };
        r.p = big_p * kn / r0;
    }
    let scale = PressureScale {
        r0_m: r0,
        kn_n_per_m: kn,
    };
    let f = fit(&rows, P_TOL, Some(scale)).unwrap();
    assert!((f.phi_c - phi_c).abs() < 1e-9, "{}", f.phi_c);
    assert!((f.p_ref - p_ref).abs() < 1e-9 * p_ref, "{}", f.p_ref);
    // The scale changes P_ref, not φ_c.
    let g = fit(&rows, P_TOL, None).unwrap();
    assert!((g.phi_c - phi_c).abs() < 1e-9);
    assert!((g.p_ref - p_ref * kn / r0).abs() < 1e-9 * g.p_ref);
    // Through the detector table.
    let cfg = DetectConfig {
        pressure_scale: Some(scale),
        ..DetectConfig::default()
    };
    let t = run(&rows, &cfg);
    let pf = one(&t, 0, "pressure_fit");
    assert!(pf.fired && (pf.value.unwrap() - phi_c).abs() < 1e-9);
}

#[test]
fn goncu_fit_with_too_few_jammed_records_is_an_error_not_a_number() {
    let rows = compression(0.60, 0.62, 10);
    let e = fit(&rows, P_TOL, None).unwrap_err();
    assert!(e.contains("at least 3 jammed records"), "{e}");
    assert!(!one(&run(&rows, &DetectConfig::default()), 0, "pressure_fit").fired);
}

#[test]
fn q_peak_of_a_parabolic_stress_strain_curve_is_its_vertex() {
    // q(ε) = q_max − a (ε − ε*)², ε in %: the slope between records sits at their midpoints
    // and is linear in ε, so its zero is the vertex exactly.
    let (q_max, a, eps_star) = (50e3, 1e3, 5.783);
    let rows: Vec<SeriesRow> = (0..=120)
        .map(|i| {
            let mut r = row(2, "triaxial", 10 * i, 0.6);
            r.eps_a_stage = 0.001 * i as f64; // 0.1 % per record
            let e = 100.0 * r.eps_a_stage;
            r.q = q_max - a * (e - eps_star).powi(2);
            r.p = 2e4;
            r
        })
        .collect();
    let t = run(&rows, &DetectConfig::default());
    let q = one(&t, 2, "q_peak");
    assert!(q.fired && !q.ambiguous);
    assert_eq!(q.coordinate, "eps_a_stage");
    assert!((q.value.unwrap() - eps_star).abs() < 1e-9, "{:?}", q.value);
    // The first record lower than the one before: ε = 5.9 % (q still rises to 5.8 %).
    assert_eq!(q.step, Some(590));
}

/// A triaxial stage of records 0.1 % of axial strain apart, q(ε) given with ε in %.
fn triaxial_curve(n: u64, q: impl Fn(f64) -> f64) -> Vec<SeriesRow> {
    (0..=n)
        .map(|i| {
            let mut r = row(2, "triaxial", 10 * i, 0.6);
            r.eps_a_stage = 0.001 * i as f64;
            r.q = q(100.0 * r.eps_a_stage);
            r.p = 2e5;
            r
        })
        .collect()
}

#[test]
fn q_max_of_a_parabolic_peak_and_collapse_is_its_vertex_as_q_peak() {
    // q(ε) = q_max − a (ε − ε*)², falling to 11 kPa (below half the peak) by ε = 12 %: the
    // parabola through the largest record and its neighbours is the curve itself.
    let (q_max, a, eps_star) = (50e3, 1e3, 5.783);
    let rows = triaxial_curve(120, |e| q_max - a * (e - eps_star).powi(2));
    let t = run(&rows, &DetectConfig::default());
    let m = one(&t, 2, "q_max");
    assert!(m.fired && !m.ambiguous, "{m:?}");
    assert_eq!(m.coordinate, "eps_a_stage");
    assert!((m.value.unwrap() - eps_star).abs() < 1e-9, "{:?}", m.value);
    // The largest record: ε = 5.8 %.
    assert_eq!(m.step, Some(580));
    let p = one(&t, 2, "q_peak");
    assert!((p.value.unwrap() - m.value.unwrap()).abs() < 1e-9);
}

#[test]
fn q_max_finds_the_top_of_a_plateau_where_q_peak_finds_its_start() {
    // Two parabolic humps, 245 kPa at 2 % and 250 kPa at 5 %, then a collapse from 6.5 %
    // (80 kPa per %): the first held decrease is the first hump's top, the maximum the second's.
    let hump = |h: f64, c: f64, e: f64| h - 5e3 * (e - c).powi(2);
    let curve = |h1: f64| {
        move |e: f64| {
            if e < 3.5 {
                hump(h1, 2.0, e)
            } else if e < 6.5 {
                hump(250e3, 5.0, e)
            } else {
                hump(250e3, 5.0, 6.5) - 80e3 * (e - 6.5)
            }
        }
    };
    let t = run(&triaxial_curve(90, curve(245e3)), &DetectConfig::default());
    let p = one(&t, 2, "q_peak");
    assert!((p.value.unwrap() - 2.0).abs() < 1e-9, "{p:?}");
    let m = one(&t, 2, "q_max");
    assert!(m.fired && !m.ambiguous, "{m:?}");
    assert!((m.value.unwrap() - 5.0).abs() < 1e-9, "{m:?}");
    // A first hump within q_tol (1 kPa) of the top, past a dip: a rival, so ambiguous.
    let t = run(
        &triaxial_curve(90, curve(249.5e3)),
        &DetectConfig::default(),
    );
    let m = one(&t, 2, "q_max");
    assert!(
        m.fired && m.ambiguous && (m.value.unwrap() - 5.0).abs() < 1e-9,
        "{m:?}"
    );
}

#[test]
fn q_max_does_not_fire_without_a_collapse() {
    // Hardening to the end of the stage, and a peak that softens only to 60 % of itself.
    let hardening = triaxial_curve(60, |e| 1e5 * (1.0 - (-e).exp()));
    let t = run(&hardening, &DetectConfig::default());
    assert!(!one(&t, 2, "q_max").fired);
    let soft = triaxial_curve(60, |e| {
        if e < 2.0 {
            5e4 * e
        } else {
            1e5 - 1e4 * (e - 2.0)
        }
    });
    let t = run(&soft, &DetectConfig::default());
    assert!(!one(&t, 2, "q_max").fired);
    assert!(one(&t, 2, "q_peak").fired);
}

#[test]
fn yield_stress_fires_where_the_later_of_q_and_p_crosses() {
    // p = 1 kPa at ε = 1 %, q = 1 kPa at ε = 2.37 % (both linear): q is the later one.
    let rows: Vec<SeriesRow> = (0..=60)
        .map(|i| {
            let mut r = row(0, "triaxial", i, 0.6);
            r.eps_a_stage = 0.001 * i as f64;
            let e = 100.0 * r.eps_a_stage;
            r.p = (1e3 * e).max(0.0);
            r.q = 1e3 + 800.0 * (e - 2.37);
            r
        })
        .collect();
    let t = run(&rows, &DetectConfig::default());
    let y = one(&t, 0, "yield_stress");
    assert_eq!(y.direction, Direction::Jamming);
    assert!(
        y.fired && (y.value.unwrap() - 2.37).abs() < 1e-12,
        "{:?}",
        y.value
    );
}

#[test]
fn second_order_work_is_placed_at_increment_midpoints() {
    // W2 of the increment ending at record i, a linear function of the increment's midpoint
    // m_i, unjamming (a stressed, static compression): turns negative for good at φ* = 0.6504,
    // the zero interpolated between midpoints.
    let phi_star = 0.6504;
    let mut rows = compression(0.63, 0.67, 41);
    for (i, r) in rows.iter_mut().enumerate() {
        r.p = 1e4 + 100.0 * i as f64;
        (r.sigma_xx, r.sigma_yy, r.sigma_zz) = (r.p, r.p, r.p);
        r.e_pot = 1.0;
        r.energy_ratio = Some(1e-6);
    }
    for i in 1..rows.len() {
        let m = 0.5 * (rows[i - 1].phi + rows[i].phi);
        rows[i].w2_micro = Some(3.0 * (phi_star - m));
        rows[i].w2_macro = Some(3.0 * (phi_star - m));
    }
    let t = run(&rows, &DetectConfig::default());
    for id in ["w2_micro", "w2_macro"] {
        let w = one(&t, 0, id);
        assert_eq!(w.direction, Direction::Unjamming);
        assert!(w.fired, "{id}");
        assert!(
            (w.value.unwrap() - phi_star).abs() < 1e-12,
            "{id}: {:?}",
            w.value
        );
    }
}

#[test]
fn mechanical_coordination_crosses_the_isostatic_value_of_its_sliding_fraction() {
    // f_s = 0.5 ⇒ Z_iso = 12 / 2.5 = 4.8; Z_m = 4 + 20 (φ − 0.6) reaches 4.8 at φ = 0.64.
    let mut rows = compression(0.60, 0.70, 101);
    for r in &mut rows {
        r.sliding_fraction = 0.5;
        r.coord_iso = 12.0 / (3.0 - r.sliding_fraction);
        r.coord_mech = Some(4.0 + 20.0 * (r.phi - 0.6));
        r.coord_mech_thornton = Some(3.9 + 20.0 * (r.phi - 0.6));
        r.coord_cr = 3.0 + 50.0 * (r.phi - 0.6); // reaches 6 at φ = 0.66
        r.coord_star = 4.5 + 50.0 * (r.phi - 0.6); // reaches 6 at φ = 0.63
        r.nonrattler_fraction = (r.phi - 0.6) * 10.0; // 0.83 at φ = 0.683
    }
    let t = run(&rows, &DetectConfig::default());
    let close = |id: &str, phi: f64| {
        let v = one(&t, 0, id).value.unwrap();
        assert!((v - phi).abs() < 1e-12, "{id}: {v}");
    };
    close("coord_mech_iso", 0.64);
    close("coord_mech_thornton_iso", 0.645);
    close("coord_cr_6", 0.66);
    close("coord_star_6", 0.63);
    close("nonrattler_0.83", 0.683);
}

#[test]
fn percolation_all_directions_and_fragile_fire_at_their_records() {
    let mut rows = compression(0.60, 0.62, 21);
    for (i, r) in rows.iter_mut().enumerate() {
        let p = &mut r.percolation[1]; // k = 1.5
        p.wraps = [i >= 6, i >= 8, i >= 10];
        // By extent the cluster reaches the cell two records before it wraps.
        p.index = [4, 6, 8].map(|j| if i >= j { 1.0 } else { 0.5 });
    }
    let t = run(&rows, &DetectConfig::default());
    let strict = one(&t, 0, "percolation_k1p5");
    let fragile = one(&t, 0, "percolation_k1p5_fragile");
    assert!(strict.fired && fragile.fired);
    assert!((strict.value.unwrap() - 0.608).abs() < 1e-12);
    assert!((fragile.value.unwrap() - 0.604).abs() < 1e-12);
    assert_eq!(strict.step, Some(800));
    let wrap = one(&t, 0, "percolation_k1p5_wrap");
    let wrap_fragile = one(&t, 0, "percolation_k1p5_wrap_fragile");
    assert!((wrap.value.unwrap() - 0.610).abs() < 1e-12);
    assert!((wrap_fragile.value.unwrap() - 0.606).abs() < 1e-12);
    assert_eq!(wrap.step, Some(1000));
    assert!(!one(&t, 0, "percolation_k2p2").fired);
}

#[test]
fn elastic_energy_vanishing_is_found_at_a_millionth_of_its_stage_maximum() {
    // e_pot = E0 (φ − φ_c) above φ_c, falling on decompression from φ = 0.66; a record sits
    // at φ_c, so the law is linear between the two records around the threshold.
    let (e0, phi_c) = (2.0, 0.62);
    let rows: Vec<SeriesRow> = (0..200)
        .map(|i| {
            let mut r = row(0, "decompress", i, 0.66 - 0.0004 * i as f64);
            r.p = if r.phi > phi_c { 1e5 } else { 0.0 };
            r.e_pot = (e0 * (r.phi - phi_c)).max(0.0);
            r
        })
        .collect();
    let t = run(&rows, &DetectConfig::default());
    let e = one(&t, 0, "epot_zero");
    let expected = phi_c + 1e-6 * (0.66 - phi_c);
    assert!(
        e.fired && (e.value.unwrap() - expected).abs() < 1e-12,
        "{:?}",
        e.value
    );
}

#[test]
fn each_stage_kind_gets_its_detectors_one_row_each() {
    let cfg = DetectConfig::default();
    let mut rows = compression(0.6, 0.65, 10);
    rows.extend((0..10).map(|i| row(1, "decompress", 20 + i, 0.65)));
    rows.extend((0..10).map(|i| row(2, "triaxial", 40 + i, 0.65)));
    rows.extend((0..10).map(|i| {
        let mut r = row(3, "cyclic", 60 + i, 0.65);
        r.cycle = Some(0.1 * i as f64);
        r
    }));
    rows.extend((0..10).map(|i| row(4, "shear", 80 + i, 0.65)));
    let t = run(&rows, &cfg);
    for (stage, kind) in [
        (0, StageKind::Compress),
        (1, StageKind::Decompress),
        (2, StageKind::Triaxial),
        (3, StageKind::Cyclic),
        (4, StageKind::Shear),
    ] {
        let ids: Vec<&str> = t
            .iter()
            .filter(|t| t.stage == stage)
            .map(|t| t.detector.as_str())
            .collect();
        let expected = detectors_for(kind, &cfg);
        assert_eq!(ids, expected.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(t
            .iter()
            .filter(|t| t.stage == stage)
            .all(|t| t.stage_kind == kind && t.coordinate == kind.coordinate()));
    }
    let common = [
        "stress",
        "coord_cr_6",
        "coord_star_6",
        "coord_mech_iso",
        "coord_mech_thornton_iso",
        "nonrattler_0.83",
        "epot_zero",
        "percolation_k1",
        "percolation_k1_fragile",
        "percolation_k1p5",
        "percolation_k1p5_fragile",
        "percolation_k2p2",
        "percolation_k2p2_fragile",
        "percolation_k1_wrap",
        "percolation_k1p5_wrap_fragile",
        "percolation_k2p2_wrap",
        "w2_micro",
        "w2_macro",
    ];
    for kind in StageKind::RECORDED {
        let ids = detectors_for(kind, &cfg);
        for c in common {
            assert!(ids.iter().any(|i| i == c), "{kind}: {c}");
        }
        let has = |id: &str| ids.iter().any(|i| i == id);
        assert_eq!(has("q_peak"), kind.is_shearing(), "{kind}");
        assert_eq!(has("q_max"), kind.is_shearing(), "{kind}");
        assert_eq!(has("yield_stress"), kind.is_shearing(), "{kind}");
        assert_eq!(has("energy_ratio"), kind == StageKind::Decompress, "{kind}");
        assert_eq!(
            has("pressure_fit"),
            matches!(
                kind,
                StageKind::Compress | StageKind::Decompress | StageKind::Consolidate
            ),
            "{kind}"
        );
    }
    assert_eq!(StageKind::Cyclic.coordinate(), "cycle");
    assert_eq!(StageKind::Shear.coordinate(), "gamma_stage");
}

#[test]
fn bad_series_and_bad_config_are_clear_errors() {
    let mut rows = compression(0.6, 0.65, 4);
    rows[2].stage_kind = "squash".into();
    let e = split_stages(&rows).unwrap_err();
    assert!(e.contains("squash") && e.contains("stage 1"), "{e}");

    let mut rows = compression(0.6, 0.65, 4);
    rows[1].stage = 1;
    let e = split_stages(&rows).unwrap_err();
    assert!(e.contains("stage 1 appears twice"), "{e}");

    let cfg = DetectConfig {
        persist: 0,
        ..DetectConfig::default()
    };
    assert!(cfg.validate().unwrap_err().contains("persist"));
    let cfg = DetectConfig {
        percolation_k: vec![1.0, 1.0],
        ..DetectConfig::default()
    };
    assert!(cfg.validate().unwrap_err().contains("twice"));
    assert!(DetectConfig::default().validate().is_ok());
    let stages: Vec<StageSeries> = Vec::new();
    assert!(detect_run(&stages, &DetectConfig::default()).is_empty());
}

#[test]
fn cyclic_liquefaction_is_reported_in_cycles() {
    // GIV-like: p decays linearly with the cycle number while q cycles; p falls below p_tol at
    // c* = 2.71 cycles, between records 0.02 cycles apart.
    let c_star = 2.71;
    let rows: Vec<SeriesRow> = (0..250)
        .map(|i| {
            let c = 0.02 * i as f64 + 0.003;
            let mut r = row(3, "cyclic", 50 * i, 0.62);
            r.cycle = Some(c);
            r.q = 1e4 * (2.0 * std::f64::consts::PI * c).sin();
            r.q_target = Some(r.q);
            r.p = (P_TOL + 2e4 * (c_star - c)).max(0.0);
            r
        })
        .collect();
    let t = run(&rows, &DetectConfig::default());
    let s = one(&t, 3, "stress");
    assert_eq!(s.direction, Direction::Unjamming);
    assert_eq!(s.coordinate, "cycle");
    assert!((s.value.unwrap() - c_star).abs() < 1e-12, "{:?}", s.value);
    assert!(
        t.iter().all(|t| t.detector != "q_peak"),
        "no q_peak on a cyclic stage"
    );
}

#[test]
fn simple_shear_peak_is_found_on_the_shear_stress_in_gamma() {
    // τ = σ_xz = τ_max − a (γ − γ*)², q stays 0 under simple shear.
    let (tau_max, a, g_star) = (3e4, 2e6, 0.1234);
    let rows: Vec<SeriesRow> = (0..=300)
        .map(|i| {
            let mut r = row(4, "shear", i, 0.6);
            r.gamma_stage = 0.001 * i as f64;
            r.sigma_xz = tau_max - a * (r.gamma_stage - g_star).powi(2);
            r.p = 5e4;
            r
        })
        .collect();
    let t = run(&rows, &DetectConfig::default());
    let q = one(&t, 4, "q_peak");
    assert_eq!(q.coordinate, "gamma_stage");
    assert!(
        q.fired && (q.value.unwrap() - g_star).abs() < 1e-9,
        "{:?}",
        q.value
    );
}

#[test]
fn detection_is_deterministic_bit_for_bit() {
    let mut rows = compression(0.60, 0.70, 201);
    for r in &mut rows {
        r.p = (P_TOL + 1e6 * (r.phi - 0.6413)).max(0.0);
        r.coord_cr = 3.0 + 50.0 * (r.phi - 0.6);
    }
    let a = run(&rows, &DetectConfig::default());
    let b = run(&rows, &DetectConfig::default());
    let bits = |t: &[Transition]| -> Vec<Option<u64>> {
        t.iter().map(|t| t.value.map(f64::to_bits)).collect()
    };
    assert_eq!(a, b);
    assert_eq!(bits(&a), bits(&b));
}
