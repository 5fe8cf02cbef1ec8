//! The engine a run starts from: a generated sample, a LAMMPS data file, or a producer's save
//! with this run's material.

use super::convert::{engine_err, engine_material, engine_params, engine_psd};
use super::{err, experiment_stem, save_path, RunError, RunTarget};
use crate::engine::sample::{self, Packing};
use crate::engine::Engine;
use crate::output::checkpoint_file::read_checkpoint;
use crate::program::{Run, SampleSpec};
use std::path::Path;

/// Builds the run's engine: a generated sample, a LAMMPS file, or a producer's save.
pub fn build_engine(run: &Run, target: &RunTarget) -> Result<Engine, RunError> {
    let m = &run.material;
    let packing: Packing = match &run.sample {
        SampleSpec::Generate {
            particles,
            psd,
            density_kg_per_m3,
            phi0,
            seed,
        } => sample::generate::generate(
            *particles as usize,
            &engine_psd(psd),
            *density_kg_per_m3,
            *phi0,
            *seed,
        )
        .map_err(|e| err(format!("sample: {e}")))?,
        SampleSpec::FromLammps { path } => sample::lammps::read_lammps_data(Path::new(path))
            .map_err(|e| err(format!("sample: {e}")))?,
        SampleSpec::FromSave { file, label } => return from_save(run, target, file, label),
    };
    let mut e = Engine::new(&packing, engine_material(m), engine_params(m)).map_err(engine_err)?;
    e.set_overlap_limit(m.max_overlap).map_err(engine_err)?;
    Ok(e)
}

/// The engine of save `label` of the producer `file` (the run this one depends on), with this
/// run's material and its strain origin at the start.
fn from_save(run: &Run, target: &RunTarget, file: &str, label: &str) -> Result<Engine, RunError> {
    let m = &run.material;
    let dep = run.depends_on.as_ref();
    let producer_run = dep.map(|d| d.run_id.as_str()).unwrap_or("base");
    let stem = experiment_stem(file);
    let dir = target.results_dir.join(&stem).join(producer_run);
    let path = save_path(&dir, label);
    let regenerate = format!(
        "run {file} again to regenerate it (jam run FILE reruns a producer whose save is missing \
         or corrupt, before its consumers)"
    );
    let bytes = read_checkpoint(&path, &regenerate)
        .map_err(|e| err(format!("sample from \"{file}\" save \"{label}\": {e}")))?;
    let mut e = Engine::restore(&bytes).map_err(|e| {
        err(format!(
            "sample from \"{file}\" save \"{label}\": {}: {e}; {regenerate}",
            path.display()
        ))
    })?;
    let material = engine_material(m);
    e.set_friction(material.friction).map_err(engine_err)?;
    e.set_stiffness(material.kn_n_per_m, material.ks_n_per_m)
        .map_err(engine_err)?;
    e.set_damping(engine_params(m).damping)
        .map_err(engine_err)?;
    e.reset_strain_origin();
    e.set_overlap_limit(m.max_overlap).map_err(engine_err)?;
    Ok(e)
}
