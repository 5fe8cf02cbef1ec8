//! Cost estimate of a planned run for `jam run --dry-run`: particle-steps N × steps, stage by
//! stage, from the stage's rate, its target and the time step the engine will choose.
//!
//! A stage that ends on a strain, solid-fraction, cycle or step target has a known length. A
//! stage that ends on a state (`until unjammed`, `until p > 2 MPa`, a relaxation until the
//! energy ratio is small) cannot be predicted: it is counted separately, at its bound, as an
//! upper limit. The time step is `f sqrt(m_min / k_n)` with m_min the mass of the smallest
//! sphere the size distribution allows (after density scaling), as the engine computes it.
//!
//! Owns: the estimate. May not touch: the plan (it only reads it) or the engine.

use crate::program::{
    AxisControl, MaxBound, Psd, Run, SampleSpec, Stage, StageKind, StopAtom, Timestep,
};

/// The estimated cost of one run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Estimate {
    /// Particle-steps of the stages with a known length.
    pub known_particle_steps: f64,
    /// Particle-steps of the stages that end on a state, counted at their bound.
    pub bounded_particle_steps: f64,
    /// Indices of those stages.
    pub bounded_stages: Vec<usize>,
}

impl Estimate {
    /// One phrase for the plan, stages counted from 1: `~2.1e8 particle-steps (+ ≤ 3.0e9 in stages 2, 3 that end on
    /// a state)`.
    pub fn describe(&self) -> String {
        let mut s = format!("~{:.1e} particle-steps", self.known_particle_steps);
        if !self.bounded_stages.is_empty() {
            let list: Vec<String> = self
                .bounded_stages
                .iter()
                .map(|i| (i + 1).to_string())
                .collect();
            s.push_str(&format!(
                " (+ ≤ {:.1e} in stage{} {} that end{} on a state)",
                self.bounded_particle_steps,
                if list.len() > 1 { "s" } else { "" },
                list.join(", "),
                if list.len() > 1 { "" } else { "s" },
            ));
        }
        s
    }
}

/// What the estimate needs to know of the sample: N, the smallest diameter, the grain density
/// and the initial solid fraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleSize {
    /// Number of spheres N.
    pub particles: f64,
    /// Smallest diameter the distribution allows (m).
    pub d_min_m: f64,
    /// Mean sphere volume (m³).
    pub mean_volume_m3: f64,
    /// Grain density before scaling (kg/m³).
    pub density_kg_per_m3: f64,
    /// Initial solid fraction φ0.
    pub phi0: f64,
}

/// The size of a generated sample; `None` for a sample read from a file or a save (the
/// caller then uses its producer's).
pub fn sample_size(run: &Run) -> Option<SampleSize> {
    let SampleSpec::Generate {
        particles,
        psd,
        density_kg_per_m3,
        phi0,
        ..
    } = &run.sample
    else {
        return None;
    };
    let (d_min_m, mean_d3) = diameters(psd);
    Some(SampleSize {
        particles: *particles as f64,
        d_min_m,
        mean_volume_m3: std::f64::consts::PI / 6.0 * mean_d3,
        density_kg_per_m3: *density_kg_per_m3,
        phi0: *phi0,
    })
}

/// The smallest diameter and the number-mean of d³ of a size distribution (for a log-normal,
/// the smallest diameter is taken at three standard deviations below the median; for a sieve
/// table, the finest sieve with mass passing, and d³ is averaged over the table's bins by
/// mass, converted to number).
fn diameters(psd: &Psd) -> (f64, f64) {
    match psd {
        Psd::Mono { d_m } => (*d_m, d_m.powi(3)),
        Psd::Uniform { dmin_m, dmax_m } => {
            // ⟨d³⟩ of a uniform distribution: (b⁴ − a⁴) / (4 (b − a)).
            let (a, b) = (*dmin_m, *dmax_m);
            let m3 = if b > a {
                (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
            } else {
                a.powi(3)
            };
            (a, m3)
        }
        Psd::Bidisperse {
            d_small_m,
            d_large_m,
            number_fraction_small: f,
        } => (
            d_small_m.min(*d_large_m),
            f * d_small_m.powi(3) + (1.0 - f) * d_large_m.powi(3),
        ),
        Psd::Lognormal { median_m, sigma } => (
            median_m * (-3.0 * sigma).exp(),
            // ⟨d³⟩ = median³ exp(9σ²/2).
            median_m.powi(3) * (4.5 * sigma * sigma).exp(),
        ),
        Psd::Table { rows, .. } => {
            let d_min = rows
                .windows(2)
                .find(|w| w[1].percent_passing > w[0].percent_passing)
                .map_or(rows.first().map_or(0.0, |r| r.diameter_m), |w| {
                    w[0].diameter_m
                });
            // Mass fraction m_k in bin k, number n_k ∝ m_k / d_k³ at the bin's mean diameter;
            // ⟨d³⟩ = Σ n_k d_k³ / Σ n_k = 1 / Σ (m_k / d_k³).
            let mut inverse = 0.0;
            for w in rows.windows(2) {
                let mass = (w[1].percent_passing - w[0].percent_passing) / 100.0;
                let d = 0.5 * (w[0].diameter_m + w[1].diameter_m);
                if mass > 0.0 && d > 0.0 {
                    inverse += mass / d.powi(3);
                }
            }
            let m3 = if inverse > 0.0 {
                1.0 / inverse
            } else {
                d_min.powi(3)
            };
            (d_min, m3)
        }
    }
}

/// The estimate of every run of a plan, in its order; a run that starts from a save takes its
/// producer's sample size; `None` where the size is unknown (a sample read from a LAMMPS file).
pub fn plan_estimates(plan: &[super::PlannedRun]) -> Vec<Option<Estimate>> {
    let mut sizes: Vec<Option<SampleSize>> = Vec::with_capacity(plan.len());
    for r in plan {
        let size = sample_size(&r.run).or_else(|| {
            let dep = r.run.depends_on.as_ref()?;
            let stem = crate::run::experiment_stem(&dep.file);
            plan.iter()
                .zip(&sizes)
                .find(|(p, _)| p.experiment == stem && p.run.id == dep.run_id)
                .and_then(|(_, s)| *s)
        });
        sizes.push(size);
    }
    plan.iter()
        .zip(sizes)
        .map(|(r, s)| s.map(|s| estimate(&r.run, &s)))
        .collect()
}

/// Estimates the cost of `run`, whose sample has `size` (its own, or its producer's).
pub fn estimate(run: &Run, size: &SampleSize) -> Estimate {
    let m = &run.material;
    let m_min_kg =
        m.density_scale * size.density_kg_per_m3 * std::f64::consts::PI * size.d_min_m.powi(3)
            / 6.0;
    let dt_s = match m.timestep {
        Timestep::Auto { fraction } => fraction * (m_min_kg / m.kn_n_per_m).sqrt(),
        Timestep::Fixed { seconds } => seconds,
    };
    // The cell edge, for converting a boundary velocity into a strain rate.
    let edge_m = (size.particles * size.mean_volume_m3 / size.phi0).cbrt();
    let mut out = Estimate::default();
    for (i, stage) in run.stages.iter().enumerate() {
        let Some((steps, known)) = stage_steps(stage, dt_s, edge_m) else {
            continue;
        };
        let cost = steps * size.particles;
        if known {
            out.known_particle_steps += cost;
        } else {
            out.bounded_particle_steps += cost;
            out.bounded_stages.push(i);
        }
    }
    out
}

/// Steps of one stage, and whether that number is known (a target) or a bound; `None` for an
/// instant (`set`, `save`, `quench`).
fn stage_steps(stage: &Stage, dt_s: f64, edge_m: f64) -> Option<(f64, bool)> {
    let bound = stage.max_bound.as_ref()?;
    let known = has_target(stage);
    // The compiler sets a bound of three times the target's strain or cycles when the stage
    // has a target: the stage itself then needs a third of it.
    let amount = if known {
        bound.value / 3.0
    } else {
        bound.value
    };
    let axial_rate = |c: &AxisControl| match *c {
        AxisControl::StrainRate { rate_per_s } => rate_per_s.abs(),
        AxisControl::Velocity { velocity_m_per_s } => velocity_m_per_s.abs() / edge_m,
        AxisControl::StressServo { max_rate_per_s, .. }
        | AxisControl::HoldMeanStress { max_rate_per_s } => max_rate_per_s.abs(),
        _ => 0.0,
    };
    if let Some(n) = steps_named(stage) {
        // A named step count ends the stage at the latest there.
        if known || bound.quantity == "steps_stage" {
            return Some((capped(bound, n.min(bound.value)), known));
        }
    }
    let time_s = match (stage.kind, bound.quantity.as_str()) {
        (_, "steps_stage") => return Some((capped(bound, bound.value), known)),
        (_, "time_stage") => amount,
        (StageKind::Compress | StageKind::Decompress | StageKind::Consolidate, "eps_v_stage") => {
            let rate: f64 = stage.control.axes.iter().map(axial_rate).sum();
            amount / rate
        }
        (StageKind::Triaxial, "eps_a_stage") => amount / axial_rate(&stage.control.axes[2]),
        (StageKind::Shear, "gamma_stage") => amount / stage.control.shear_xz_rate_per_s.abs(),
        (StageKind::Cyclic, "cycle") => match stage.control.axes[2] {
            AxisControl::CyclicDeviator {
                omega_rad_per_s, ..
            } => amount * std::f64::consts::TAU / omega_rad_per_s,
            _ => return None,
        },
        _ => return None,
    };
    if !time_s.is_finite() {
        return Some((bound.max_steps as f64, false));
    }
    Some((capped(bound, (time_s / dt_s).ceil()), known))
}

/// The smallest step count a stop condition names (`until steps = 2000`, `or steps = 50000`).
fn steps_named(stage: &Stage) -> Option<f64> {
    stage
        .stop
        .as_ref()?
        .any
        .iter()
        .filter_map(|a| match a {
            StopAtom::Reach { quantity, value }
            | StopAtom::Compare {
                quantity, value, ..
            } if quantity == "steps_stage" => Some(*value),
            _ => None,
        })
        .reduce(f64::min)
}

fn capped(bound: &MaxBound, steps: f64) -> f64 {
    steps.min(bound.max_steps as f64)
}

/// Whether the stage ends on a target of its own coordinate (φ, a strain, a cycle count or a
/// step count) rather than on a state.
fn has_target(stage: &Stage) -> bool {
    let targets = |q: &str| {
        matches!(
            q,
            "phi" | "eps_v_stage" | "eps_a_stage" | "gamma_stage" | "cycle" | "steps_stage"
        ) || q.starts_with("eps_")
            || q == "time_stage"
    };
    match &stage.stop {
        None => stage.max_bound.is_some(),
        Some(cond) => {
            !cond.any.is_empty()
                && cond.any.iter().all(|a| match a {
                    StopAtom::Reach { quantity, .. } | StopAtom::Compare { quantity, .. } => {
                        targets(quantity)
                    }
                    _ => false,
                })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::compile;

    fn run_of(src: &str) -> Run {
        let p = compile(src, std::path::Path::new("t.jam")).unwrap_or_else(|d| panic!("{d:?}"));
        p.runs[0].clone()
    }

    const SAMPLE: &str = "experiment \"estimate\"\nsample { particles = 1000; psd = mono(1 mm); density = 2650 kg/m^3; \
                          phi0 = 0.5; seed = 1 }\n\
                          material { kn = 1e5 N/m; timestep = auto 0.2 }\n";

    /// Isotropic compression from φ 0.5 to 0.6 at 1/s per axis needs a volumetric log strain
    /// ln(0.6/0.5) at 3/s, i.e. t = ln 1.2 / 3 s; Δt = 0.2 sqrt(m/kn), m = ρ π d³/6.
    #[test]
    fn compression_to_a_target_is_counted_from_its_log_strain() {
        let run = run_of(&format!(
            "{SAMPLE}path {{ compress rate 1/s to phi = 0.6; }}"
        ));
        let size = sample_size(&run).unwrap();
        let e = estimate(&run, &size);
        let m = 2650.0 * std::f64::consts::PI * 1e-9 / 6.0;
        let dt = 0.2 * (m / 1e5_f64).sqrt();
        let steps = ((1.2_f64).ln() / 3.0 / dt).ceil();
        assert!(e.bounded_stages.is_empty());
        assert!(
            (e.known_particle_steps - 1000.0 * steps).abs() <= 1000.0 * 1.0,
            "{} vs {}",
            e.known_particle_steps,
            1000.0 * steps
        );
    }

    /// A decompression until unjammed has no predictable length: it is reported at its bound.
    #[test]
    fn a_state_stop_is_counted_at_its_bound_separately() {
        let run = run_of(&format!(
            "{SAMPLE}path {{ compress rate 1/s to phi = 0.6; relax; \
             decompress rate 0.1/s until unjammed; }}"
        ));
        let e = estimate(&run, &sample_size(&run).unwrap());
        assert_eq!(e.bounded_stages, vec![1, 2]);
        assert!(e.bounded_particle_steps > e.known_particle_steps);
        assert!(e.describe().contains("stages 2, 3"), "{}", e.describe());
    }

    /// `relax until steps = 2000` is 2000 steps; `or steps = 5000` caps a state stop at 5000.
    #[test]
    fn named_step_counts_bound_a_relaxation() {
        let run = run_of(&format!(
            "{SAMPLE}path {{ relax until steps = 2000; \
             relax until energy_ratio < 1e-6 or steps = 5000; }}"
        ));
        let e = estimate(&run, &sample_size(&run).unwrap());
        assert_eq!(e.known_particle_steps, 1000.0 * 2000.0);
        assert_eq!(e.bounded_particle_steps, 1000.0 * 5000.0);
        assert_eq!(e.bounded_stages, vec![1]);
    }

    /// ⟨d³⟩ of a bidisperse mixture is the number-weighted mean of the two cubes.
    #[test]
    fn mean_volume_of_a_bidisperse_mixture() {
        let (dmin, m3) = diameters(&Psd::Bidisperse {
            d_small_m: 1.0,
            d_large_m: 2.0,
            number_fraction_small: 0.5,
        });
        assert_eq!(dmin, 1.0);
        assert_eq!(m3, 4.5);
    }

    /// A cyclic stage of 3 cycles at ω lasts 3 · 2π/ω.
    #[test]
    fn cyclic_stage_of_three_cycles() {
        let run = run_of(&format!(
            "{SAMPLE}path {{ compress rate 1/s to phi = 0.6; \
             cyclic q = 10 kPa omega = 10pi until cycle = 3; }}"
        ));
        let size = sample_size(&run).unwrap();
        let e = estimate(&run, &size);
        let m = 2650.0 * std::f64::consts::PI * 1e-9 / 6.0;
        let dt = 0.2 * (m / 1e5_f64).sqrt();
        let compress = ((1.2_f64).ln() / 3.0 / dt).ceil();
        let cyclic = (3.0 * 2.0 * std::f64::consts::PI / (10.0 * std::f64::consts::PI) / dt).ceil();
        let want = 1000.0 * (compress + cyclic);
        assert!(
            (e.known_particle_steps - want).abs() <= 2000.0,
            "{} vs {want}",
            e.known_particle_steps
        );
    }
}
