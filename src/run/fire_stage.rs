//! The `minimize` and `find phi_J` stages of a run: the engine's FIRE minimisation and
//! O'Hern et al.'s bisection, called with the stage's settings, and what they leave in the run
//! folder and its log.
//!
//! Owns: the translation of a [`FireSpec`] into engine options, the log line, and the
//! `phi_j.csv` table (one row per `find phi_J` stage). May not touch: the physics (the engine
//! does it) or the series (these stages take no simulated time and write no record).

use crate::engine::fire::{FireOptions, DEFAULT_ENERGY_FLOOR};
use crate::engine::phi_j::PhiJOptions;
use crate::engine::Engine;
use crate::program::{FireSpec, Stage, StageKind};
use std::io::Write;
use std::path::Path;

/// The header of `phi_j.csv`.
pub const PHI_J_HEADER: &str = "stage,phi_j,phi_unjammed,tol,p_target,p_dimless,p_pa,\
                                minimisations,fire_steps,unconverged";

/// What a stage leaves for the log: its line, and a warning if a minimisation was cut short.
pub struct FireOutcome {
    /// The log line.
    pub line: String,
    /// A warning for the run's report.
    pub warning: Option<String>,
}

/// Runs stage `number` (from 1) of kind `minimize` or `find phi_J` on `engine`; a `find phi_J`
/// appends its row to `dir/phi_j.csv`.
pub fn run_fire_stage(
    engine: &mut Engine,
    stage: &Stage,
    number: u32,
    dir: &Path,
) -> Result<FireOutcome, String> {
    let spec = stage
        .fire
        .ok_or_else(|| format!("stage {number} has no FIRE settings"))?;
    if stage.kind == StageKind::FindPhiJ {
        return find_phi_j(engine, &spec, number, dir);
    }
    let opts = FireOptions {
        ftol: spec.ftol,
        energy_floor: DEFAULT_ENERGY_FLOOR,
        max_steps: spec.max_steps,
    };
    let r = engine
        .minimize_fire(&opts, |_| ())
        .map_err(|e| e.to_string())?;
    let line = format!(
        "stage {number} (minimize) stopped on {} after {} FIRE steps at phi = {:.6}: E = {:.4e} J \
         (from {:.4e} J), max|F|/<|f_c|> = {:.3e}, p = {:.4e} Pa",
        r.stop.name(),
        r.steps,
        engine.solid_fraction(),
        r.e_end_j,
        r.e_start_j,
        r.force_ratio,
        r.p_pa
    );
    let warning = (!r.stop.converged()).then(|| {
        format!(
            "stage {number} (minimize) reached its cap of {} FIRE steps with max|F|/<|f_c|> = \
             {:.3e} above ftol = {:e}; raise 'max … steps' or loosen 'ftol'",
            spec.max_steps, r.force_ratio, spec.ftol
        )
    });
    Ok(FireOutcome { line, warning })
}

/// The `find phi_J` stage.
fn find_phi_j(
    engine: &mut Engine,
    spec: &FireSpec,
    number: u32,
    dir: &Path,
) -> Result<FireOutcome, String> {
    let defaults = PhiJOptions::default();
    let opts = PhiJOptions {
        p_target: spec.p_target.unwrap_or(defaults.p_target),
        tol: spec.phi_tol.unwrap_or(defaults.tol),
        ftol: spec.ftol,
        max_fire_steps: spec.max_steps,
    };
    let r = engine.find_phi_j(&opts).map_err(|e| e.to_string())?;
    let row = format!(
        "{number},{},{},{:e},{:e},{:e},{:e},{},{},{}",
        r.phi_j,
        r.phi_unjammed,
        opts.tol,
        opts.p_target,
        r.p_dimless,
        r.p_pa,
        r.minimisations,
        r.fire_steps,
        r.unconverged
    );
    append_row(&dir.join("phi_j.csv"), &row)?;
    let line = format!(
        "stage {number} (find_phi_j): phi_J = {:.7} (unjammed at {:.7}, tol {:e}), p d/kn = \
         {:.3e} (target {:e}), {} minimisations, {} FIRE steps",
        r.phi_j,
        r.phi_unjammed,
        opts.tol,
        r.p_dimless,
        opts.p_target,
        r.minimisations,
        r.fire_steps
    );
    let warning = (r.unconverged > 0).then(|| {
        format!(
            "stage {number} (find_phi_j): {} of {} minimisations reached the cap of {} FIRE \
             steps and were classified by their pressure at the cap; raise 'max … steps' for a \
             sharper phi_J",
            r.unconverged, r.minimisations, opts.max_fire_steps
        )
    });
    Ok(FireOutcome { line, warning })
}

/// Appends `row` to the CSV at `path`, writing the header first when the file is new.
fn append_row(path: &Path, row: &str) -> Result<(), String> {
    let new = !path.exists();
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let text = if new {
        format!("{PHI_J_HEADER}\n{row}\n")
    } else {
        format!("{row}\n")
    };
    f.write_all(text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}
