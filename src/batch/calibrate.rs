//! Wall-time estimate of a planned run for `jam run --dry-run`: this binary's throughput,
//! measured by a few hundred calibration steps on the run's own sample, times the particle-steps
//! of [`super::estimate`].
//!
//! Owns: the calibration. May not touch: the plan or the results folder (nothing is written).

use super::estimate::Estimate;
use super::PlannedRun;
use crate::engine::CellControl;
use crate::program::{Run, SampleSpec};
use crate::run::{build_engine, experiment_stem, RunTarget};
use std::collections::HashMap;
use std::time::Instant;

/// Steps timed, after [`WARM_UP_STEPS`] untimed ones (the first neighbour builds and page
/// faults).
pub const CALIBRATION_STEPS: u64 = 300;
/// Steps before the timed ones.
pub const WARM_UP_STEPS: u64 = 20;

/// Particle-steps per second of wall time of this binary on the run's own sample (generated
/// or read, in a held cell); `None` for a sample from a save, which does not exist before the
/// run.
pub fn particle_steps_per_s(run: &Run) -> Result<Option<f64>, String> {
    if matches!(run.sample, SampleSpec::FromSave { .. }) {
        return Ok(None);
    }
    let target = RunTarget {
        results_dir: std::env::temp_dir(),
        experiment: String::new(),
        input_hash: String::new(),
        echo: false,
        checkpoint_every: None,
    };
    let mut e = build_engine(run, &target).map_err(|e| e.message)?;
    e.set_control(CellControl::hold())
        .map_err(|e| e.to_string())?;
    e.run(WARM_UP_STEPS).map_err(|e| e.to_string())?;
    let start = Instant::now();
    e.run(CALIBRATION_STEPS).map_err(|e| e.to_string())?;
    let wall_s = start.elapsed().as_secs_f64().max(1e-9);
    Ok(Some(
        e.n_particles() as f64 * CALIBRATION_STEPS as f64 / wall_s,
    ))
}

/// The plan line's wall-time phrase for a run's estimate:
/// `, ~4.2e1 s wall (+ ≤ 1.3e3 s) at 2.1e6 particle-steps/s over 300 steps`. A run from a
/// save is timed on its producer's sample (of `plan`). Runs with the same sample share one
/// calibration (`cache`, by the sample's and material's spec).
pub fn wall_time_text(
    plan: &[PlannedRun],
    run: &Run,
    estimate: &Estimate,
    cache: &mut HashMap<String, Result<Option<f64>, String>>,
) -> String {
    let run = producer(plan, run).unwrap_or(run);
    let key = format!("{:?}{:?}", run.sample, run.material);
    let rate = cache
        .entry(key)
        .or_insert_with(|| particle_steps_per_s(run))
        .clone();
    match rate {
        Ok(Some(rate)) => describe(estimate, rate),
        Ok(None) => ", wall time unknown (the sample is a save of another run)".into(),
        Err(e) => format!(", wall time unknown (calibration failed: {e})"),
    }
}

/// The run of `plan` whose save `run` starts from, followed to one with a sample of its own.
fn producer<'a>(plan: &'a [PlannedRun], run: &'a Run) -> Option<&'a Run> {
    let mut at = run;
    for _ in 0..plan.len() {
        let Some(dep) = at.depends_on.as_ref() else {
            return Some(at);
        };
        let stem = experiment_stem(&dep.file);
        at = &plan
            .iter()
            .find(|p| p.experiment == stem && p.run.id == dep.run_id)?
            .run;
    }
    None
}

/// The phrase for a measured throughput.
fn describe(estimate: &Estimate, rate: f64) -> String {
    let mut s = format!(", ~{:.1e} s wall", estimate.known_particle_steps / rate);
    if !estimate.bounded_stages.is_empty() {
        s.push_str(&format!(
            " (+ ≤ {:.1e} s)",
            estimate.bounded_particle_steps / rate
        ));
    }
    s.push_str(&format!(
        " at {rate:.1e} particle-steps/s over {CALIBRATION_STEPS} steps"
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_of(src: &str) -> Run {
        let p = crate::program::compile(src, std::path::Path::new("t.jam")).unwrap();
        p.runs[0].clone()
    }

    #[test]
    fn calibration_measures_the_runs_own_sample_and_scales_the_estimate() {
        let run = run_of(
            "experiment \"e\"\nsample { particles = 200; psd = mono(1 mm); phi0 = 0.5 }\n\
             material { kn = 1e5 N/m }\npath { compress rate 1/s to phi = 0.6; relax; }\n",
        );
        let rate = particle_steps_per_s(&run).unwrap().unwrap();
        assert!(rate.is_finite() && rate > 1e3, "{rate}");
        let est = Estimate {
            known_particle_steps: 2.0 * rate,
            bounded_particle_steps: 10.0 * rate,
            bounded_stages: vec![1],
        };
        let text = describe(&est, rate);
        assert!(
            text.starts_with(", ~2.0e0 s wall (+ ≤ 1.0e1 s) at "),
            "{text}"
        );
        let mut cache = HashMap::new();
        let t = wall_time_text(&[], &run, &est, &mut cache);
        assert!(t.contains("s wall") && cache.len() == 1, "{t}");
    }
}
