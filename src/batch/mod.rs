//! The batch runner: `.jam` files → their run matrix → runs in dependency order, in parallel,
//! each into its own folder, with a summary per experiment.
//!
//! Owns: planning (which runs, in which order, which are already done), scheduling, parallel
//! execution, failure isolation and reporting. May not touch: driving a run (that is
//! [`crate::run`]), physics or file formats ([`crate::output`] writes the files).

pub mod calibrate;
pub mod collect;
pub mod estimate;
pub mod export;
pub mod lock;
pub mod memory;
pub mod plan_file;
pub mod progress;
pub mod running;
pub mod slurm;
pub mod status;

use crate::output::diagram::Diagram;
use crate::output::layout::RunFolder;
use crate::output::summary::{RunTransitions, Summary};
use crate::output::{Provenance, JAM_COMMIT, JAM_VERSION};
use crate::program::{self, compile_file_with_overrides, Overrides, Program, Run};
use crate::run::progress::{NoProgress, Progress};
use crate::run::{execute, experiment_stem, RunHooks, RunTarget};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Options of `jam run`.
#[derive(Clone, Debug)]
pub struct BatchOptions {
    /// Results folder.
    pub results_dir: PathBuf,
    /// Command-line overrides (`--set`, `--sweep`).
    pub overrides: Overrides,
    /// Rerun runs whose results are up to date.
    pub force: bool,
    /// Runs executed at once (`--jobs`); 0 = the number of cores.
    pub jobs: usize,
    /// Progress lines on stderr.
    pub echo: bool,
    /// Wait for another `jam run` writing one of the same run folders instead of failing.
    pub wait: bool,
    /// Wall time between two progress checkpoints of a run, from which a killed run resumes
    /// (`--checkpoint-every`, [`crate::run::progress_checkpoint::DEFAULT_CHECKPOINT_INTERVAL`] by
    /// default); `None`: none.
    pub checkpoint_every: Option<std::time::Duration>,
}

impl BatchOptions {
    /// The options of a plain `jam run --jobs 1 --out results_dir` without progress lines or
    /// progress checkpoints: no overrides, no `--force`, no `--wait`.
    pub fn new(results_dir: impl Into<PathBuf>) -> BatchOptions {
        BatchOptions {
            results_dir: results_dir.into(),
            overrides: Overrides::default(),
            force: false,
            jobs: 1,
            echo: false,
            wait: false,
            checkpoint_every: None,
        }
    }
}

/// One run of the plan.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// The experiment (file stem).
    pub experiment: String,
    /// The program the run belongs to.
    pub program: std::sync::Arc<Program>,
    /// The run.
    pub run: Run,
    /// Hash of the resolved run and jam version: equal hashes mean equal results.
    pub input_hash: String,
    /// Dependency level: 0 for runs that start from a generated or read sample.
    pub level: usize,
}

/// The outcome of one planned run.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// Ran now.
    Done(Box<crate::run::RunReport>),
    /// Up to date from an earlier `jam run`.
    Cached,
    /// Failed, with the message.
    Failed(String),
    /// Stopped by the stop flag (Ctrl-C) before it finished, or not started because of it:
    /// no `run.toml`, so the next `jam run` runs it.
    Interrupted(String),
}

impl Outcome {
    /// One word for the display: `done`, `up to date`, `FAILED: …`, `interrupted`.
    pub fn describe(&self) -> String {
        match self {
            Outcome::Done(_) => "done".into(),
            Outcome::Cached => "up to date (not run again)".into(),
            Outcome::Failed(m) => format!("FAILED: {m}"),
            Outcome::Interrupted(m) => format!("interrupted: {m}"),
        }
    }
}

/// A problem before anything runs (a file that does not compile).
#[derive(Clone, Debug)]
pub struct PlanError {
    /// The rendered diagnostics.
    pub message: String,
}

/// Hash of a run's own resolved input: the serialised run (a size table's rows included), the
/// checksum of a LAMMPS data file it reads, the jam version and the commit it was built from.
/// Where a stage was written in its file (its span, kept for messages) is left out, so that
/// editing a comment or the layout of a `.jam` file does not make its runs rerun. [`plan`]
/// chains it with the hash of the producer a run starts from.
pub fn input_hash(run: &Run) -> String {
    input_hash_built(run, JAM_VERSION, JAM_COMMIT)
}

/// [`input_hash`] for a build of `version` from `commit`.
fn input_hash_built(run: &Run, version: &str, commit: &str) -> String {
    let mut resolved = run.clone();
    for stage in &mut resolved.stages {
        stage.span = program::SourceSpan {
            start: 0,
            end: 0,
            line: 0,
            column: 0,
        };
    }
    let text = serde_json::to_string(&resolved).unwrap_or_default();
    let read = match &run.sample {
        program::SampleSpec::FromLammps { path } => {
            match crate::output::checksum::file_digest(Path::new(path)) {
                Ok((bytes, digest)) => format!("lammps {bytes} {digest}"),
                Err(e) => format!("lammps unreadable: {e}"),
            }
        }
        _ => String::new(),
    };
    crate::output::checksum::digest_hex(format!("{version}\n{commit}\n{read}\n{text}").as_bytes())
}

/// A consumer's hash: its own and its producer's, so that any change upstream reruns it.
fn chained_hash(own: &str, producer: &str) -> String {
    crate::output::checksum::digest_hex(format!("{own}\nproducer {producer}").as_bytes())
}

/// Compiles the files (and the experiments their samples come from) into a plan: every run
/// once, producers before their consumers.
pub fn plan(files: &[PathBuf], overrides: &Overrides) -> Result<Vec<PlannedRun>, PlanError> {
    let mut planned: BTreeMap<(String, String), PlannedRun> = BTreeMap::new();
    let mut order: Vec<(String, String)> = Vec::new();
    let mut queue: Vec<(PathBuf, bool)> = files.iter().map(|f| (f.clone(), true)).collect();
    let mut seen_files: Vec<PathBuf> = Vec::new();
    // The file each planned run comes from: two runs may not share a folder.
    let mut origin: BTreeMap<(String, String), String> = BTreeMap::new();
    while let Some((file, user_given)) = queue.pop() {
        let canonical = file.canonicalize().unwrap_or_else(|_| file.clone());
        if seen_files.contains(&canonical) {
            continue;
        }
        seen_files.push(canonical);
        // Overrides apply to the files the user named; producers run as written so that the
        // saves they share stay the same.
        let o = if user_given {
            overrides.clone()
        } else {
            Overrides::default()
        };
        let program = compile_file_with_overrides(&file, &o).map_err(|ds| PlanError {
            message: ds.iter().map(|d| d.render()).collect::<String>(),
        })?;
        let experiment = experiment_stem(&file.to_string_lossy());
        let program = std::sync::Arc::new(program);
        for run in &program.runs {
            if let Some(dep) = &run.depends_on {
                queue.push((PathBuf::from(&dep.file), false));
            }
            let key = (experiment.clone(), run.id.clone());
            let here = file.display().to_string();
            if let Some(first) = origin.insert(key.clone(), here.clone()) {
                return Err(PlanError {
                    message: format!(
                        "error: {first} and {here} both make run {} of experiment {}: they \
                         would write the same folder <out>/{}/{}; rename one of the files (the \
                         experiment's folder is the file's stem) or give the runs distinct \
                         sweep values\n",
                        key.1, key.0, key.0, key.1
                    ),
                });
            }
            order.push(key.clone());
            planned.insert(
                key,
                PlannedRun {
                    experiment: experiment.clone(),
                    program: program.clone(),
                    run: run.clone(),
                    input_hash: input_hash(run),
                    level: 0,
                },
            );
        }
    }
    // Levels: a consumer sits one above its producer.
    for _ in 0..16 {
        let mut changed = false;
        for key in &order {
            let dep = planned[key].run.depends_on.clone();
            if let Some(dep) = dep {
                let pkey = (experiment_stem(&dep.file), dep.run_id.clone());
                let Some(p) = planned.get(&pkey) else {
                    return Err(PlanError {
                        message: format!(
                            "run {} of {} starts from run {} of {}, which is not in the plan",
                            key.1, key.0, dep.run_id, dep.file
                        ),
                    });
                };
                let want = p.level + 1;
                if planned[key].level < want {
                    if let Some(r) = planned.get_mut(key) {
                        r.level = want;
                    }
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let mut runs: Vec<PlannedRun> = order.iter().map(|k| planned[k].clone()).collect();
    runs.sort_by_key(|r| r.level);
    // A consumer's key covers its producer's, transitively (producers come first).
    let mut hashes: BTreeMap<(String, String), String> = BTreeMap::new();
    for r in &mut runs {
        if let Some(dep) = &r.run.depends_on {
            let pkey = (experiment_stem(&dep.file), dep.run_id.clone());
            if let Some(ph) = hashes.get(&pkey) {
                r.input_hash = chained_hash(&r.input_hash, ph);
            }
        }
        hashes.insert(
            (r.experiment.clone(), r.run.id.clone()),
            r.input_hash.clone(),
        );
    }
    Ok(runs)
}

/// Whether a run's folder already holds a completed run of the same input whose files are
/// all as its `run.toml` lists them.
pub fn is_up_to_date(results_dir: &Path, r: &PlannedRun) -> bool {
    status::verdict(results_dir, r) == status::Verdict::UpToDate
}

/// Runs the plan level by level, the runs of a level in parallel; a failed run does not stop
/// the others (its consumers are skipped). No progress display, no stop flag.
pub fn execute_plan(plan: &[PlannedRun], opts: &BatchOptions) -> Vec<(PlannedRun, Outcome)> {
    execute_plan_with(plan, opts, &NoProgress, &AtomicBool::new(false))
}

/// [`execute_plan`] reporting to `progress` and listening to `stop`: once `stop` is set, the
/// runs in flight stop within [`RunHooks`]'s check interval and the runs not started
/// are not started; all of them come back as [`Outcome::Interrupted`].
pub fn execute_plan_with(
    plan: &[PlannedRun],
    opts: &BatchOptions,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Vec<(PlannedRun, Outcome)> {
    execute_plan_with_threads(plan, opts, 0, progress, stop)
}

/// Threads of one run's engine (`jam run --threads N`): `requested` when > 0, else
/// `RAYON_NUM_THREADS` when set, else the cores that the runs in flight leave free,
/// `max(1, cores / in_flight)`.
pub fn run_threads(requested: usize, in_flight: usize) -> usize {
    if requested > 0 {
        return requested;
    }
    if let Some(n) = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
    {
        return n;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (cores / in_flight.max(1)).max(1)
}

/// [`execute_plan_with`] with `threads` threads per run (0: [`run_threads`]'s default). Each
/// run's engine gets its own pool of that many threads; results do not depend on it.
pub fn execute_plan_with_threads(
    plan: &[PlannedRun],
    opts: &BatchOptions,
    threads: usize,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Vec<(PlannedRun, Outcome)> {
    progress.batch_started(plan.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()
        .ok();
    let max_level = plan.iter().map(|r| r.level).max().unwrap_or(0);
    let sizes = memory::plan_particles(plan);
    let mut results: Vec<(PlannedRun, Outcome)> = Vec::new();
    for level in 0..=max_level {
        let this: Vec<&PlannedRun> = plan.iter().filter(|r| r.level == level).collect();
        let failed_producers: Vec<(String, String)> = results
            .iter()
            .filter(|(_, o)| matches!(o, Outcome::Failed(_)))
            .map(|(r, _)| (r.experiment.clone(), r.run.id.clone()))
            .collect();
        let jobs = pool.as_ref().map_or(1, |p| p.current_num_threads());
        let per_run = run_threads(threads, jobs.min(this.len()));
        let work = || -> Vec<(PlannedRun, Outcome)> {
            this.par_iter()
                .map(|r| {
                    let key = format!("{}/{}", r.experiment, r.run.id);
                    let n = plan.iter().zip(&sizes).find(|(p, _)| std::ptr::eq(*p, *r));
                    let n = n.and_then(|(_, n)| *n);
                    let go = || one_run(r, n, opts, &failed_producers, progress, stop, &key);
                    // The run's own pool, entered from a plain thread: a worker of the batch
                    // pool that called `install` itself would take further runs while it waits,
                    // and more runs than `--jobs` would be in flight.
                    let outcome = std::thread::scope(|sc| {
                        sc.spawn(|| {
                            match rayon::ThreadPoolBuilder::new().num_threads(per_run).build() {
                                Ok(p) => p.install(go),
                                Err(_) => go(),
                            }
                        })
                        .join()
                    })
                    .unwrap_or_else(|e| std::panic::resume_unwind(e));
                    progress.run_finished(&key, &outcome.describe());
                    ((*r).clone(), outcome)
                })
                .collect()
        };
        let mut out = match &pool {
            Some(p) => p.install(work),
            None => work(),
        };
        results.append(&mut out);
    }
    results
}

/// One run of the plan: skipped (failed producer, stop flag), cached, or executed.
#[allow(clippy::too_many_arguments)]
fn one_run(
    r: &PlannedRun,
    particles: Option<f64>,
    opts: &BatchOptions,
    failed_producers: &[(String, String)],
    progress: &dyn Progress,
    stop: &AtomicBool,
    key: &str,
) -> Outcome {
    if let Some(dep) = &r.run.depends_on {
        let pkey = (experiment_stem(&dep.file), dep.run_id.clone());
        if failed_producers.contains(&pkey) {
            return Outcome::Failed(format!(
                "its sample comes from run {} of {}, which failed",
                pkey.1, pkey.0
            ));
        }
    }
    // One writer per run folder, from the cache check to the manifest.
    let folder = match RunFolder::create(&opts.results_dir, &r.experiment, &r.run.id) {
        Ok(f) => f,
        Err(e) => return Outcome::Failed(e.to_string()),
    };
    let _lock = match lock::RunLock::acquire(&folder.dir, opts.wait) {
        Ok(l) => l,
        Err(e) => return Outcome::Failed(e),
    };
    if !opts.force && is_up_to_date(&opts.results_dir, r) {
        if opts.echo {
            eprintln!(
                "[{}] {}/{} is up to date (same input and jam version): not run \
                 again; --force reruns it",
                r.run.id, r.experiment, r.run.id
            );
        }
        return Outcome::Cached;
    }
    if stop.load(Ordering::Relaxed) {
        return Outcome::Interrupted("not started".into());
    }
    progress.run_started(key);
    let target = RunTarget {
        results_dir: opts.results_dir.clone(),
        experiment: r.experiment.clone(),
        input_hash: r.input_hash.clone(),
        echo: opts.echo,
        checkpoint_every: opts.checkpoint_every,
    };
    if let Some(Err(e)) = particles.map(|n| memory::check_fits(n, memory::available_bytes())) {
        return Outcome::Failed(e);
    }
    let hooks = RunHooks {
        progress,
        stop,
        key,
    };
    match execute(&r.program, &r.run, &target, hooks) {
        Ok(rep) => Outcome::Done(Box::new(rep)),
        Err(e) if e.interrupted => Outcome::Interrupted(e.message),
        Err(e) => Outcome::Failed(e.message),
    }
}

/// Reads the transitions of every completed run of an experiment and writes its summary, and,
/// when the experiment is swept, its jamming diagram table (`diagram.{parquet,csv}`); returns
/// the rendered summary (the given detector columns, all when `None`).
pub fn summarise(
    results_dir: &Path,
    experiment: &str,
    columns: Option<&[&str]>,
) -> Result<String, String> {
    let dir = results_dir.join(experiment);
    let runs: Vec<RunTransitions> =
        crate::output::summary::collect_runs(&dir).map_err(|e| e.to_string())?;
    let summary = Summary::from_runs(&runs);
    let provenance = Provenance::new("", experiment);
    summary
        .write(&dir, &provenance)
        .map_err(|e| e.to_string())?;
    if let Some(diagram) = Diagram::from_runs(&runs) {
        diagram
            .write(&dir, &provenance)
            .map_err(|e| e.to_string())?;
    }
    Ok(summary.render(columns))
}

/// `jam diagram`: rebuilds the jamming diagram of the experiment in `experiment_dir` from its
/// finished runs, writes `diagram.{parquet,csv}` (every key, stage and detector) and draws
/// `diagram.{png,svg}` beside them (or into `figures_dir`) against `x_key` (the first swept key
/// when `None`), as `view` chooses; returns the diagram (with `x_key` first) and the figure
/// files.
pub fn diagram(
    experiment_dir: &Path,
    figures_dir: Option<&Path>,
    x_key: Option<&str>,
    view: &crate::figures::diagram::DiagramView<'_>,
) -> Result<(Diagram, Vec<PathBuf>), String> {
    let runs: Vec<RunTransitions> =
        crate::output::summary::collect_runs(experiment_dir).map_err(|e| e.to_string())?;
    if runs.is_empty() {
        return Err(format!(
            "{} holds no finished run (no <run>/transitions.parquet): run the experiment first",
            experiment_dir.display()
        ));
    }
    let Some(diagram) = Diagram::from_runs(&runs) else {
        return Err(format!(
            "{} is not swept (its only run is `base`): a diagram needs a sweep, for example \
             `jam run FILE --sweep friction=[0,0.1,0.25] --sweep seed=1..4`",
            experiment_dir.display()
        ));
    };
    let experiment = experiment_dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    diagram
        .write(experiment_dir, &Provenance::new("", experiment))
        .map_err(|e| e.to_string())?;
    let diagram = match x_key {
        Some(k) => diagram
            .with_key_first(k)
            .map_err(|e| format!("{}: {e}", experiment_dir.display()))?,
        None => diagram,
    };
    if let Some(wanted) = view.detectors {
        diagram
            .check_detectors(wanted)
            .map_err(|e| format!("{}: {e}", experiment_dir.display()))?;
    }
    let mut files = Vec::new();
    if let Some(figure) = crate::figures::diagram::diagram_figure(&diagram, view) {
        let dir = figures_dir.unwrap_or(experiment_dir);
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        files = figure.write(dir).map_err(|e| e.to_string())?;
    }
    Ok((diagram, files))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_run(src: &str) -> Run {
        program::compile(src, Path::new("t.jam"))
            .unwrap_or_else(|d| panic!("{d:?}"))
            .runs
            .remove(0)
    }

    const FILE: &str = "experiment \"hash\"\n\
        sample { particles = 300; psd = mono(1 mm); density = 2650 kg/m^3; phi0 = 0.5; seed = 1 }\n\
        material { kn = 1e5 N/m; friction = 0.2 }\n\
        path { compress rate 1/s to phi = 0.6; relax until steps = 100; }\n";

    /// A comment or a blank line moves every stage's span but not what the run computes: the
    /// run is still up to date. A changed value is a changed input.
    #[test]
    fn the_input_hash_ignores_layout_and_sees_values() {
        let base = input_hash(&first_run(FILE));
        let commented = FILE.replace("path {", "# a new comment\n\npath {");
        let moved = first_run(&commented);
        assert_ne!(moved.stages[0].span, first_run(FILE).stages[0].span);
        assert_eq!(input_hash(&moved), base);
        let changed = FILE.replace("friction = 0.2", "friction = 0.25");
        assert_ne!(input_hash(&first_run(&changed)), base);
    }

    /// Another build (commit or version) is another input: its runs rerun.
    #[test]
    fn the_input_hash_covers_the_build() {
        let run = first_run(FILE);
        let a = input_hash_built(&run, "0.1.0", "abc123");
        assert_eq!(a, input_hash_built(&run, "0.1.0", "abc123"));
        assert_ne!(a, input_hash_built(&run, "0.1.0", "abc124"));
        assert_ne!(a, input_hash_built(&run, "0.1.0", "abc123-dirty"));
        assert_ne!(a, input_hash_built(&run, "0.1.1", "abc123"));
    }
}
