//! Side by side with LAMMPS: one Toyoura packing, the same protocol in jam (1 and 2
//! threads) and in LAMMPS (serial), a table of particle-steps per second and a check that the
//! p–φ curves agree. See `jam_bench::lammps_compare` for the protocol.
//!
//! `cargo run -p jam-bench --release --bin lammps_compare -- [--smoke] [--n N] [--work DIR] [--lmp PATH]
//!  [--no-lammps] [--jam-law] [--scaling-n N] [--scaling-steps S] [--ensemble K]
//!  [--reanalyse] [--rounds K] [--together K] [--full-record]`
//!
//! At each record jam computes what LAMMPS's thermo line does (φ and the pair stress, the
//! dashpot's part included); a third one-thread jam run takes a full record instead
//! (`Engine::record_into`, every particle and contact in the packing's order, what a `.jam`
//! run's criteria read) and is printed as its own row. `--full-record`: every jam run takes
//! full records.
//!
//! `--rounds K` (K ≥ 2): after the first round, K − 1 more rounds of LAMMPS then jam (one
//! thread each, one right after the other, the same steps) and a table of each round's ratio
//! with their median: on a shared, noisy machine the speed of the host drifts by tens of
//! percent within minutes, and a ratio of two runs made minutes apart drifts with it.
//!
//! `--together K`: K rounds in which LAMMPS and jam (one thread each) start at the same moment,
//! one on each core, so that both codes see the same host. jam runs every second of its two
//! phases beside LAMMPS; LAMMPS, the slower, runs the rest of its time beside jam's compression
//! again, from its start, over and over (`keep_busy_beside`), so that neither code has the
//! memory bandwidth to itself (LAMMPS running that rest alone would understate jam's ratio).
//!
//! `--ensemble K`: the compression for seeds 1..=K in both codes and the p–φ checks on the
//! means over the seeds (no timing table, no scaling); each seed's two series are kept as CSV
//! in `WORK/seed-k/`. With `--reanalyse`, the checks of those CSVs again, without running.
//!
//! jam runs LAMMPS's conventions of the contact law unless `--jam-law` is given.
//!
//! Exit status 1 when a check fails (physics agreement or 1 vs 2 threads bit-identical).

use clap::Parser;
use jam::engine::sample::{generate, write_lammps_data, Psd};
use jam::engine::{CellControl, Damping, Engine, EngineParams, TimeStep};
use jam_bench::lammps_compare::{
    compare_compression, compare_ensemble, compression_engine, fraction_at_pressure,
    jamming_branch, lammps_input, parse_lammps_log, run_jam, setup, Agreement, CompareConfig,
    JamRun, Phase, Point, Setup, UPPER_LEVEL_OF_TARGET,
};
use jam_bench::workload::toyoura_psd;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The harness's flags (see the module doc).
#[derive(Parser)]
#[command(name = "lammps_compare", about = "jam side by side with LAMMPS")]
// The scripts pass defaults that a user's own arguments after them replace (`--scaling-n 0`).
#[command(args_override_self = true)]
struct Args {
    /// The small protocol of the smoke test.
    #[arg(long)]
    smoke: bool,
    /// Number of spheres N.
    #[arg(long)]
    n: Option<usize>,
    /// Work folder (packing, LAMMPS input and log, series CSVs).
    #[arg(long, default_value = "target/lammps-compare")]
    work: PathBuf,
    /// The LAMMPS executable.
    #[arg(long, default_value = "lmp")]
    lmp: String,
    /// Run jam only.
    #[arg(long)]
    no_lammps: bool,
    /// jam's own conventions of the contact law instead of LAMMPS's.
    #[arg(long)]
    jam_law: bool,
    /// N of the thread-scaling run (0: none).
    #[arg(long, default_value_t = 0)]
    scaling_n: usize,
    /// Steps of the thread-scaling run.
    #[arg(long, default_value_t = 1000)]
    scaling_steps: u64,
    /// Initial solid fraction φ0.
    #[arg(long)]
    phi0: Option<f64>,
    /// True strain per step of both phases.
    #[arg(long = "strain-per-step")]
    rate: Option<f64>,
    /// Steps between records.
    #[arg(long = "record-every")]
    every: Option<u64>,
    /// Seeds of the ensemble comparison (0: none).
    #[arg(long, default_value_t = 0)]
    ensemble: usize,
    /// The ensemble's checks of the kept CSVs again, without running.
    #[arg(long)]
    reanalyse: bool,
    /// Rounds of LAMMPS then jam (at least 1).
    #[arg(long, default_value_t = 1, value_parser = at_least_one)]
    rounds: usize,
    /// Rounds of LAMMPS and jam started together, one on each core.
    #[arg(long, default_value_t = 0)]
    together: usize,
    /// Every jam run takes full records.
    #[arg(long)]
    full_record: bool,
}

fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("at least 1".into()),
        Ok(k) => Ok(k),
        Err(e) => Err(e.to_string()),
    }
}

fn write_series(path: &Path, s: &[Point]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "step,phi,p_pa,q_pa,p_dashpot_pa")?;
    for x in s {
        writeln!(
            f,
            "{},{},{},{},{}",
            x.step, x.phi, x.p_pa, x.q_pa, x.p_dashpot_pa
        )?;
    }
    Ok(())
}

/// The median of `x` (the mean of the middle two for an even count; `x` not empty).
fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    let m = x.len() / 2;
    if x.len() % 2 == 1 {
        x[m]
    } else {
        0.5 * (x[m - 1] + x[m])
    }
}

/// How the timing rounds place the two codes in time.
#[derive(Clone, Copy, PartialEq)]
enum RoundKind {
    /// `--rounds K`: LAMMPS, then jam, one right after the other (round 1: the main table).
    OneAfterTheOther,
    /// `--together K`: LAMMPS and jam started at the same moment, one on each core.
    Together,
}

/// One round's (LAMMPS, jam) wall seconds of the compression and of the shear.
type RoundWalls = ((f64, f64), (f64, f64));

/// The timing rounds of `--rounds K` (rounds 2..=K, round 1 being the main table's runs) or of
/// `--together K` (K rounds), and the table of every round's ratio with their median. Returns
/// whether every repeated jam run gave round 1's numbers bit for bit.
fn print_rounds(
    args: &Args,
    kind: RoundKind,
    s: &Setup,
    (jam1, lammps1): (&JamRun, &[Phase]),
    steps_a: u64,
) -> Result<bool, Box<dyn std::error::Error>> {
    let mut rounds: Vec<RoundWalls> = Vec::new();
    let n_rounds = match kind {
        RoundKind::OneAfterTheOther => {
            rounds.push((
                (lammps1[0].wall_s, jam1.compress.wall_s),
                (lammps1[1].wall_s, jam1.shear.wall_s),
            ));
            args.rounds
        }
        RoundKind::Together => args.together,
    };
    // The rounds together run LAMMPS in a folder of their own, set up once, with the packing.
    let together_dir = args.work.join("together");
    if kind == RoundKind::Together {
        std::fs::create_dir_all(&together_dir)?;
        std::fs::copy(
            args.work.join("packing.data"),
            together_dir.join("packing.data"),
        )?;
    }
    let mut same = true;
    while rounds.len() < n_rounds {
        let (l, j) = match kind {
            RoundKind::OneAfterTheOther => {
                let l = run_lammps(args, s, steps_a)?;
                (l, run_jam(s, 1, Some(steps_a))?)
            }
            RoundKind::Together => {
                let mut job = spawn_lammps(args, &together_dir, s, steps_a)?;
                let j = run_jam(s, 1, Some(steps_a))?;
                keep_busy_beside(s, steps_a, &mut job)?;
                (finish_lammps(job)?, j)
            }
        };
        same &= j.fingerprint == jam1.fingerprint && j.compress.series == jam1.compress.series;
        rounds.push((
            (l[0].wall_s, j.compress.wall_s),
            (l[1].wall_s, j.shear.wall_s),
        ));
    }
    print_round_table(kind, &rounds, same);
    Ok(same)
}

/// The rounds' table of wall times and jam/LAMMPS ratios, per phase, and their medians.
fn print_round_table(kind: RoundKind, rounds: &[RoundWalls], same: bool) {
    // Particle-steps/s of jam over LAMMPS's: the same N and steps, so LAMMPS's wall over jam's.
    let ratio = |(l, j): (f64, f64)| l / j;
    println!();
    match kind {
        RoundKind::OneAfterTheOther => println!(
            "rounds: LAMMPS then jam, one thread each, one right after the other ({} rounds; round 1 is the table above)",
            rounds.len()
        ),
        RoundKind::Together => println!(
            "rounds together: LAMMPS and jam started at the same moment, one thread each, one per core ({} rounds; each code ran all of its time beside the other: LAMMPS, once jam had ended, beside jam's compression again)",
            rounds.len()
        ),
    }
    println!("| round | compression LAMMPS s | compression jam s | ratio | shear LAMMPS s | shear jam s | ratio |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for (r, &(c, sh)) in rounds.iter().enumerate() {
        println!(
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            r + 1,
            c.0,
            c.1,
            ratio(c),
            sh.0,
            sh.1,
            ratio(sh)
        );
    }
    println!(
        "median ratio jam/LAMMPS over {} rounds{}: compression {:.2}, shear {:.2}; repeated jam runs bit-identical to round 1: {}",
        rounds.len(),
        if kind == RoundKind::Together {
            " together"
        } else {
            ""
        },
        median(rounds.iter().map(|r| ratio(r.0)).collect()),
        median(rounds.iter().map(|r| ratio(r.1)).collect()),
        if same { "PASS" } else { "FAIL" }
    );
}

/// Prints the checks of one packing as a Markdown table: jam against LAMMPS, and beside it
/// jam against its twin (the same checks between two realisations of jam); returns whether
/// every line judged on one run passes (the `ensemble_only` lines are reported, not judged).
fn print_checks(checks: &[Agreement], twin: &[Agreement]) -> bool {
    println!("| check (compression, one packing) | jam | LAMMPS | difference | jam against itself, sphere 0 moved by 1e-9 d50 | tolerance | result |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for (c, t) in checks.iter().zip(twin) {
        let result = match (c.ensemble_only, c.pass()) {
            (true, _) => "one realisation (checked on an ensemble)",
            (false, true) => "PASS",
            (false, false) => "FAIL",
        };
        println!(
            "| {} | {:.6} | {:.6} | {:+.4} | {:+.4} | {} | {result} |",
            c.what, c.jam, c.lammps, c.difference, t.difference, c.tolerance,
        );
    }
    checks.iter().all(|c| c.ensemble_only || c.pass())
}

/// LAMMPS started on one packing in its own folder, so that jam can run the next seed on the
/// other core meanwhile. A job dropped before [`finish_lammps`] took its process (an error
/// elsewhere ended the ensemble) kills it, so that no LAMMPS is left running.
struct LammpsJob {
    child: Option<std::process::Child>,
    dir: PathBuf,
}

impl Drop for LammpsJob {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            // Best effort: it may have ended already.
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Starts the protocol in LAMMPS (serial) for `compress_steps` of compression, in `dir` (the
/// packing must be there as `packing.data`; the input is written there as `in.compare`).
fn spawn_lammps(
    args: &Args,
    dir: &Path,
    s: &Setup,
    compress_steps: u64,
) -> Result<LammpsJob, Box<dyn std::error::Error>> {
    std::fs::write(
        dir.join("in.compare"),
        lammps_input(s, compress_steps, "packing.data"),
    )?;
    let child = Command::new(&args.lmp)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .args(["-in", "in.compare", "-log", "log.lammps", "-screen", "none"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()?;
    Ok(LammpsJob {
        child: Some(child),
        dir: dir.to_path_buf(),
    })
}

/// The rest of a round together, once jam has ended: jam's compression again from its start,
/// over and over on one thread (numbers unused), until LAMMPS ends. LAMMPS then runs every
/// second of its two phases beside jam's load, as jam ran every second of its own beside
/// LAMMPS, and neither code has the memory bandwidth to itself.
fn keep_busy_beside(
    s: &Setup,
    steps_a: u64,
    job: &mut LammpsJob,
) -> Result<(), Box<dyn std::error::Error>> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let child = job
        .child
        .as_mut()
        .ok_or("the LAMMPS run was already waited for")?;
    pool.install(|| -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        // How often (steps) to ask whether LAMMPS has ended: about a tenth of a second.
        const ASK_EVERY: u64 = 100;
        let mut e = compression_engine(s)?;
        let mut steps = 0;
        while child.try_wait()?.is_none() {
            for _ in 0..ASK_EVERY {
                // At the end of jam's compression (or should it fail), from its start again.
                if steps == steps_a {
                    e = compression_engine(s)?;
                    steps = 0;
                }
                steps = match e.advance() {
                    Ok(_) => steps + 1,
                    Err(_) => steps_a,
                };
            }
        }
        Ok(())
    })
    .map_err(|x| x as Box<dyn std::error::Error>)
}

/// Waits for a LAMMPS run and reads its compression and shear phases from its log.
fn finish_lammps(mut job: LammpsJob) -> Result<Vec<Phase>, Box<dyn std::error::Error>> {
    let child = job
        .child
        .take()
        .ok_or("the LAMMPS run was already waited for")?;
    let out = child.wait_with_output()?;
    if !out.status.success() {
        return Err(format!(
            "LAMMPS failed ({}): {}; see {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim(),
            job.dir.join("log.lammps").display()
        )
        .into());
    }
    let log = std::fs::read_to_string(job.dir.join("log.lammps"))?;
    Ok(parse_lammps_log(&log)?)
}

/// Runs the protocol in LAMMPS (serial) for `compress_steps` of compression, in `args.work`
/// (the packing must be there as `packing.data`); its compression and shear phases.
fn run_lammps(
    args: &Args,
    s: &Setup,
    compress_steps: u64,
) -> Result<Vec<Phase>, Box<dyn std::error::Error>> {
    finish_lammps(spawn_lammps(args, &args.work, s, compress_steps)?)
}

/// `--ensemble K`: the compression alone (a token shear) for seeds 1..=K in both codes (jam on
/// one thread), and the p–φ checks on the means over the seeds, at distances above φ_J fixed
/// by the first seed. LAMMPS runs seed k (in `work/seed-k`, with both series as CSV) while jam
/// runs seed k + 1, so the two cores are busy and the wall times are not a speed comparison.
/// Returns whether every check passes.
fn run_ensemble(
    args: &Args,
    mut cfg: CompareConfig,
    psd: &Psd,
) -> Result<bool, Box<dyn std::error::Error>> {
    cfg.shear_steps = cfg.record_every;
    let mut runs = Vec::new();
    let mut d50 = 0.0;
    println!("| seed | N | phi0 | jam steps | jam wall s | LAMMPS wall s | jam phi_J | LAMMPS phi_J | jam dashpot share of p at the end |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut pending: Option<(u64, f64, Phase, LammpsJob)> = None;
    let finish = |(seed, phi0, jam, job): (u64, f64, Phase, LammpsJob),
                  cfg: &CompareConfig,
                  runs: &mut Vec<(Vec<Point>, Vec<Point>)>,
                  d50: f64|
     -> Result<(), Box<dyn std::error::Error>> {
        let dir = job.dir.clone();
        let lmp = finish_lammps(job)?;
        write_series(&dir.join("jam_compress.csv"), &jam.series)?;
        write_series(&dir.join("lammps_compress.csv"), &lmp[0].series)?;
        let phi_j = |s: &[Point]| cfg.jamming_point(d50, s).unwrap_or(f64::NAN);
        let end = jam
            .series
            .last()
            .copied()
            .expect("a series has its first point");
        println!(
            "| {seed} | {} | {phi0:.4} | {} | {:.1} | {:.1} | {:.6} | {:.6} | {:+.4} |",
            cfg.n,
            jam.steps,
            jam.wall_s,
            lmp[0].wall_s,
            phi_j(&jam.series),
            phi_j(&lmp[0].series),
            end.p_dashpot_pa / end.p_pa
        );
        runs.push((jam.series, lmp[0].series.clone()));
        Ok(())
    };
    for seed in 1..=args.ensemble as u64 {
        cfg.seed = seed;
        let s = setup(&cfg, psd)?;
        d50 = s.d50_m;
        let jam = run_jam(&s, 1, None)?;
        if !jam.reached_target {
            return Err(format!("seed {seed}: jam did not reach the target pressure").into());
        }
        if let Some(p) = pending.take() {
            finish(p, &cfg, &mut runs, d50)?;
        }
        let dir = args.work.join(format!("seed-{seed}"));
        std::fs::create_dir_all(&dir)?;
        write_lammps_data(&s.packing, &dir.join("packing.data"))?;
        let job = spawn_lammps(args, &dir, &s, jam.compress.steps)?;
        pending = Some((seed, s.packing.solid_fraction(), jam.compress, job));
    }
    if let Some(p) = pending.take() {
        finish(p, &cfg, &mut runs, d50)?;
    }
    print_ensemble_checks(&cfg, d50, &runs)
}

/// `--ensemble K --reanalyse`: the series of seeds 1..=K read back from `WORK/seed-k/`.
fn reanalyse_ensemble(
    args: &Args,
    cfg: &CompareConfig,
    psd: &Psd,
) -> Result<bool, Box<dyn std::error::Error>> {
    let mut runs = Vec::new();
    for seed in 1..=args.ensemble {
        let dir = args.work.join(format!("seed-{seed}"));
        runs.push((
            read_series(&dir.join("jam_compress.csv"))?,
            read_series(&dir.join("lammps_compress.csv"))?,
        ));
    }
    print_ensemble_checks(cfg, psd.d50_by_mass(), &runs)
}

/// The ensemble's checks as a table; returns whether all pass. The distances above φ_J are
/// 0.3, 0.6 and 0.9 of the first seed's jam branch from φ_J to φ at 0.8 of the target
/// pressure (as in the single comparison).
fn print_ensemble_checks(
    cfg: &CompareConfig,
    d50: f64,
    runs: &[(Vec<Point>, Vec<Point>)],
) -> Result<bool, Box<dyn std::error::Error>> {
    let first = jamming_branch(
        &runs[0].0,
        cfg.pressure_pa(cfg.unjammed_reduced_pressure, d50),
    );
    let j0 = cfg.jamming_point(d50, &runs[0].0).unwrap_or(f64::NAN);
    let j1 = fraction_at_pressure(
        first,
        cfg.pressure_pa(cfg.target_reduced_pressure, d50) * UPPER_LEVEL_OF_TARGET,
    )
    .unwrap_or(f64::NAN);
    let dphi: Vec<f64> = [0.3, 0.6, 0.9].iter().map(|k| k * (j1 - j0)).collect();
    let checks = compare_ensemble(cfg, d50, runs, &dphi);
    println!();
    println!(
        "| check over {} seeds (mean ± standard error) | jam | LAMMPS | difference (paired) | its standard error | tolerance | result |",
        runs.len()
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let mut pass = true;
    for c in &checks {
        println!(
            "| {} | {:.6} ± {:.6} | {:.6} ± {:.6} | {:+.4} | {:.4} | {} | {} |",
            c.what,
            c.jam.0,
            c.jam.1,
            c.lammps.0,
            c.lammps.1,
            c.difference,
            c.difference_se,
            c.tolerance,
            if c.pass() { "PASS" } else { "FAIL" }
        );
        pass &= c.pass();
    }
    Ok(pass)
}

/// Reads a series written by [`write_series`].
fn read_series(path: &Path) -> Result<Vec<Point>, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let w: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64, String> {
            w.get(i).and_then(|x| x.parse().ok()).ok_or(format!(
                "{}:{}: expected 5 numbers",
                path.display(),
                k + 1
            ))
        };
        out.push(Point {
            step: num(0)? as u64,
            phi: num(1)?,
            p_pa: num(2)?,
            q_pa: num(3)?,
            p_dashpot_pa: num(4)?,
        });
    }
    Ok(out)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("lammps_compare: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let cfg = config(&args);
    std::fs::create_dir_all(&args.work)?;
    let psd = toyoura_psd()?;
    if args.ensemble > 0 {
        let pass = if args.reanalyse {
            reanalyse_ensemble(&args, &cfg, &psd)?
        } else {
            run_ensemble(&args, cfg, &psd)?
        };
        return finish(pass);
    }
    let t = Instant::now();
    let s = setup(&cfg, &psd)?;
    let n = s.packing.radii.len();
    let data = args.work.join("packing.data");
    write_lammps_data(&s.packing, &data)?;
    println!(
        "packing: N = {n}, phi0 = {:.4}, d50 = {:.4e} m, generated in {:.1} s -> {}",
        s.packing.solid_fraction(),
        s.d50_m,
        t.elapsed().as_secs_f64(),
        data.display()
    );
    print_protocol(&s);

    let jam1 = run_jam(&s, 1, None)?;
    if !jam1.reached_target {
        return Err(format!(
            "jam did not reach p d50/kn = {:e} within {} steps",
            cfg.target_reduced_pressure, cfg.max_compress_steps
        )
        .into());
    }
    let steps_a = jam1.compress.steps;
    let jam2 = run_jam(&s, 2, Some(steps_a))?;
    write_series(&args.work.join("jam_compress.csv"), &jam1.compress.series)?;
    write_series(&args.work.join("jam_shear.csv"), &jam1.shear.series)?;
    let identical = jam1.fingerprint == jam2.fingerprint
        && jam1.compress.series == jam2.compress.series
        && jam1.shear.series == jam2.shear.series;
    // What a `.jam` run pays for its criteria: one thread, a full record at each record
    // instead of LAMMPS's observables (the same trajectory, checked below).
    let jam1_full = if cfg.full_record {
        None
    } else {
        let mut full = s.clone();
        full.config.full_record = true;
        Some(run_jam(&full, 1, Some(steps_a))?)
    };
    let lammps = run_lammps_if_present(&args, &s, steps_a)?;
    print_speed_table(&s, lammps.as_deref(), [&jam1, &jam2], jam1_full.as_ref());
    println!();
    let mut pass = true;
    println!(
        "jam 1 vs 2 threads bit-identical (every record and the final state): {}",
        if identical { "PASS" } else { "FAIL" }
    );
    pass &= identical;
    if let Some(f) = &jam1_full {
        let same = f.fingerprint == jam1.fingerprint;
        println!(
            "jam's records: LAMMPS's observables (phi, pair stress with the dashpot's) at each of them; a full record (every particle and contact, what a .jam run's criteria read) leaves the same final state: {}",
            if same { "PASS" } else { "FAIL" }
        );
        pass &= same;
    }
    pass &= print_agreement(&args, &s, &jam1, lammps.as_deref())?;
    if args.scaling_n > 0 {
        pass &= print_scaling(&args, &s, &psd)?;
    }
    finish(pass)
}

/// `overall: PASS` or `FAIL`; exit status 1 on a failure.
fn finish(pass: bool) -> Result<(), Box<dyn std::error::Error>> {
    println!();
    println!("overall: {}", if pass { "PASS" } else { "FAIL" });
    if !pass {
        std::process::exit(1);
    }
    Ok(())
}

/// The protocol of the flags: the full one or the smoke test's, with the flags' changes.
fn config(args: &Args) -> CompareConfig {
    let mut cfg = if args.smoke {
        CompareConfig::smoke()
    } else {
        CompareConfig::full()
    };
    if let Some(n) = args.n {
        cfg.n = n;
    }
    if let Some(x) = args.phi0 {
        cfg.phi0 = x;
    }
    if let Some(x) = args.rate {
        cfg.compress_strain_per_step = x;
        cfg.shear_strain_per_step = x;
    }
    if let Some(x) = args.every {
        cfg.record_every = x;
    }
    cfg.lammps_conventions = !args.jam_law;
    cfg.full_record = args.full_record;
    cfg
}

/// The protocol's numbers and jam's conventions of the law.
fn print_protocol(s: &Setup) {
    let cfg = &s.config;
    println!(
        "protocol: kn = {:e} N/m, ks = {:e} N/m, mu = {}, gamma_n = {:.6e} 1/s (e = {} for the smallest pair), dt = {:.6e} s, skin = {:.6e} m, record every {} steps",
        cfg.kn_n_per_m, cfg.ks_n_per_m, cfg.friction, s.gamma_n_per_s, cfg.restitution_min_pair, s.dt_s, s.skin_m, cfg.record_every
    );
    println!(
        "  (a) isotropic compression, true strain {:e} per step and axis, to p d50/kn = {:e}; (b) constant-volume triaxial, axial strain {:e} per step, {} steps",
        cfg.compress_strain_per_step, cfg.target_reduced_pressure, cfg.shear_strain_per_step, cfg.shear_steps
    );
    println!(
        "  jam's law: {}",
        if cfg.lammps_conventions {
            "LAMMPS gran/hooke/history conventions (history projected, cap on the total normal force, no affine contact velocity)"
        } else {
            "jam's own (history rotated keeping its magnitude, cap on the elastic normal force, affine contact velocity)"
        }
    );
}

/// LAMMPS's two phases, with their series written to the work folder, or `None` (and why)
/// where `--no-lammps` is given or `lmp` does not run.
fn run_lammps_if_present(
    args: &Args,
    s: &Setup,
    steps_a: u64,
) -> Result<Option<Vec<Phase>>, Box<dyn std::error::Error>> {
    let lmp_ok = !args.no_lammps
        && Command::new(&args.lmp)
            .arg("-h")
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
    Ok(if lmp_ok {
        let phases = run_lammps(args, s, steps_a)?;
        write_series(&args.work.join("lammps_compress.csv"), &phases[0].series)?;
        write_series(&args.work.join("lammps_shear.csv"), &phases[1].series)?;
        Some(phases)
    } else {
        println!(
            "LAMMPS: `{}` not run ({}); jam only",
            args.lmp,
            if args.no_lammps {
                "--no-lammps"
            } else {
                "not found"
            }
        );
        None
    })
}

/// The speed table: each phase in LAMMPS, then jam on 1 and 2 threads (and with full records).
fn print_speed_table(
    s: &Setup,
    lammps: Option<&[Phase]>,
    [jam1, jam2]: [&JamRun; 2],
    jam1_full: Option<&JamRun>,
) {
    let (n, cfg) = (s.packing.radii.len(), &s.config);
    println!();
    println!(
        "| phase | code | N | threads | steps | wall s | particle-steps/s | ratio jam/LAMMPS | neighbour builds | listed pairs read |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (name, pick) in [("compression", 0usize), ("triaxial shear", 1usize)] {
        let lp = lammps.map(|l| &l[pick]);
        if let Some(l) = lp {
            println!(
                "| {name} | LAMMPS gran/hooke/history | {n} | 1 | {} | {:.2} | {:.3e} | 1.00 | {} | all |",
                l.steps,
                l.wall_s,
                l.rate(n),
                l.neighbor_builds
            );
        }
        const FULL: &str = "jam, full records";
        let code = if cfg.full_record { FULL } else { "jam" };
        let runs = [(code, jam1), (code, jam2)]
            .into_iter()
            .chain(jam1_full.map(|j| (FULL, j)));
        for (code, j) in runs {
            let ph = if pick == 0 { &j.compress } else { &j.shear };
            let ratio = lp.map_or("-".to_string(), |l| {
                format!("{:.2}", ph.rate(n) / l.rate(n))
            });
            println!(
                "| {name} | {code} | {n} | {} | {} | {:.2} | {:.3e} | {ratio} | {} | {} |",
                j.threads,
                ph.steps,
                ph.wall_s,
                ph.rate(n),
                ph.neighbor_builds,
                ph.pairs_read_fraction
                    .map_or("-".to_string(), |f| format!("{:.0} %", 100.0 * f))
            );
        }
    }
}

/// The end states of both codes, and with LAMMPS the p–φ checks against it beside those
/// against jam's twin, and the repeated rounds. Returns whether every check passed.
fn print_agreement(
    args: &Args,
    s: &Setup,
    jam1: &JamRun,
    lammps: Option<&[Phase]>,
) -> Result<bool, Box<dyn std::error::Error>> {
    let mut pass = true;
    let steps_a = jam1.compress.steps;
    let end = |ph: &Phase| ph.series.last().copied();
    if let (Some(a), Some(b)) = (end(&jam1.shear), end(&jam1.compress)) {
        println!(
            "jam: end of compression phi = {:.5}, p = {:.4e} Pa (of which the dashpot {:+.4e} Pa); end of shear phi = {:.5}, p = {:.4e} Pa, q = {:.4e} Pa",
            b.phi, b.p_pa, b.p_dashpot_pa, a.phi, a.p_pa, a.q_pa
        );
    }
    if let Some(l) = lammps {
        if let (Some(a), Some(b)) = (end(&l[1]), end(&l[0])) {
            println!(
                "LAMMPS: end of compression phi = {:.5}, p = {:.4e} Pa; end of shear phi = {:.5}, p = {:.4e} Pa, q = {:.4e} Pa (shear compared for speed only)",
                b.phi, b.p_pa, a.phi, a.p_pa, a.q_pa
            );
        }
        println!();
        // How far one code is from itself: the same preparation with one sphere moved by
        // 1e-9 d50 is another realisation of the same packing (the dynamics is chaotic), so the
        // same checks against it measure the spread the comparison with LAMMPS cannot beat.
        let mut twin = s.clone();
        twin.packing.positions[0].x += 1e-9 * s.d50_m;
        let jam_twin = run_jam(&twin, 1, Some(jam1.compress.steps))?;
        pass &= print_checks(
            &compare_compression(s, &jam1.compress.series, &l[0].series),
            &compare_compression(s, &jam1.compress.series, &jam_twin.compress.series),
        );
        println!(
            "dp/dphi and p: one realisation each, reported; their 5 % is checked on the paired means of an ensemble: bench/lammps-compare.sh --ensemble 40"
        );
        if args.rounds > 1 {
            let kind = RoundKind::OneAfterTheOther;
            pass &= print_rounds(args, kind, s, (jam1, l), steps_a)?;
        }
        if args.together > 0 {
            let kind = RoundKind::Together;
            pass &= print_rounds(args, kind, s, (jam1, l), steps_a)?;
        }
    }
    Ok(pass)
}

/// Thread scaling on one large dense run (`--scaling-n`): three rounds of 1 then 2 threads.
/// Returns whether every run ended in the same bits.
fn print_scaling(args: &Args, s: &Setup, psd: &Psd) -> Result<bool, Box<dyn std::error::Error>> {
    let cfg = &s.config;
    // Thread scaling on one large dense run: a packing generated at phi0 = 0.62, compressed
    // slowly, with 1 and with 2 threads.
    let t = Instant::now();
    let big = generate(args.scaling_n, psd, 2650.0, 0.62, 2)?;
    println!();
    println!(
        "scaling: N = {}, phi0 = 0.62, generated in {:.1} s",
        args.scaling_n,
        t.elapsed().as_secs_f64()
    );
    let params = EngineParams {
        time_step: TimeStep::Fixed(s.dt_s),
        damping: Damping::default(),
        skin_fraction: cfg.skin_fraction,
        ..EngineParams::default()
    };
    // Three rounds of 1 then 2 threads: one pair of 400-step runs scatters by ±0.3 in
    // the ratio on these VMs, the median of three by less.
    let mut rates = Vec::new();
    let mut prints = Vec::new();
    for threads in [1, 2, 1, 2, 1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let (rate, fp) =
            pool.install(|| -> Result<(f64, Vec<u64>), jam::engine::EngineError> {
                let mut e = Engine::new(&big, s.material, params)?;
                e.set_contact_dashpot_rate(Some(s.gamma_n_per_s))?;
                e.set_control(CellControl::isotropic_strain_rate(
                    cfg.compress_strain_per_step / s.dt_s,
                ))?;
                let t = Instant::now();
                for k in 1..=args.scaling_steps {
                    e.step()?;
                    if k % cfg.record_every == 0 {
                        std::hint::black_box(e.record());
                    }
                }
                let w = t.elapsed().as_secs_f64();
                let r = e.record();
                let fp = r
                    .positions
                    .iter()
                    .flat_map(|v| v.iter().map(|x| x.to_bits()))
                    .collect();
                Ok((args.scaling_n as f64 * args.scaling_steps as f64 / w, fp))
            })?;
        println!(
            "| compression | jam | {} | {threads} | {} | {:.2} | {rate:.3e} | |",
            args.scaling_n,
            args.scaling_steps,
            args.scaling_n as f64 * args.scaling_steps as f64 / rate
        );
        rates.push(rate);
        prints.push(fp);
    }
    let ratios: Vec<f64> = rates.chunks(2).map(|r| r[1] / r[0]).collect();
    let rounds = ratios
        .iter()
        .map(|r| format!("{r:.2}"))
        .collect::<Vec<_>>()
        .join(", ");
    let identical = prints.iter().all(|p| *p == prints[0]);
    println!(
        "scaling: 2 threads / 1 thread = {:.2}, the median of three rounds ({rounds}) (target 1.7); bit-identical: {}",
        median(ratios),
        if identical { "PASS" } else { "FAIL" }
    );
    Ok(identical)
}
