//! Command-line interface: argument parsing and exit codes; all work is done by the library.
//!
//! Owns: the `jam` subcommands and what they print. May not touch: compilation or simulation
//! logic (it calls [`crate::program`]).

mod cluster;
mod export;
mod summary;

use crate::program::{compile_file_with_overrides, Overrides};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// `jam`: jamming and unjamming of frictional particle packings.
#[derive(Parser, Debug)]
#[command(name = "jam", version, about)]
struct Cli {
    /// Print only errors and warnings: no progress, summaries or lists of written files.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Parse and compile .jam files; print a summary of each program (exit 0 iff all valid).
    Check {
        /// The .jam files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print the compiled programs as JSON instead of the summary.
        #[arg(long)]
        json: bool,
        /// Override a value: --set friction=0.1 (a sample/material key or a `let` variable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Add a sweep axis: --sweep seed=1..8 or --sweep friction=[0,0.25].
        #[arg(long = "sweep", value_name = "KEY=LIST")]
        sweep: Vec<String>,
    },
    /// Draw the figures of finished runs (PNG and SVG): a run folder, an experiment folder or
    /// a results folder.
    Figures {
        /// Run, experiment or results folders.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Write the figures here instead of `<run>/figures/`.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Draw p on a log axis in p_phi (records with p <= 0 left out, with a note).
        #[arg(long)]
        log_p: bool,
    },
    /// Run experiments: every run of each file's sweep, producers of saved samples first, in
    /// parallel; results in DIR/<experiment>/<run id>/.
    Run {
        /// The .jam files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Results folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Runs at once (default: the number of cores).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Threads of each run's engine (default: RAYON_NUM_THREADS, else the cores the
        /// runs in flight leave free). Results do not depend on it.
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Override a value: --set friction=0.1.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Add a sweep axis: --sweep seed=1..8.
        #[arg(long = "sweep", value_name = "KEY=LIST")]
        sweep: Vec<String>,
        /// Rerun runs whose results are up to date.
        #[arg(long)]
        force: bool,
        /// When another `jam run` is writing one of the run folders, wait for it instead of
        /// failing that run.
        #[arg(long)]
        wait: bool,
        /// Wall time between two progress checkpoints of each run (5min, 30s, 1h; 0 or off
        /// for none): a run killed and started again with the same command resumes from its
        /// last one, with the results of an uninterrupted run. Slurm tasks use the default.
        #[arg(long, value_name = "DURATION", default_value = "5min",
              value_parser = checkpoint_interval)]
        checkpoint_every: CheckpointInterval,
        /// Print the plan and exit (with --executor slurm: the sbatch scripts and command
        /// lines; nothing is submitted).
        #[arg(long)]
        dry_run: bool,
        /// Where the runs execute: here, or as Slurm job arrays (docs/cluster.md).
        #[arg(long, value_enum, default_value_t = Executor::Local)]
        executor: Executor,
        /// Slurm partition of the jobs (--executor slurm).
        #[arg(long)]
        partition: Option<String>,
        /// Time limit of each array task, in Slurm's syntax, e.g. 2:00:00 (--executor slurm).
        #[arg(long)]
        time: Option<String>,
        /// Runs one array task executes one after the other (--executor slurm).
        #[arg(long, default_value_t = 1)]
        runs_per_task: usize,
        /// A further sbatch option for every job, e.g. --sbatch-arg=--cpus-per-task=4
        /// (--executor slurm).
        #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
        sbatch_arg: Vec<String>,
        /// Execute only one array task of a submitted plan: PLAN_FILE:LEVEL:TASK (what the
        /// sbatch scripts run).
        #[arg(long, value_name = "PLAN:LEVEL:TASK")]
        only_task: Option<String>,
        /// Print every detector in the closing summary, not only the paper's Table 3 ones.
        #[arg(long)]
        wide: bool,
    },
    /// The jamming diagram of a swept experiment: each detector's transition against the swept
    /// keys, mean and spread over seeds, as diagram.{parquet,csv} and a PNG/SVG plot.
    Diagram {
        /// .jam files (their results under --out) or experiment folders.
        #[arg(required = true)]
        targets: Vec<PathBuf>,
        /// Results folder the .jam files' runs are in.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Write the plot here instead of beside diagram.csv.
        #[arg(long)]
        figures: Option<PathBuf>,
        #[command(flatten)]
        options: DiagramOptions,
    },
    /// Rebuild every experiment's summary from the finished run folders of a results folder
    /// (what the last job of a Slurm submission runs).
    Collect {
        /// The results folder.
        dir: PathBuf,
    },
    /// The paper's Table 3 from a results folder holding the group experiments (g1… to g5…):
    /// printed as Markdown and written to DIR/table3.md and DIR/table3.csv.
    Table {
        /// Results folder (or one group's experiment folder).
        dir: PathBuf,
    },
    /// List the runs under a results folder as done / running / failed / incomplete (and, for
    /// a Slurm campaign, the planned runs still missing); with .jam files, also which planned
    /// runs are missing and why a run would rerun (exit 0).
    Status {
        /// The results folder.
        dir: PathBuf,
        /// The .jam files whose plan to compare with the folder.
        files: Vec<PathBuf>,
        /// Override a value, as for `jam run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Add a sweep axis, as for `jam run`.
        #[arg(long = "sweep", value_name = "KEY=LIST")]
        sweep: Vec<String>,
    },
    /// Write a run's particles (its final state, or its dumps) or a saved state for other
    /// codes: extended XYZ (OVITO, ASE), LAMMPS data or dump, VTK (ParaView).
    Export {
        /// A run folder (results/<experiment>/<run id>) or a saved state (.ckpt).
        source: PathBuf,
        /// Which state: `last` (the run's final state), `all` (every dump) or a dump number N.
        #[arg(long, default_value = "last", value_name = "last|all|N")]
        record: String,
        /// xyz, lammps-data, lammps-dump or vtk.
        #[arg(long)]
        format: String,
        /// Where to write (default: the source's name with the format's extension, here).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print a shell completion script: e.g. `jam completions bash > ~/.local/share/bash-completion/completions/jam`.
    Completions {
        /// The shell: bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
}

/// What a command prints besides its errors.
#[derive(Clone, Copy, Debug, Default)]
struct Echo {
    /// `--quiet`: errors and warnings only.
    quiet: bool,
    /// `--wide`: every detector in `jam run`'s summary.
    wide: bool,
}

/// Where `jam run` executes the runs.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Executor {
    /// On this machine, in parallel.
    Local,
    /// As one Slurm job array per dependency level.
    Slurm,
}

/// Entry point of the `jam` binary.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let mut echo = Echo {
        quiet: cli.quiet,
        wide: false,
    };
    match cli.command {
        Command::Check {
            files,
            json,
            set,
            sweep,
        } => check(&files, json, &set, &sweep, echo),
        Command::Figures { paths, out, log_p } => {
            let options = crate::figures::RenderOptions { log_p };
            figures(&paths, out.as_deref(), &options, echo)
        }
        Command::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(shell, &mut Cli::command(), "jam", &mut std::io::stdout());
            ExitCode::SUCCESS
        }
        Command::Table { dir } => table(&dir),
        Command::Export {
            source,
            record,
            format,
            out,
        } => export::export(&source, &record, &format, out, echo.quiet),
        Command::Run {
            files,
            out,
            jobs,
            threads,
            set,
            sweep,
            force,
            wait,
            checkpoint_every,
            dry_run,
            executor,
            partition,
            time,
            runs_per_task,
            sbatch_arg,
            only_task,
            wide,
        } => {
            echo.wide = wide;
            let slurm_flags = partition.is_some()
                || time.is_some()
                || runs_per_task != 1
                || !sbatch_arg.is_empty();
            if executor == Executor::Local && only_task.is_none() {
                if slurm_flags {
                    eprintln!(
                        "error: --partition, --time, --runs-per-task and --sbatch-arg need \
                         --executor slurm"
                    );
                    return ExitCode::from(2);
                }
                let checkpoint_every = checkpoint_every.0;
                return run(
                    &files,
                    out,
                    jobs,
                    threads,
                    &set,
                    &sweep,
                    force,
                    wait,
                    checkpoint_every,
                    dry_run,
                    echo,
                );
            }
            let o = match overrides(&set, &sweep) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let args = cluster::RunArgs {
                files: &files,
                out: &out,
                set: &set,
                sweep: &sweep,
                overrides: &o,
                force,
                dry_run,
            };
            match only_task {
                Some(t) if executor == Executor::Local && !slurm_flags && !dry_run => {
                    cluster::task(&args, &t, jobs)
                }
                Some(_) => {
                    eprintln!(
                        "error: --only-task runs one task of a submitted plan: it takes no \
                         --executor slurm, --dry-run or Slurm options"
                    );
                    ExitCode::from(2)
                }
                None if jobs != 0 => {
                    eprintln!(
                        "error: with --executor slurm each task runs as many runs at once as \
                         Slurm gave it CPUs; ask for CPUs with --sbatch-arg=--cpus-per-task=N \
                         instead of --jobs"
                    );
                    ExitCode::from(2)
                }
                None => cluster::submit(&args, partition, time, runs_per_task, sbatch_arg),
            }
        }
        Command::Collect { dir } => cluster::collect(&dir),
        Command::Diagram {
            targets,
            out,
            figures,
            options,
        } => diagram(&targets, &out, figures.as_deref(), &options),
        Command::Status {
            dir,
            files,
            set,
            sweep,
        } => status(&dir, &files, &set, &sweep),
    }
}

/// `jam diagram`'s choices of what to show.
#[derive(clap::Args, Debug)]
struct DiagramOptions {
    /// Show and draw only this stage (repeatable, counted from 1 as `jam check` lists them),
    /// e.g. --stage 4 for the quickstart's decompression.
    #[arg(long = "stage", value_name = "N")]
    stages: Vec<u32>,
    /// The swept key the curves run along, on the x axis (on y with --flip); default: the
    /// first the run ids name. E.g. --x q_cyc for a consumer whose ids start with its
    /// producer's keys.
    #[arg(long = "x", value_name = "KEY")]
    x_key: Option<String>,
    /// Show and draw only this detector (repeatable), e.g. --detector stress; the default
    /// is the Table 3 detectors and the pressure fit (and C* = 6 on the plot).
    #[arg(long = "detector", value_name = "NAME")]
    detectors: Vec<String>,
    /// Put the swept key on the y axis and the transition on x (a resistance curve:
    /// q_cyc against the cycles to liquefaction).
    #[arg(long)]
    flip: bool,
    /// Draw the x axis in decades.
    #[arg(long)]
    log_x: bool,
    /// Draw the y axis in decades (cycles to liquefaction, say).
    #[arg(long)]
    log_y: bool,
}

/// `jam diagram`: for each target (a .jam file, read from `out/<stem>`, or an experiment
/// folder) rebuild and print the diagram and draw it.
fn diagram(
    targets: &[PathBuf],
    out: &std::path::Path,
    figures: Option<&std::path::Path>,
    options: &DiagramOptions,
) -> ExitCode {
    use crate::output::summary::TABLE3_DETECTORS;
    // `--stage N` counts from 1, as `jam check`, the logs and the figures do; the series'
    // `stage` column counts from 0.
    if options.stages.contains(&0) {
        eprintln!("error: --stage counts from 1 (the first stage of the path is --stage 1)");
        return ExitCode::from(2);
    }
    let stages: Vec<u32> = options.stages.iter().map(|s| s - 1).collect();
    let mut failed = false;
    for t in targets {
        let dir = if t.is_dir() {
            t.clone()
        } else if t.extension().is_some_and(|e| e == "jam") {
            out.join(crate::run::experiment_stem(&t.to_string_lossy()))
        } else {
            eprintln!(
                "error: {}: neither a .jam file nor an experiment folder",
                t.display()
            );
            failed = true;
            continue;
        };
        let sub = figures.map(|f| {
            if targets.len() > 1 {
                f.join(dir.file_name().unwrap_or_default())
            } else {
                f.to_path_buf()
            }
        });
        let only = (!stages.is_empty()).then_some(stages.as_slice());
        let view = crate::figures::diagram::DiagramView {
            stages: only,
            detectors: (!options.detectors.is_empty()).then_some(options.detectors.as_slice()),
            flip: options.flip,
            log_x: options.log_x,
            log_y: options.log_y,
        };
        match crate::batch::diagram(&dir, sub.as_deref(), options.x_key.as_deref(), &view) {
            Ok((mut d, files)) => {
                if let Some(st) = only {
                    d.rows.retain(|r| st.contains(&r.stage));
                    if d.rows.is_empty() {
                        eprintln!(
                            "error: {}: no transitions in stage {:?}; `jam diagram {}` without \
                             --stage lists the stages that have them",
                            dir.display(),
                            options.stages,
                            t.display()
                        );
                        failed = true;
                        continue;
                    }
                }
                let shown: Vec<&str> = if options.detectors.is_empty() {
                    let mut shown = TABLE3_DETECTORS.to_vec();
                    shown.push("pressure_fit");
                    shown
                } else {
                    options.detectors.iter().map(String::as_str).collect()
                };
                println!("{}:", dir.display());
                print!("{}", d.render(Some(&shown)));
                println!(
                    "wrote {} and {}",
                    dir.join(crate::output::layout::DIAGRAM_PARQUET).display(),
                    dir.join(crate::output::layout::DIAGRAM_CSV).display()
                );
                for f in files {
                    println!("wrote {}", f.display());
                }
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// `jam status`: the runs under `dir`, and against the files' plan what would run and why.
fn status(dir: &std::path::Path, files: &[PathBuf], set: &[String], sweep: &[String]) -> ExitCode {
    let o = match overrides(set, sweep) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if files.is_empty() && !dir.is_dir() {
        eprintln!(
            "error: {}: no such results folder; `jam run FILE.jam --out {}` makes it, and \
             `jam status {} FILE.jam` lists what such a run would do",
            dir.display(),
            dir.display(),
            dir.display()
        );
        return ExitCode::FAILURE;
    }
    let planned = if files.is_empty() {
        None
    } else {
        match crate::batch::plan(files, &o) {
            Ok(p) => Some(p),
            Err(e) => {
                eprint!("{}", e.message);
                return ExitCode::FAILURE;
            }
        }
    };
    match crate::batch::status::report(dir, planned.as_deref()) {
        Ok(lines) => {
            for l in lines {
                println!("{l}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The exit code of a batch stopped by Ctrl-C (128 + SIGINT).
const EXIT_INTERRUPTED: u8 = 130;

/// `jam figures`: draws every run found under the paths; exit 0 iff all were drawn.
fn figures(
    paths: &[PathBuf],
    out: Option<&std::path::Path>,
    options: &crate::figures::RenderOptions,
    echo: Echo,
) -> ExitCode {
    let mut ok = true;
    for p in paths {
        match crate::figures::render_with(p, out, options) {
            Ok(files) if echo.quiet => drop(files),
            Ok(files) => println!("{}: {} figure files", p.display(), files.len()),
            Err(e) => {
                eprintln!("error: {}: {e}", p.display());
                ok = false;
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// `--checkpoint-every`'s value: the interval, `None` for no progress checkpoints.
#[derive(Clone, Copy, Debug)]
struct CheckpointInterval(Option<std::time::Duration>);

fn checkpoint_interval(text: &str) -> Result<CheckpointInterval, String> {
    crate::run::progress_checkpoint::parse_interval(text).map(CheckpointInterval)
}

/// `jam run`: plans, runs, summarises; exit 0 iff every run completed.
#[allow(clippy::too_many_arguments)]
fn run(
    files: &[PathBuf],
    out: PathBuf,
    jobs: usize,
    threads: usize,
    set: &[String],
    sweep: &[String],
    force: bool,
    wait: bool,
    checkpoint_every: Option<std::time::Duration>,
    dry_run: bool,
    echo: Echo,
) -> ExitCode {
    use crate::batch::progress::Bars;
    use crate::batch::{execute_plan_with_threads, plan, BatchOptions, Outcome};
    use crate::run::progress::{NoProgress, Progress};
    use std::io::IsTerminal;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let o = match overrides(set, sweep) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let planned = match plan(files, &o) {
        Ok(p) => p,
        Err(e) => {
            eprint!("{}", e.message);
            return ExitCode::FAILURE;
        }
    };
    if dry_run {
        let estimates = crate::batch::estimate::plan_estimates(&planned);
        let sizes = crate::batch::memory::plan_particles(&planned);
        let (mut known, mut bounded) = (0.0, 0.0);
        let mut calibrations = std::collections::HashMap::new();
        let available_bytes = crate::batch::memory::available_bytes();
        for ((r, est), n) in planned.iter().zip(&estimates).zip(&sizes) {
            let dep = r
                .run
                .depends_on
                .as_ref()
                .map(|d| format!(" <- {} run {} save \"{}\"", d.file, d.run_id, d.save_label))
                .unwrap_or_default();
            let cost = match est {
                Some(e) => {
                    known += e.known_particle_steps;
                    bounded += e.bounded_particle_steps;
                    // A run that does not fit in memory is not generated to be timed.
                    let fits = n.is_none_or(|n| {
                        crate::batch::memory::check_fits(n, available_bytes).is_ok()
                    });
                    let wall = if fits {
                        crate::batch::calibrate::wall_time_text(
                            &planned,
                            &r.run,
                            e,
                            &mut calibrations,
                        )
                    } else {
                        ", wall time not calibrated (the run does not fit in memory)".into()
                    };
                    format!("{}{wall}", e.describe())
                }
                None => "particle-steps unknown (sample size read at run time)".into(),
            };
            let cost = match n {
                Some(n) => format!("{cost}; memory {}", crate::batch::memory::describe_n(*n)),
                None => cost,
            };
            println!(
                "level {} {}/{} ({} stage{}){dep}: {cost}",
                r.level,
                r.experiment,
                r.run.id,
                r.run.stages.len(),
                if r.run.stages.len() == 1 { "" } else { "s" }
            );
        }
        println!(
            "{} runs, ~{known:.1e} particle-steps{}",
            planned.len(),
            if bounded > 0.0 {
                format!(" + at most {bounded:.1e} in stages that end on a state")
            } else {
                String::new()
            }
        );
        return ExitCode::SUCCESS;
    }
    if let Err(e) = crate::batch::memory::check_plan(&planned) {
        eprint!("{e}");
        return ExitCode::FAILURE;
    }
    // Ctrl-C sets the flag; the runs stop at their next check and leave no run.toml.
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        if let Err(e) = ctrlc::set_handler(move || {
            if !stop.swap(true, Ordering::Relaxed) {
                eprintln!(
                    "\nCtrl-C: stopping the runs in flight (they will rerun next time); \
                     Ctrl-C again quits at once"
                );
            } else {
                // A second Ctrl-C: quit now. The runs in flight have no run.toml yet (it is
                // written last), so they are recognisably incomplete and rerun next time.
                std::process::exit(i32::from(EXIT_INTERRUPTED));
            }
        }) {
            eprintln!("warning: no Ctrl-C handler ({e}); Ctrl-C will kill the runs");
        }
    }
    // Bars on a terminal; plain periodic log lines otherwise.
    let terminal = std::io::stderr().is_terminal();
    let bars;
    let progress: &dyn Progress = if terminal && !echo.quiet {
        bars = Bars::new();
        &bars
    } else {
        &NoProgress
    };
    let opts = BatchOptions {
        results_dir: out.clone(),
        overrides: o,
        force,
        jobs,
        echo: !terminal && !echo.quiet,
        wait,
        checkpoint_every,
    };
    let results = execute_plan_with_threads(&planned, &opts, threads, progress, &stop);
    print_summaries(&out, &results, echo);
    let failed: Vec<String> = results
        .iter()
        .filter_map(|(r, o)| match o {
            Outcome::Failed(m) => Some(format!("{}/{}: {m}", r.experiment, r.run.id)),
            _ => None,
        })
        .collect();
    let interrupted: Vec<String> = results
        .iter()
        .filter_map(|(r, o)| match o {
            Outcome::Interrupted(m) => Some(format!("{}/{}: {m}", r.experiment, r.run.id)),
            _ => None,
        })
        .collect();
    let done = results
        .iter()
        .filter(|(_, o)| matches!(o, Outcome::Done(_)))
        .count();
    let cached = results.len() - done - failed.len() - interrupted.len();
    if !echo.quiet {
        println!(
            "{done} runs done, {cached} up to date, {} failed, {} interrupted",
            failed.len(),
            interrupted.len()
        );
    }
    for f in &failed {
        eprintln!("failed: {f}");
    }
    if !interrupted.is_empty() {
        for i in &interrupted {
            eprintln!("interrupted: {i}");
        }
        eprintln!("the same `jam run` finishes them without redoing the completed runs");
        return ExitCode::from(EXIT_INTERRUPTED);
    }
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// The closing summary of each experiment with a finished run (done now or up to date): the
/// Table 3 detectors, or every detector with `--wide`; nothing with `--quiet`.
fn print_summaries(
    out: &std::path::Path,
    results: &[(crate::batch::PlannedRun, crate::batch::Outcome)],
    echo: Echo,
) {
    use crate::batch::Outcome;
    use crate::output::summary::TABLE3_DETECTORS;
    if echo.quiet {
        return;
    }
    let mut experiments: Vec<&str> = results
        .iter()
        .filter(|(_, o)| !matches!(o, Outcome::Failed(_) | Outcome::Interrupted(_)))
        .map(|(r, _)| r.experiment.as_str())
        .collect();
    experiments.dedup();
    let columns = (!echo.wide).then_some(&TABLE3_DETECTORS[..]);
    for exp in experiments {
        match crate::batch::summarise(out, exp, columns) {
            Ok(table) => println!("{exp}:\n{table}"),
            Err(e) => eprintln!("{exp}: no summary: {e}"),
        }
    }
}

fn overrides(set: &[String], sweep: &[String]) -> Result<Overrides, String> {
    let mut o = Overrides::default();
    for s in set {
        o.set
            .push(Overrides::split_pair(s).map_err(|e| format!("--set: {e}"))?);
    }
    for s in sweep {
        o.sweep
            .push(Overrides::split_pair(s).map_err(|e| format!("--sweep: {e}"))?);
    }
    Ok(o)
}

/// `jam check`: compiles every file, prints summaries (or JSON) on stdout and diagnostics on
/// stderr.
fn check(files: &[PathBuf], json: bool, set: &[String], sweep: &[String], echo: Echo) -> ExitCode {
    let o = match overrides(set, sweep) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut ok = true;
    let mut programs = Vec::new();
    for f in files {
        match compile_file_with_overrides(f, &o) {
            Ok(p) => {
                if !json && !echo.quiet {
                    print!("{}", summary::summary(&p));
                }
                programs.push(p);
            }
            Err(diags) => {
                ok = false;
                for d in &diags {
                    eprint!("{}", summary::printable(&d.render()));
                }
                eprintln!(
                    "{}: {} error{}",
                    f.display(),
                    diags.len(),
                    if diags.len() == 1 { "" } else { "s" }
                );
            }
        }
    }
    if json {
        match serde_json::to_string_pretty(&programs) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("error: cannot write JSON: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// `jam table DIR`: Table 3 regenerated (see [`crate::output::table3`]).
fn table(dir: &std::path::Path) -> ExitCode {
    let built = crate::output::table3::Table3::read(dir);
    match built.and_then(|t| t.write(dir).map(|paths| (t, paths))) {
        Ok((t, paths)) => {
            println!("{}", t.to_markdown());
            for p in paths {
                eprintln!("wrote {}", p.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
