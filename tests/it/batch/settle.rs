//! Settling stages finish: `consolidate` and `relax` with their default stops (the
//! unbalanced-force ratio of the load-bearing network, `docs/engine.md`, "Settling") end on
//! their condition, not their bound, in a number of steps set by the packing's relaxation
//! time, frictionless and frictional, monodisperse-like and lognormal.

use jam::batch::{execute_plan, plan, BatchOptions, Outcome};
use jam::program::Overrides;
use std::path::{Path, PathBuf};

/// A stage as its log states it: (kind, stop reason, steps, p at its end in Pa).
type StageLine = (String, String, u64, f64);

/// Each stage of a run as its log states it.
fn stages(log: &str) -> Vec<StageLine> {
    log.lines()
        .filter_map(|l| {
            let at = l.find("stage ")?;
            let rest = &l[at..];
            let (head, tail) = rest.split_once(") stopped on ")?;
            let kind = head.split_once('(')?.1.to_string();
            let (reason, state) = tail.split_once(" at phi")?;
            let steps = tail.rsplit_once(" after ")?.1.strip_suffix(" steps")?;
            let p_pa = state.split_once(", p = ")?.1.split_once(" Pa")?.0;
            Some((
                kind,
                reason.to_string(),
                steps.parse().ok()?,
                p_pa.parse().ok()?,
            ))
        })
        .collect()
}

/// Runs the experiment; per run: its id and its stages (and its warnings).
fn run(file: &str) -> Vec<(String, Vec<StageLine>)> {
    run_warned(file)
        .into_iter()
        .map(|(id, s, _)| (id, s))
        .collect()
}

fn run_warned(file: &str) -> Vec<(String, Vec<StageLine>, Vec<String>)> {
    let name = Path::new(file)
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .to_string();
    let out = std::env::temp_dir().join(format!(
        "jam-batch-settle-test-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let planned = plan(&[PathBuf::from(file)], &Overrides::default()).expect("plan");
    let opts = BatchOptions::new(&out);
    let mut runs = Vec::new();
    for (r, outcome) in execute_plan(&planned, &opts) {
        let Outcome::Done(report) = &outcome else {
            panic!("{outcome:?}");
        };
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        let log = std::fs::read_to_string(out.join(&name).join(&r.run.id).join("log.txt"))
            .expect("log.txt");
        let s = stages(&log);
        eprintln!("{}: {s:?}", r.run.id);
        runs.push((r.run.id.clone(), s, report.warnings.clone()));
    }
    let _ = std::fs::remove_dir_all(&out);
    runs
}

/// Local damping α of the files (the paper's value).
const ALPHA: f64 = 0.1;
/// The default stops: `relax` and `consolidate` end at these unbalanced-force ratios.
const U_RELAX: f64 = 1e-4;
const U_CONSOLIDATE: f64 = 1e-3;
/// Factor of safety on the estimate of [`relaxation_steps`].
const SAFETY: f64 = 4.0;

/// Steps for a packing to settle from an unbalanced-force ratio of order 1 to `u_stop`.
///
/// - `t_0 = sqrt(m/k_n)` of a mean sphere is `steps_per_t0` steps (Δt = 0.2 sqrt(m_min/k_n)).
/// - The slowest mode is a transverse wave of the cell's length L. The longitudinal speed is
///   `c_l ≈ 0.4 d/t_0` (bulk modulus `B ≈ Z φ k_n / (6π d)` at Z ≈ 6, φ ≈ 0.64); near
///   jamming `G/B ≈ 0.05` at `p d/k_n = 1e-3` (G ∝ Δφ^½, O'Hern et al., PRE 68, 011306), so
///   `c_t ≈ 0.09 d/t_0` and its period is `L / c_t ≈ 11 (L/d) t_0`.
/// - Local damping takes `4α` of a mode's energy per period; the unbalanced force, of order
///   its amplitude, falls by `e^{-2α}` a period: `ln(1/u_stop) / (2α)` periods.
fn relaxation_steps(l_over_d: f64, steps_per_t0: f64, u_stop: f64) -> f64 {
    let period_steps = 11.0 * l_over_d * steps_per_t0;
    period_steps * (1.0 / u_stop).ln() / (2.0 * ALPHA)
}

/// Steps of the servo's travel at its rate cap R (true strain rate per axis) from φ0 to at
/// most φ = 0.66: `ln(0.66/φ0) / (3 R Δt)`.
fn travel_steps(phi0: f64, rate_per_s: f64, dt_s: f64) -> f64 {
    (0.66f64 / phi0).ln() / (3.0 * rate_per_s * dt_s)
}

/// Δt = 0.2 sqrt(m_min / k_n) of 2650 kg/m³ spheres of diameter `d_min_m` at k_n = 1e5 N/m.
fn dt_s(d_min_m: f64) -> f64 {
    let m = 2650.0 * std::f64::consts::PI / 6.0 * d_min_m.powi(3);
    0.2 * (m / 1e5).sqrt()
}

/// (L/d, steps per t_0) of N spheres of mean volume `v_mean` (in units of the d_mean sphere's
/// volume, d_mean / d_min = `d_ratio`) at φ = 0.64.
fn scales(n: f64, v_mean: f64, d_ratio: f64) -> (f64, f64) {
    let l_over_d = (n * std::f64::consts::PI / 6.0 * v_mean / 0.64).cbrt();
    // t_0 of the mean mass over that of the smallest, over Δt = 0.2 t_0(m_min).
    let steps_per_t0 = (v_mean * d_ratio.powi(3)).sqrt() / 0.2;
    (l_over_d, steps_per_t0)
}

#[test]
fn bidisperse_packings_consolidate_and_relax_on_their_condition() {
    // 1 and 1.4 mm in equal numbers: d_mean 1.2 mm, mean volume (1 + 1.4³)/2 / 1.2³ of its
    // sphere's.
    let (l_over_d, per_t0) = scales(500.0, (1.0 + 1.4f64.powi(3)) / 2.0 / 1.728, 1.2);
    let relax_bound = SAFETY * relaxation_steps(l_over_d, per_t0, U_RELAX);
    let consolidate_bound = SAFETY * relaxation_steps(l_over_d, per_t0, U_CONSOLIDATE)
        + travel_steps(0.55, 10.0, dt_s(1e-3));
    eprintln!("bounds: consolidate {consolidate_bound:.0}, relax {relax_bound:.0} steps");
    let runs = run("tests/batch/settle_bidisperse.jam");
    assert_eq!(runs.len(), 3);
    for (id, s) in runs {
        assert_eq!(s.len(), 2, "{id}: {s:?}");
        // The consolidated state bears its stress on its own: at fixed volume, relaxed to a
        // ten times smaller unbalanced force, it keeps p within 2 % of the target (a packing
        // that only a creeping servo held at 100 kPa loses it within a period).
        let p_relaxed_pa = s[1].3;
        assert!(
            (p_relaxed_pa - 1e5).abs() < 0.02 * 1e5,
            "{id}: p fell to {p_relaxed_pa:.4e} Pa at fixed volume after consolidation"
        );
        for ((kind, reason, steps, _), bound) in s.iter().zip([consolidate_bound, relax_bound]) {
            assert!(
                reason != "bound",
                "{id}: {kind} hit its max after {steps} steps"
            );
            assert!(
                (*steps as f64) < bound,
                "{id}: {kind} took {steps} steps, above {bound:.0}"
            );
        }
    }
}

#[test]
fn a_lognormal_packing_consolidates_to_100_kpa_on_its_condition() {
    // ln d ~ N(0, 0.15²) truncated at ±3σ: d_min = e^-0.45 mm, mean volume e^(4.5 σ²) of the
    // median sphere's.
    let d_min_mm = (-0.45f64).exp();
    let (l_over_d, per_t0) = scales(400.0, (4.5f64 * 0.15 * 0.15).exp(), 1.0 / d_min_mm);
    let bound = SAFETY * relaxation_steps(l_over_d, per_t0, U_CONSOLIDATE)
        + travel_steps(0.55, 10.0, dt_s(1e-3 * d_min_mm));
    eprintln!("bound: consolidate {bound:.0} steps");
    for (id, s) in run("tests/batch/settle_lognormal.jam") {
        let (kind, reason, steps, _) = &s[0];
        assert!(
            reason != "bound",
            "{id}: {kind} hit its max after {steps} steps"
        );
        assert!(
            (*steps as f64) < bound,
            "{id}: {kind} took {steps} steps, above {bound:.0}"
        );
    }
}

#[test]
fn a_stage_cut_short_by_its_max_warns_with_what_it_reached() {
    let runs = run_warned("tests/batch/settle_bound.jam");
    let (_, s, warnings) = &runs[0];
    assert_eq!((s[0].1.as_str(), s[0].2), ("bound", 3000));
    let w = warnings
        .iter()
        .find(|w| w.contains("reached its bound"))
        .expect("a warning");
    assert!(
        w.contains("steps_stage = 3.0000e3") || w.contains("3000 steps"),
        "{w}"
    );
    assert!(w.contains("it reached phi = 0."), "{w}");
    assert!(
        w.contains("unbalanced_force = ") && w.contains("(stop below 1e-3)"),
        "{w}"
    );
}

/// The energy-ratio stops that were the defaults (`energy_ratio < 1e-6` for consolidate,
/// `< 1e-8` for relax), on the same states, for the record: each settled state is relaxed on
/// with them, within 3e5 steps (`tests/batch/settle_before_*.jam`; about 3 minutes).
#[test]
#[ignore]
fn energy_ratio_stops_on_the_same_states() {
    for f in ["bidisperse", "lognormal"] {
        run(&format!("tests/batch/settle_before_{f}.jam"));
    }
}

/// A sample that cannot carry its cyclic target runs out at the servo's `max rate`: from the
/// second record of the cyclic stage on, the axial strain grows at 0.2 /s between records
/// (`tests/batch/cyclic_run_out.jam`: q(t) = 1 MPa sin(20π t) on a frictionless sample at
/// 10 kPa, whose deviatoric strength is of order 1 kPa).
#[test]
fn a_cyclic_target_the_sample_cannot_carry_runs_out_at_the_rate_cap() {
    let out = std::env::temp_dir().join(format!(
        "jam-batch-settle-test-run-out-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let file = PathBuf::from("tests/batch/cyclic_run_out.jam");
    let planned = plan(&[file], &Overrides::default()).expect("plan");
    let opts = BatchOptions::new(&out);
    let (r, outcome) = execute_plan(&planned, &opts).remove(0);
    assert!(matches!(outcome, Outcome::Done(_)), "{outcome:?}");
    let dir = out.join("cyclic_run_out").join(&r.run.id);
    let rows = jam::output::series::read_series(dir.join("series.parquet")).expect("series");
    let cyclic: Vec<_> = rows.iter().filter(|r| r.stage == 1).collect();
    assert!(cyclic.len() >= 10, "{} cyclic records", cyclic.len());
    for w in cyclic[1..].windows(2) {
        let rate_per_s = (w[1].eps_a - w[0].eps_a).abs() / (w[1].time - w[0].time);
        assert!(
            (rate_per_s - 0.2).abs() < 0.002,
            "axial rate {rate_per_s} /s at step {}",
            w[1].step
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
