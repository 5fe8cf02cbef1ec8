//! The side-by-side protocol of jam and LAMMPS: one packing, the same contact law,
//! damping, time step, skin, step counts and record interval in both codes.
//!
//! Protocol. A Toyoura packing of N spheres (ρ = 2650 kg/m³) is generated at φ0 by
//! [`jam::engine::sample::generate()`], then
//! (a) compressed isotropically at a constant true strain rate ε̇ (per axis) until the reduced
//!     pressure `p̃ = p d50 / k_n` reaches a target (1e-4), through jamming;
//! (b) sheared in constant-volume triaxial compression (axial true strain rate on zz, both
//!     laterals keeping V) for a fixed number of steps.
//!
//! The contact law is the linear spring–dashpot with an incremental Coulomb-capped tangential
//! spring of both codes (jam: [`jam::engine::contact::linear_spring`]; LAMMPS: pair
//! `gran/hooke/history kn kt γ_n 0 μ 0`). Damping is the viscous normal dashpot only, in
//! LAMMPS's form `c = m_eff γ_n` (γ_n per unit effective mass, [`Engine::set_contact_dashpot_rate`]);
//! γ_n is chosen for a normal restitution e of two smallest spheres; no tangential damping, no
//! local damping. The same Δt, skin (m), step counts and record interval are given to both.
//!
//! By default jam runs LAMMPS's conventions of the law ([`jam::engine::Conventions::Lammps`],
//! `CompareConfig::lammps_conventions`), so that both codes integrate the same equations; the
//! differences below are those of jam's own law (`--jam-law` of the `lammps_compare` binary), which the
//! comparison then measures:
//! LAMMPS caps `|f_t|` at μ times the total normal force (damping included), jam at μ times the
//! elastic one; LAMMPS projects the tangential history onto the tangent plane without keeping
//! its magnitude; LAMMPS's relative velocity has no affine part (`fix deform remap x` moves the
//! positions affinely but the contact velocities are the fluctuations only), which in isotropic
//! compression changes only the dashpot by `c ε̇ |l|`, but in triaxial shear also leaves the
//! affine tangential motion out of LAMMPS's tangential spring. Phase (a) is compared for
//! physics; phase (b) for speed (both codes' final stresses are printed).
//!
//! Owns: the protocol parameters, the jam side of the runs, the LAMMPS input text, the parser of
//! LAMMPS's log and the agreement checks. May not touch: the engine's state beyond its public
//! API; it never runs an external program (the `lammps_compare` binary does).

use jam::engine::bench_hooks::dashpot_term;
use jam::engine::record::Record;
use jam::engine::sample::{generate, Packing, Psd};
use jam::engine::{
    CellControl, Conventions, Damping, Engine, EngineError, EngineParams, Material, TimeStep,
};
use jam::math::Matrix;
use std::fmt::Write as _;
use std::time::Instant;

/// Material density of the sand grains (kg/m³).
pub const GRAIN_DENSITY_KG_PER_M3: f64 = 2650.0;

/// The protocol's numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareConfig {
    /// Number of spheres N.
    pub n: usize,
    /// Seed of the sample generation.
    pub seed: u64,
    /// Initial solid fraction φ0.
    pub phi0: f64,
    /// Normal stiffness k_n (N/m).
    pub kn_n_per_m: f64,
    /// Tangential stiffness k_s = LAMMPS k_t (N/m).
    pub ks_n_per_m: f64,
    /// Coulomb friction μ.
    pub friction: f64,
    /// Normal restitution of two smallest spheres, which fixes γ_n.
    pub restitution_min_pair: f64,
    /// Time step as a fraction of `sqrt(m_min / k_n)`.
    pub dt_fraction: f64,
    /// Skin as a fraction of the smallest diameter.
    pub skin_fraction: f64,
    /// Compression: true strain per step and axis, `ε̇ Δt`.
    pub compress_strain_per_step: f64,
    /// Compression stops at the first record with `p̃ = p d50 / k_n` at or above this, once a
    /// record has been below `unjammed_reduced_pressure` (the start, affinely compressing a
    /// packing at rest, is an impact whose transient pressure is not a jammed state).
    pub target_reduced_pressure: f64,
    /// Below this p̃ a record is unjammed (a flowing granular gas: its pressure is the
    /// rate-dependent pressure of the flow, ∝ ε̇²).
    pub unjammed_reduced_pressure: f64,
    /// The jamming point φ_J is where p̃ first reaches this after the last unjammed record.
    pub jamming_reduced_pressure: f64,
    /// Compression gives up after this many steps.
    pub max_compress_steps: u64,
    /// Shear: axial true strain per step, `ε̇_zz Δt`.
    pub shear_strain_per_step: f64,
    /// Shear: number of steps.
    pub shear_steps: u64,
    /// A record (LAMMPS: a thermo line; jam: the same observables, or a full
    /// `Engine::record_into` with [`CompareConfig::full_record`]) every this many steps.
    pub record_every: u64,
    /// jam takes a full record (`Engine::record_into`: every particle and contact in the
    /// packing's order, what a `.jam` run's criteria read) at each record, and its dashpot
    /// stress from it. Without it (the default) a record computes what LAMMPS's thermo line
    /// does: φ and the pair stress, elastic (from the force pass's sums) plus dashpot
    /// ([`dashpot_stress_of_engine_pa`], the same terms as [`dashpot_stress_pa`] in the
    /// store's order). The trajectory is the same either way; only the cost of a record and
    /// the round-off of the dashpot stress's sum differ.
    pub full_record: bool,
    /// jam runs LAMMPS's conventions of the law ([`jam::engine::Conventions::Lammps`]): the same
    /// physics in both codes. With jam's own law the known differences below remain.
    pub lammps_conventions: bool,
}

impl CompareConfig {
    /// The comparison: 10,000 spheres from φ0 = 0.55, μ = 0.25, through jamming to
    /// p̃ = 1e-4, then 10,000 steps of constant-volume triaxial shear.
    pub fn full() -> CompareConfig {
        CompareConfig {
            n: 10_000,
            seed: 1,
            phi0: 0.55,
            kn_n_per_m: 1.0e5,
            ks_n_per_m: 0.5e5,
            friction: 0.25,
            restitution_min_pair: 0.8,
            dt_fraction: 0.1,
            skin_fraction: 0.3,
            compress_strain_per_step: 1.0e-6,
            target_reduced_pressure: 1.0e-4,
            unjammed_reduced_pressure: 1.0e-5,
            jamming_reduced_pressure: 2.0e-5,
            max_compress_steps: 200_000,
            shear_strain_per_step: 1.0e-6,
            shear_steps: 10_000,
            record_every: 20,
            lammps_conventions: true,
            full_record: false,
        }
    }

    /// The pressure (Pa) of a reduced pressure `p̃ = p d50 / k_n`.
    pub fn pressure_pa(&self, reduced: f64, d50_m: f64) -> f64 {
        reduced * self.kn_n_per_m / d50_m
    }

    /// φ_J of a compression series: φ where its jamming branch ([`jamming_branch`]) first
    /// reaches the jamming level `jamming_reduced_pressure`.
    pub fn jamming_point(&self, d50_m: f64, series: &[Point]) -> Option<f64> {
        let branch = jamming_branch(
            series,
            self.pressure_pa(self.unjammed_reduced_pressure, d50_m),
        );
        fraction_at_pressure(
            branch,
            self.pressure_pa(self.jamming_reduced_pressure, d50_m),
        )
    }

    /// A CI smoke: 1,000 spheres (a cell wide enough for 4 largest diameters when jammed), a
    /// compression 5 times faster (a dense flow more than a jamming), a fast compression (a few thousand steps) and 500 shear steps.
    pub fn smoke() -> CompareConfig {
        CompareConfig {
            n: 1000,
            compress_strain_per_step: 5.0e-6,
            // Ten times faster than the full run: the flow's pressure is 25 times larger.
            unjammed_reduced_pressure: 5.0e-5,
            jamming_reduced_pressure: 6.0e-5,
            max_compress_steps: 20_000,
            shear_strain_per_step: 5.0e-6,
            shear_steps: 500,
            record_every: 10,
            ..CompareConfig::full()
        }
    }
}

/// Everything both codes are given.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The initial packing (written to LAMMPS as a data file).
    pub packing: Packing,
    /// Mass median diameter d50 of the PSD (m), for `p̃ = p d50 / k_n`.
    pub d50_m: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Skin (m): jam's `skin_fraction · d_min`, LAMMPS's `neighbor` distance.
    pub skin_m: f64,
    /// Dashpot per unit effective mass γ_n (1/s).
    pub gamma_n_per_s: f64,
    /// The contact material.
    pub material: Material,
    /// The protocol.
    pub config: CompareConfig,
}

/// Generates the packing and resolves Δt, the skin and γ_n.
pub fn setup(config: &CompareConfig, psd: &Psd) -> Result<Setup, EngineError> {
    let e = |m: String| EngineError::InvalidInput(m);
    if !(config.restitution_min_pair > 0.0 && config.restitution_min_pair <= 1.0) {
        return Err(e(format!(
            "restitution must be in (0, 1], got {}",
            config.restitution_min_pair
        )));
    }
    if config.record_every == 0 {
        return Err(e("the record interval must be at least 1 step".into()));
    }
    let packing = generate(
        config.n,
        psd,
        GRAIN_DENSITY_KG_PER_M3,
        config.phi0,
        config.seed,
    )
    .map_err(|x| e(x.to_string()))?;
    let r_min = packing.radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let m_min = GRAIN_DENSITY_KG_PER_M3 * 4.0 / 3.0 * std::f64::consts::PI * r_min.powi(3);
    let kn = config.kn_n_per_m;
    let dt_s = config.dt_fraction * (m_min / kn).sqrt();
    // m_eff ẍ + m_eff γ ẋ + k_n x = 0: ζ = γ / 2ω0 and e = exp(−π ζ / sqrt(1 − ζ²)).
    let ln_e = config.restitution_min_pair.ln();
    let omega0 = (kn / (0.5 * m_min)).sqrt();
    let gamma_n_per_s = -2.0 * ln_e * omega0 / (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt();
    Ok(Setup {
        d50_m: psd.d50_by_mass(),
        dt_s,
        skin_m: config.skin_fraction * 2.0 * r_min,
        gamma_n_per_s,
        material: Material {
            kn_n_per_m: kn,
            ks_n_per_m: config.ks_n_per_m,
            friction: config.friction,
        },
        packing,
        config: config.clone(),
    })
}

/// One record of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Step since the start of the phase's run (LAMMPS: of the whole input).
    pub step: u64,
    /// Solid fraction φ.
    pub phi: f64,
    /// Mean pair stress p (Pa), compression positive, in LAMMPS's definition (`compute
    /// pressure NULL pair`: the virial of the whole pair force, elastic and dashpot). For jam:
    /// its elastic contact stress plus [`dashpot_stress_pa`].
    pub p_pa: f64,
    /// Deviator `q = σ_zz − (σ_xx + σ_yy)/2` of the same stress (Pa).
    pub q_pa: f64,
    /// The dashpot's part of `p_pa` (Pa); jam only (LAMMPS's log does not separate it: NaN).
    pub p_dashpot_pa: f64,
}

/// One phase of one run: steps, wall time and the records.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    /// Steps run.
    pub steps: u64,
    /// Wall time of the steps and records (s).
    pub wall_s: f64,
    /// Neighbour-list builds during the phase.
    pub neighbor_builds: u64,
    /// jam: the listed pairs its force passes read (the reach ladder's, `contact::store`),
    /// summed over the phase's steps, over the listed pairs summed likewise; `None` for
    /// LAMMPS, which reads every listed pair.
    pub pairs_read_fraction: Option<f64>,
    /// The records, the phase's first state included.
    pub series: Vec<Point>,
}

impl Phase {
    /// Particle-steps per second.
    pub fn rate(&self, n: usize) -> f64 {
        n as f64 * self.steps as f64 / self.wall_s
    }
}

/// The pairs a phase's force passes read and the pairs listed, summed over its steps.
#[derive(Default)]
struct PairsRead {
    read: u64,
    listed: u64,
}

impl PairsRead {
    fn add(&mut self, e: &Engine) {
        let listed = e.n_candidate_pairs();
        self.read += e.n_pairs_read().unwrap_or(listed) as u64;
        self.listed += listed as u64;
    }

    fn fraction(&self) -> Option<f64> {
        (self.listed > 0).then(|| self.read as f64 / self.listed as f64)
    }
}

/// The jam side of the protocol with one thread count.
#[derive(Clone, Debug, PartialEq)]
pub struct JamRun {
    /// Threads of the run's rayon pool.
    pub threads: usize,
    /// Phase (a).
    pub compress: Phase,
    /// Whether the compression reached the target pressure.
    pub reached_target: bool,
    /// Phase (b).
    pub shear: Phase,
    /// FNV-1a hash of the bits of every final position, velocity and spin: equal hashes
    /// mean (to hash collisions) bit-identical runs.
    pub fingerprint: u64,
}

/// Runs the jam side: compression to the target (or exactly `compress_steps` steps, to repeat
/// a run), then the shear, in a pool of `threads` threads.
pub fn run_jam(
    setup: &Setup,
    threads: usize,
    compress_steps: Option<u64>,
) -> Result<JamRun, EngineError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|x| EngineError::InvalidInput(format!("cannot start {threads} threads: {x}")))?;
    pool.install(|| run_jam_here(setup, threads, compress_steps))
}

/// The normal dashpot's part of the pair stress at a record, `(1/V) Σ_c f_v^c ⊗ l^c` over the
/// touching contacts, with the dashpot force on j `f_v = −m_eff γ_n (v_rel · n̂) n̂`,
/// `m_eff = m_i m_j / (m_i + m_j)`, `n̂ = l/|l|` and `v_rel = v_j − v_i` (+ `L l` where
/// `affine`: jam's own law; LAMMPS's conventions leave the affine part out). Compression
/// positive: an approaching pair (`v_rel · n̂ < 0`) adds a positive `f_v · l`. This is what
/// LAMMPS's `compute pressure NULL pair` counts beside the elastic stress jam reports.
/// The velocities are the record's settled ones (the force pass used the half-step ones,
/// `Δt F / 2m` from them).
pub fn dashpot_stress_pa(record: &Record, gamma_n_per_s: f64, affine: bool) -> Matrix {
    let mut s = Matrix::zeros();
    for c in &record.contacts {
        let (i, j) = (c.i as usize, c.j as usize);
        let v_rel = record.velocities[j] - record.velocities[i];
        s += dashpot_term(
            c.branch,
            v_rel,
            (record.masses[i], record.masses[j]),
            gamma_n_per_s,
            affine.then_some(&record.velocity_gradient),
        );
    }
    s / record.volume_m3()
}

/// [`dashpot_stress_pa`] from the engine's own arrays, without a record: the same terms (each
/// to the bit: a pair the record lists the other way round flips both `f_v` and `l`), summed
/// over the touching contacts in the store's order instead of the packing's `(i, j)` order, so
/// the sum agrees with the record's to round-off. Reads the contacts front to back and their
/// particles near each other (the store is in the particles' spatial order): what LAMMPS's
/// `compute pressure NULL pair` costs at a thermo line, where a full record reads every
/// particle and contact out of order. The engine must be settled.
pub fn dashpot_stress_of_engine_pa(e: &Engine, gamma_n_per_s: f64, affine: bool) -> Matrix {
    e.dashpot_stress_pa(gamma_n_per_s, affine)
}

/// A point of jam's series: the elastic contact stress plus the dashpot's, as LAMMPS measures
/// it. With `full` a full record is taken into `record` (a `.jam` run's cost at a record) and
/// the dashpot's stress summed from it; without, from the engine (LAMMPS's cost).
fn observe(e: &Engine, full: bool, record: &mut Record, gamma_n_per_s: f64, affine: bool) -> Point {
    let o = e.observables();
    let d = if full {
        e.record_into(record);
        dashpot_stress_pa(record, gamma_n_per_s, affine)
    } else {
        dashpot_stress_of_engine_pa(e, gamma_n_per_s, affine)
    };
    let s = o.stress_pa + d;
    Point {
        step: o.step,
        phi: o.phi,
        p_pa: s.trace() / 3.0,
        q_pa: s[(2, 2)] - 0.5 * (s[(0, 0)] + s[(1, 1)]),
        p_dashpot_pa: d.trace() / 3.0,
    }
}

/// jam at the start of phase (a): the packing, the law and the damping of the setup, under the
/// isotropic compression. Both phases are strain-controlled and read the stress at their
/// records alone, so the passes between leave the elastic sums to them (LAMMPS, too, sums its
/// virial on the steps of a thermo line).
pub fn compression_engine(setup: &Setup) -> Result<Engine, EngineError> {
    let c = &setup.config;
    let params = EngineParams {
        time_step: TimeStep::Fixed(setup.dt_s),
        damping: Damping::default(),
        skin_fraction: c.skin_fraction,
        ..EngineParams::default()
    };
    let mut e = Engine::new(&setup.packing, setup.material, params)?;
    e.set_elastic_sums_every_step(false);
    e.set_contact_dashpot_rate(Some(setup.gamma_n_per_s))?;
    if c.lammps_conventions {
        e.set_conventions(Conventions::Lammps);
    }
    e.set_control(CellControl::isotropic_strain_rate(
        c.compress_strain_per_step / setup.dt_s,
    ))?;
    Ok(e)
}

fn run_jam_here(
    setup: &Setup,
    threads: usize,
    compress_steps: Option<u64>,
) -> Result<JamRun, EngineError> {
    let mut e = compression_engine(setup)?;
    // One record's memory, refilled at each record.
    let mut record = Record::empty();
    let (compress, reached_target) = compress_phase(&mut e, setup, &mut record, compress_steps)?;
    let shear = shear_phase(&mut e, setup, &mut record)?;
    Ok(JamRun {
        threads,
        compress,
        reached_target,
        shear,
        fingerprint: fingerprint(&e.record()),
    })
}

/// Phase (a) on `e`: until the target pressure after an unjammed record (or `compress_steps`
/// exactly, when given). Returns the phase and whether it reached the target.
fn compress_phase(
    e: &mut Engine,
    setup: &Setup,
    record: &mut Record,
    compress_steps: Option<u64>,
) -> Result<(Phase, bool), EngineError> {
    let c = &setup.config;
    let p_target = c.pressure_pa(c.target_reduced_pressure, setup.d50_m);
    let p_unjammed = c.pressure_pa(c.unjammed_reduced_pressure, setup.d50_m);
    let (gamma, affine) = (setup.gamma_n_per_s, !c.lammps_conventions);
    let mut was_unjammed = false;
    let full = c.full_record;
    let mut series = vec![observe(e, full, record, gamma, affine)];
    let builds0 = e.neighbor_builds();
    let mut reached_target = false;
    let max = compress_steps.unwrap_or(c.max_compress_steps);
    let t = Instant::now();
    let mut steps = 0;
    let mut read = PairsRead::default();
    while steps < max {
        // The second half kick waits for the next step's pass unless a record follows.
        if let Err(x) = e.advance() {
            if std::env::var_os("JAM_COMPARE_DEBUG").is_some() {
                for p in &series {
                    eprintln!(
                        "{} {} {:e}",
                        p.step,
                        p.phi,
                        p.p_pa * setup.d50_m / c.kn_n_per_m
                    );
                }
            }
            return Err(x);
        }
        steps += 1;
        read.add(e);
        if steps % c.record_every == 0 || steps == max {
            e.settle()?;
            let pt = observe(e, full, record, gamma, affine);
            series.push(pt);
            was_unjammed |= pt.p_pa < p_unjammed;
            if was_unjammed && pt.p_pa >= p_target {
                reached_target = true;
                if compress_steps.is_none() {
                    break;
                }
            }
        }
    }
    let compress = Phase {
        steps,
        wall_s: t.elapsed().as_secs_f64(),
        neighbor_builds: e.neighbor_builds() - builds0,
        pairs_read_fraction: read.fraction(),
        series,
    };
    Ok((compress, reached_target))
}

/// Phase (b) on `e`, where phase (a) left it: the constant-volume triaxial shear.
fn shear_phase(e: &mut Engine, setup: &Setup, record: &mut Record) -> Result<Phase, EngineError> {
    let c = &setup.config;
    let (gamma, affine, full) = (setup.gamma_n_per_s, !c.lammps_conventions, c.full_record);
    e.set_control(CellControl::constant_volume_triaxial(
        c.shear_strain_per_step / setup.dt_s,
    ))?;
    let builds0 = e.neighbor_builds();
    let mut series = vec![observe(e, full, record, gamma, affine)];
    let t = Instant::now();
    let mut read = PairsRead::default();
    for k in 1..=c.shear_steps {
        e.advance()?;
        read.add(e);
        if k % c.record_every == 0 || k == c.shear_steps {
            e.settle()?;
            series.push(observe(e, full, record, gamma, affine));
        }
    }
    Ok(Phase {
        steps: c.shear_steps,
        wall_s: t.elapsed().as_secs_f64(),
        neighbor_builds: e.neighbor_builds() - builds0,
        pairs_read_fraction: read.fraction(),
        series,
    })
}

/// FNV-1a of a record's positions, velocities and spins: the final state, bit for bit.
fn fingerprint(r: &Record) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in r.positions.iter().chain(&r.velocities).chain(&r.spins) {
        for x in v.iter() {
            for b in x.to_bits().to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// LAMMPS's model of a jam run: pair `gran/hooke/history`, the neighbour skin and the time
/// step. [`LammpsModel::input_head`] writes the lines from `units` to `timestep` that every
/// LAMMPS input of jam's benchmarks shares (this module's protocol and the instruction count of
/// `bench/instructions-vs-lammps.sh`, through [`crate::workload::profile_lammps_input`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LammpsModel {
    /// Normal stiffness k_n (N/m).
    pub kn_n_per_m: f64,
    /// Tangential stiffness k_t (N/m).
    pub kt_n_per_m: f64,
    /// Normal dashpot per unit effective mass γ_n (1/s): LAMMPS's `c = m_eff γ_n`.
    pub gamma_n_per_s: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Neighbour skin (m): LAMMPS's `neighbor` distance.
    pub skin_m: f64,
    /// Time step Δt (s).
    pub dt_s: f64,
}

impl LammpsModel {
    /// The model of this module's protocol.
    pub fn of_setup(setup: &Setup) -> LammpsModel {
        LammpsModel {
            kn_n_per_m: setup.config.kn_n_per_m,
            kt_n_per_m: setup.config.ks_n_per_m,
            gamma_n_per_s: setup.gamma_n_per_s,
            friction: setup.config.friction,
            skin_m: setup.skin_m,
            dt_s: setup.dt_s,
        }
    }

    /// The input from `units` to `timestep`: sphere atoms read from `data_file` (written by
    /// [`jam::engine::sample::write_lammps_data`]) in a periodic cell, the contact law, a neighbour
    /// list checked every step, and `nve/sphere` with Δt. Numbers are written in Rust's
    /// shortest round-trip form, so LAMMPS reads jam's values to the last bit.
    pub fn input_head(&self, data_file: &str) -> String {
        format!(
            "units si
atom_style sphere
boundary p p p
comm_modify vel yes
read_data {data_file}
pair_style gran/hooke/history {kn:e} {kt:e} {gn:e} 0.0 {mu} 0
pair_coeff * *
neighbor {skin:e} bin
neigh_modify delay 0 every 1 check yes
fix integrate all nve/sphere
timestep {dt:e}
",
            kn = self.kn_n_per_m,
            kt = self.kt_n_per_m,
            gn = self.gamma_n_per_s,
            mu = self.friction,
            skin = self.skin_m,
            dt = self.dt_s,
        )
    }
}

/// The LAMMPS input of the same protocol: `compress_steps` steps of compression (the number
/// jam needed), then the shear. `data_file` is the packing written by
/// [`jam::engine::sample::write_lammps_data`]. Thermo lines are `step φ p p_xx p_yy p_zz` with the
/// pressure of the pair virial only.
pub fn lammps_input(setup: &Setup, compress_steps: u64, data_file: &str) -> String {
    let c = &setup.config;
    let rate = c.compress_strain_per_step / setup.dt_s;
    let shear_rate = c.shear_strain_per_step / setup.dt_s;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# jam lammps_compare: N = {}, written by jam::engine::lammps_compare::lammps_input",
        setup.packing.radii.len()
    );
    s.push_str(&LammpsModel::of_setup(setup).input_head(data_file));
    let _ = write!(
        s,
        "compute pp all pressure NULL pair
compute rad all property/atom radius
variable vp atom 4.0/3.0*PI*c_rad^3
compute vs all reduce sum v_vp
variable phi equal c_vs/vol
thermo_style custom step v_phi c_pp c_pp[1] c_pp[2] c_pp[3]
thermo_modify norm no format float %.12g
thermo {every}
print \"jam-compare: phase compress\"
fix squeeze all deform 1 x trate {mrate:e} y trate {mrate:e} z trate {mrate:e} remap x
run {compress_steps}
unfix squeeze
print \"jam-compare: phase shear\"
fix shear all deform 1 x volume y volume z trate {mshear:e} remap x
run {shear_steps}
",
        every = c.record_every,
        mrate = -rate,
        mshear = -shear_rate,
        shear_steps = c.shear_steps,
    );
    s
}

/// Reads the phases of a LAMMPS log of [`lammps_input`]: thermo lines, `Loop time` and
/// `Neighbor list builds` of each run, in order (compression, shear).
pub fn parse_lammps_log(text: &str) -> Result<Vec<Phase>, String> {
    let mut phases = Vec::new();
    let mut series: Option<Vec<Point>> = None;
    let mut current: Option<Phase> = None;
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("Step ") {
            series = Some(Vec::new());
            continue;
        }
        if let Some(rest) = t.strip_prefix("Loop time of ") {
            // "Loop time of T on P procs for S steps with N atoms"
            let w: Vec<&str> = rest.split_whitespace().collect();
            let wall_s: f64 = w
                .first()
                .and_then(|x| x.parse().ok())
                .ok_or(format!("cannot read the loop time in `{t}`"))?;
            let steps: u64 = w
                .get(5)
                .and_then(|x| x.parse().ok())
                .ok_or(format!("cannot read the step count in `{t}`"))?;
            if let Some(p) = current.take() {
                phases.push(p);
            }
            current = Some(Phase {
                steps,
                wall_s,
                neighbor_builds: 0,
                pairs_read_fraction: None,
                series: series.take().unwrap_or_default(),
            });
            continue;
        }
        if let Some(rest) = t.strip_prefix("Neighbor list builds =") {
            if let Some(p) = current.as_mut() {
                p.neighbor_builds = rest.trim().parse().unwrap_or(0);
            }
            continue;
        }
        if let Some(s) = series.as_mut() {
            let w: Vec<f64> = t
                .split_whitespace()
                .map(|x| x.parse::<f64>())
                .collect::<Result<_, _>>()
                .unwrap_or_default();
            if w.len() == 6 {
                s.push(Point {
                    step: w[0] as u64,
                    phi: w[1],
                    p_pa: w[2],
                    q_pa: w[5] - 0.5 * (w[3] + w[4]),
                    p_dashpot_pa: f64::NAN,
                });
            }
        }
    }
    if let Some(p) = current.take() {
        phases.push(p);
    }
    // The first run of the input is the compression: skip a `run 0` if there is one.
    phases.retain(|p| p.steps > 0);
    if phases.len() != 2 {
        return Err(format!(
            "expected two runs (compression, shear) in the LAMMPS log, found {}",
            phases.len()
        ));
    }
    Ok(phases)
}

/// The jamming branch of a compression series: from its last record below `p_unjammed_pa`
/// on (the whole series if none is below).
pub fn jamming_branch(series: &[Point], p_unjammed_pa: f64) -> &[Point] {
    match series.iter().rposition(|x| x.p_pa < p_unjammed_pa) {
        Some(k) => &series[k..],
        None => series,
    }
}

/// The solid fraction at which the pressure first reaches `p_pa` along a compression series,
/// interpolated linearly in `ln p` between the two records around it.
pub fn fraction_at_pressure(series: &[Point], p_pa: f64) -> Option<f64> {
    let k = series.iter().position(|x| x.p_pa >= p_pa)?;
    if k == 0 {
        return Some(series[0].phi);
    }
    let (a, b) = (series[k - 1], series[k]);
    if a.p_pa <= 0.0 {
        return Some(b.phi);
    }
    let w = (p_pa.ln() - a.p_pa.ln()) / (b.p_pa.ln() - a.p_pa.ln());
    Some(a.phi + w * (b.phi - a.phi))
}

/// The pressure at solid fraction `phi` along a compression series (φ rising), interpolated
/// linearly between the records around it.
pub fn pressure_at_fraction(series: &[Point], phi: f64) -> Option<f64> {
    let k = series.iter().position(|x| x.phi >= phi)?;
    if k == 0 {
        return None;
    }
    let (a, b) = (series[k - 1], series[k]);
    let w = (phi - a.phi) / (b.phi - a.phi);
    Some(a.p_pa + w * (b.p_pa - a.p_pa))
}

/// The slope `dp/dφ` (Pa per unit φ) of a jamming branch between `p_lo_pa` and `p_hi_pa`:
/// the least-squares line through its records from the first at or above `p_lo_pa` to the
/// last before one above `p_hi_pa` (at least three records, else `None`). It uses every
/// record of the band, so it scatters less from one realisation to the next than the
/// pressure at one φ, which a plateau or a jump of the branch moves.
pub fn jammed_slope(branch: &[Point], p_lo_pa: f64, p_hi_pa: f64) -> Option<f64> {
    let start = branch.iter().position(|x| x.p_pa >= p_lo_pa)?;
    let band: Vec<&Point> = branch[start..]
        .iter()
        .take_while(|x| x.p_pa <= p_hi_pa)
        .collect();
    if band.len() < 3 {
        return None;
    }
    let n = band.len() as f64;
    let (mx, my) = band
        .iter()
        .fold((0.0, 0.0), |(a, b), x| (a + x.phi / n, b + x.p_pa / n));
    let (sxy, sxx) = band.iter().fold((0.0, 0.0), |(a, b), x| {
        let dx = x.phi - mx;
        (a + dx * (x.p_pa - my), b + dx * dx)
    });
    (sxx > 0.0).then(|| sxy / sxx)
}

/// One line of the physics check.
#[derive(Clone, Debug, PartialEq)]
pub struct Agreement {
    /// What is compared.
    pub what: String,
    /// jam's value.
    pub jam: f64,
    /// LAMMPS's value.
    pub lammps: f64,
    /// The difference in the check's measure (absolute for φ, relative for p).
    pub difference: f64,
    /// The tolerance.
    pub tolerance: f64,
    /// The tolerance applies to an ensemble's mean ([`compare_ensemble`]), not to one
    /// realisation: the pressures of one packing's run scatter from one realisation of the
    /// dynamics to the next by more than the tolerance (the paired jam − LAMMPS differences
    /// of one packing: a standard deviation of 9 % for dp/dφ and 10–13 % for p at a given
    /// φ − φ_J over 40 seeds, `docs/performance.md`), so one run's difference is reported and
    /// not judged. The φ's are judged on one run: theirs scatter by 6e-4, a fifth of the
    /// tolerance.
    pub ensemble_only: bool,
}

impl Agreement {
    /// Whether the difference is within the tolerance (for an `ensemble_only` line: whether
    /// this one realisation happens to be).
    pub fn pass(&self) -> bool {
        self.difference.abs() <= self.tolerance
    }
}

/// The upper pressure level of the φ check, as a fraction of the target pressure.
pub const UPPER_LEVEL_OF_TARGET: f64 = 0.8;

/// Largest allowed difference of the solid fractions at a given pressure.
pub const PHI_TOLERANCE: f64 = 0.003;
/// Largest allowed relative difference of the pressures at a given φ in the jammed state.
pub const PRESSURE_TOLERANCE: f64 = 0.05;

/// Compares the jamming branches ([`jamming_branch`]) of two compression series: φ at the
/// jamming level (φ_J) and at [`UPPER_LEVEL_OF_TARGET`] of the target within [`PHI_TOLERANCE`],
/// and, for an ensemble's tolerance ([`Agreement::ensemble_only`]), the slope `dp/dφ` of the
/// jammed branch ([`jammed_slope`]) and p at three distances `φ − φ_J` (0.3, 0.6 and 0.9 of
/// jam's φ(upper level) − φ_J) above each code's φ_J, within [`PRESSURE_TOLERANCE`]. A series
/// that never reaches a level fails.
pub fn compare_compression(setup: &Setup, jam: &[Point], lammps: &[Point]) -> Vec<Agreement> {
    let c = &setup.config;
    let mut out = Vec::new();
    let p_of = |reduced: f64| c.pressure_pa(reduced, setup.d50_m);
    let jam = jamming_branch(jam, p_of(c.unjammed_reduced_pressure));
    let lammps = jamming_branch(lammps, p_of(c.unjammed_reduced_pressure));
    // The upper level is below the target: LAMMPS runs jam's step count, and its pressure at
    // the end may fall a little short of the target that stopped jam.
    let p_j = p_of(c.jamming_reduced_pressure);
    let p_t = p_of(c.target_reduced_pressure) * UPPER_LEVEL_OF_TARGET;
    for (name, p) in [("phi_J", p_j), ("phi at 0.8 x target", p_t)] {
        let a = fraction_at_pressure(jam, p).unwrap_or(f64::NAN);
        let b = fraction_at_pressure(lammps, p).unwrap_or(f64::NAN);
        out.push(Agreement {
            what: format!("{name} (p d50/kn = {:.1e})", p * setup.d50_m / c.kn_n_per_m),
            jam: a,
            lammps: b,
            difference: if (a - b).is_nan() {
                f64::INFINITY
            } else {
                a - b
            },
            tolerance: PHI_TOLERANCE,
            ensemble_only: false,
        });
    }
    // The jammed branch is narrow (p̃ = 1e-4 lies a few 1e-4 in φ above jamming), so a shift of
    // the jamming point by a few 1e-4 — well within the statistics of one packing — changes p at a
    // fixed φ by tens of percent. The pressures are therefore compared at the same distance
    // φ − φ_J above each code's own jamming point.
    let a = jammed_slope(jam, p_j, p_t).unwrap_or(f64::NAN);
    let b = jammed_slope(lammps, p_j, p_t).unwrap_or(f64::NAN);
    let d = (a - b) / (0.5 * (a + b));
    out.push(Agreement {
        what: format!(
            "dp/dphi (Pa) from p d50/kn = {:.1e} to {:.1e}",
            c.jamming_reduced_pressure,
            c.target_reduced_pressure * UPPER_LEVEL_OF_TARGET
        ),
        jam: a,
        lammps: b,
        difference: if d.is_nan() { f64::INFINITY } else { d },
        tolerance: PRESSURE_TOLERANCE,
        ensemble_only: true,
    });
    let j0 = fraction_at_pressure(jam, p_j).unwrap_or(f64::NAN);
    let l0 = fraction_at_pressure(lammps, p_j).unwrap_or(f64::NAN);
    let j1 = fraction_at_pressure(jam, p_t).unwrap_or(f64::NAN);
    for k in [1.0, 2.0, 3.0] {
        let dphi = 0.3 * k * (j1 - j0);
        let a = pressure_at_fraction(jam, j0 + dphi).unwrap_or(f64::NAN);
        let b = pressure_at_fraction(lammps, l0 + dphi).unwrap_or(f64::NAN);
        let d = (a - b) / (0.5 * (a + b));
        out.push(Agreement {
            what: format!("p (Pa) at phi - phi_J = {dphi:.3e}"),
            jam: a,
            lammps: b,
            difference: if d.is_nan() { f64::INFINITY } else { d },
            tolerance: PRESSURE_TOLERANCE,
            ensemble_only: true,
        });
    }
    out
}

/// One check of an ensemble comparison: the mean and standard error of the mean of a quantity
/// over the seeds, for each code.
#[derive(Clone, Debug, PartialEq)]
pub struct EnsembleCheck {
    /// What is compared.
    pub what: String,
    /// jam's mean and standard error of the mean.
    pub jam: (f64, f64),
    /// LAMMPS's mean and standard error of the mean.
    pub lammps: (f64, f64),
    /// Mean of the per-seed differences jam − LAMMPS over the seeds where both codes reach
    /// the level (absolute for φ; for p and dp/dφ relative to the mean of both codes over
    /// those seeds).
    pub difference: f64,
    /// Standard error of that mean (of the paired differences).
    pub difference_se: f64,
    /// The tolerance.
    pub tolerance: f64,
}

impl EnsembleCheck {
    /// Whether the difference of the means is within the tolerance.
    pub fn pass(&self) -> bool {
        self.difference.abs() <= self.tolerance
    }
}

/// Mean and standard error of the mean (sample standard deviation / √n; 0 for one value).
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, 0.0);
    }
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Compares the compressions of an ensemble of seeds, one `(jam, LAMMPS)` pair of series per
/// seed: φ_J (φ at `p d50/k_n` = the jamming level) of each code, the slope `dp/dφ` of the
/// jammed branch ([`jammed_slope`], from the jamming level to [`UPPER_LEVEL_OF_TARGET`] of the
/// target), and p at the distances `dphi` above each run's own φ_J (the same distances for
/// every seed). Each code's mean is over the seeds where it reaches the level. The difference
/// is the mean of the per-seed differences over the seeds where both do, with its standard
/// error: both codes start each seed from the same packing, so a pair shares what that
/// packing decides, and the paired error is the one that tells the codes apart.
pub fn compare_ensemble(
    config: &CompareConfig,
    d50_m: f64,
    runs: &[(Vec<Point>, Vec<Point>)],
    dphi: &[f64],
) -> Vec<EnsembleCheck> {
    let p_of = |reduced: f64| config.pressure_pa(reduced, d50_m);
    let p_j = p_of(config.jamming_reduced_pressure);
    let p_t = p_of(config.target_reduced_pressure) * UPPER_LEVEL_OF_TARGET;
    let u = p_of(config.unjammed_reduced_pressure);
    let branches: Vec<(&[Point], &[Point])> = runs
        .iter()
        .map(|(a, b)| (jamming_branch(a, u), jamming_branch(b, u)))
        .collect();
    let check =
        |what: String, f: &dyn Fn(&[Point]) -> Option<f64>, relative: bool, tolerance: f64| {
            let finite = |s: &[Point]| f(s).filter(|x| x.is_finite());
            let values: Vec<(Option<f64>, Option<f64>)> = branches
                .iter()
                .map(|(a, b)| (finite(a), finite(b)))
                .collect();
            let js: Vec<f64> = values.iter().filter_map(|v| v.0).collect();
            let ls: Vec<f64> = values.iter().filter_map(|v| v.1).collect();
            let pairs: Vec<(f64, f64)> = values.iter().filter_map(|v| Some((v.0?, v.1?))).collect();
            let n = pairs.len() as f64;
            let scale = if relative {
                pairs.iter().map(|(a, b)| 0.5 * (a + b)).sum::<f64>() / n
            } else {
                1.0
            };
            let diffs: Vec<f64> = pairs.iter().map(|(a, b)| (a - b) / scale).collect();
            let (difference, difference_se) = mean_se(&diffs);
            EnsembleCheck {
                what: format!(
                    "{what}, {} + {} runs, {} pairs",
                    js.len(),
                    ls.len(),
                    pairs.len()
                ),
                jam: mean_se(&js),
                lammps: mean_se(&ls),
                difference,
                difference_se,
                tolerance,
            }
        };
    let phi_j = |s: &[Point]| fraction_at_pressure(s, p_j);
    let mut out = vec![
        check(
            format!("phi_J (p d50/kn = {:.1e})", config.jamming_reduced_pressure),
            &phi_j,
            false,
            PHI_TOLERANCE,
        ),
        check(
            format!(
                "dp/dphi (Pa) from p d50/kn = {:.1e} to {:.1e}",
                config.jamming_reduced_pressure,
                config.target_reduced_pressure * UPPER_LEVEL_OF_TARGET
            ),
            &|s: &[Point]| jammed_slope(s, p_j, p_t),
            true,
            PRESSURE_TOLERANCE,
        ),
    ];
    for &d in dphi {
        out.push(check(
            format!("p (Pa) at phi - phi_J = {d:.3e}"),
            &|s: &[Point]| phi_j(s).and_then(|f| pressure_at_fraction(s, f + d)),
            true,
            PRESSURE_TOLERANCE,
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use jam::math::Vector;

    fn pt(step: u64, phi: f64, p_pa: f64) -> Point {
        Point {
            step,
            phi,
            p_pa,
            q_pa: 0.0,
            p_dashpot_pa: 0.0,
        }
    }

    #[test]
    fn fraction_at_pressure_interpolates_in_log_p() {
        let s = [pt(0, 0.60, 0.0), pt(1, 0.62, 10.0), pt(2, 0.63, 1000.0)];
        // ln 100 is halfway between ln 10 and ln 1000.
        assert!((fraction_at_pressure(&s, 100.0).unwrap() - 0.625).abs() < 1e-12);
        // From a zero pressure the first record above is taken.
        assert_eq!(fraction_at_pressure(&s, 5.0), Some(0.62));
        assert_eq!(fraction_at_pressure(&s, 2000.0), None);
        assert!((pressure_at_fraction(&s, 0.625).unwrap() - 505.0).abs() < 1e-9);
    }

    #[test]
    fn lammps_log_phases_are_read_with_their_thermo_lines() {
        let log = "LAMMPS (29 Sep 2021)
Step v_phi c_pp c_pp[1] c_pp[2] c_pp[3] 
       0   0.55 0 0 0 0 
Loop time of 0.001 on 1 procs for 0 steps with 2 atoms
jam-compare: phase compress
   Step v_phi c_pp c_pp[1] c_pp[2] c_pp[3] 
       0   0.55 0 0 0 0 
     100   0.56 2 1 2 3 
Loop time of 1.5 on 1 procs for 100 steps with 2 atoms
Neighbor list builds = 7
jam-compare: phase shear
Step v_phi c_pp c_pp[1] c_pp[2] c_pp[3]
     100   0.56 2 1 2 3
     150   0.56 3 2 2 5
Loop time of 0.5 on 1 procs for 50 steps with 2 atoms
Neighbor list builds = 2
";
        let p = parse_lammps_log(log).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(
            (p[0].steps, p[0].wall_s, p[0].neighbor_builds),
            (100, 1.5, 7)
        );
        assert_eq!(p[0].series.len(), 2);
        // q = p_zz − (p_xx + p_yy)/2 = 3 − 1.5.
        assert_eq!(p[0].series[1].q_pa, 1.5);
        let last = p[1].series[1];
        let want = pt(150, 0.56, 3.0).with_q(3.0);
        assert_eq!(
            (last.step, last.phi, last.p_pa, last.q_pa),
            (want.step, want.phi, want.p_pa, want.q_pa)
        );
        assert!(
            last.p_dashpot_pa.is_nan(),
            "LAMMPS's log does not separate the dashpot"
        );
        assert!(parse_lammps_log("Step v_phi\n").is_err());
    }

    impl Point {
        fn with_q(mut self, q: f64) -> Point {
            self.q_pa = q;
            self
        }
    }

    /// Two seeds, each code's p(φ) exponential through its own jamming point φ_c (ln p linear
    /// in φ, as `fraction_at_pressure` interpolates): jam's with rates 300 and 400 per unit φ,
    /// LAMMPS's 300 both times, jamming points 0.600/0.610 and 0.602/0.608. The means, their
    /// standard errors (two values: half their difference) and p at 2e-3 above each own φ_J
    /// (p_J e^{2e-3 s}) come out as computed by hand.
    #[test]
    fn ensemble_compares_means_at_the_same_distance_above_each_jamming_point() {
        let cfg = CompareConfig::full();
        let d50 = 1.0;
        let p_j = cfg.jamming_reduced_pressure * cfg.kn_n_per_m / d50;
        let branch = |phi_c: f64, rate: f64| -> Vec<Point> {
            (0..400)
                .map(|k| {
                    let phi = phi_c - 0.02 + k as f64 * 1e-4;
                    pt(k, phi, p_j * (rate * (phi - phi_c)).exp())
                })
                .collect()
        };
        let runs = vec![
            (branch(0.600, 300.0), branch(0.602, 300.0)),
            (branch(0.610, 400.0), branch(0.608, 300.0)),
        ];
        let d = 2e-3;
        let checks = compare_ensemble(&cfg, d50, &runs, &[d]);
        assert!((checks[0].jam.0 - 0.605).abs() < 1e-9, "{:?}", checks[0]);
        assert!((checks[0].lammps.0 - 0.605).abs() < 1e-9);
        assert!((checks[0].jam.1 - 0.005).abs() < 1e-9);
        assert!((checks[0].lammps.1 - 0.003).abs() < 1e-9);
        assert!(checks[0].difference.abs() < 1e-9 && checks[0].pass());
        // Paired: the per-seed differences are −0.002 and +0.002, their mean's error 0.002.
        assert!(
            (checks[0].difference_se - 0.002).abs() < 1e-9,
            "{:?}",
            checks[0]
        );
        // p at φ_J + d (linear interpolation between records 1e-4 apart: 1e-5 relative).
        let jm = 0.5 * p_j * ((300.0 * d).exp() + (400.0 * d).exp());
        let lm = p_j * (300.0 * d).exp();
        assert!((checks[2].jam.0 / jm - 1.0).abs() < 1e-4, "{:?}", checks[2]);
        assert!((checks[2].lammps.0 / lm - 1.0).abs() < 1e-4);
        assert!(checks[2].lammps.1 < 1e-4 * lm);
        let rel = (jm - lm) / (0.5 * (jm + lm));
        assert!((checks[2].difference - rel).abs() < 1e-4);
        assert!(!checks[2].pass(), "a {rel:.3} difference is beyond 5 %");
    }

    /// A straight jammed branch `p = p_J + K (φ − φ_c)` gives back K exactly, whatever lies
    /// outside the band (here a flowing start and a jump above it); two seeds with K = 1e6
    /// and 1.1e6 against LAMMPS's 1e6 both times differ by 0.05/1.025 in the mean slope.
    #[test]
    fn jammed_slope_is_the_least_squares_line_of_the_band() {
        let cfg = CompareConfig::full();
        let d50 = 1.0;
        let p_j = cfg.jamming_reduced_pressure * cfg.kn_n_per_m / d50;
        let p_t = cfg.target_reduced_pressure * cfg.kn_n_per_m / d50 * UPPER_LEVEL_OF_TARGET;
        let branch = |phi_c: f64, k: f64| -> Vec<Point> {
            let mut s = vec![
                pt(0, phi_c - 0.01, 0.5 * p_j),
                pt(1, phi_c - 0.005, 0.9 * p_j),
            ];
            let mut phi = phi_c;
            let mut step = 2;
            while p_j + k * (phi - phi_c) <= p_t {
                s.push(pt(step, phi, p_j + k * (phi - phi_c)));
                phi += 1e-7;
                step += 1;
            }
            s.push(pt(step, phi, 10.0 * p_t));
            s
        };
        let a = branch(0.6, 1e6);
        let k = jammed_slope(&a, p_j, p_t).unwrap();
        assert!((k / 1e6 - 1.0).abs() < 1e-9, "{k}");
        assert_eq!(
            jammed_slope(&a[..3], p_j, p_t),
            None,
            "one record in the band"
        );
        let runs = vec![
            (branch(0.600, 1e6), branch(0.601, 1e6)),
            (branch(0.602, 1.1e6), branch(0.603, 1e6)),
        ];
        let checks = compare_ensemble(&cfg, d50, &runs, &[]);
        assert_eq!(checks.len(), 2);
        assert!(
            (checks[1].jam.0 / 1.05e6 - 1.0).abs() < 1e-9,
            "{:?}",
            checks[1]
        );
        assert!((checks[1].jam.1 / 0.05e6 - 1.0).abs() < 1e-9);
        assert!((checks[1].difference - 0.05 / 1.025).abs() < 1e-9);
        // The paired differences 0 and 0.1/1.025: their mean's error is half their spread.
        assert!((checks[1].difference_se - 0.05 / 1.025).abs() < 1e-9);
        assert!(checks[1].pass(), "a 4.9 % difference is within 5 %");
    }

    /// Two spheres of radius r = 1 mm, mass m, overlapping along z by δ and approaching at
    /// speed u (each at u/2): the dashpot pushes them apart with `m_eff γ_n u`, m_eff = m/2,
    /// and adds `m_eff γ_n u |l| / V` to σ_zz only, so p gains a third of it. Parting at the
    /// same speed gives the opposite; with the affine part, a cell compressing at rate ε̇ on z
    /// adds the approach `ε̇ |l|`.
    #[test]
    fn dashpot_stress_of_two_approaching_spheres() {
        let (r, delta, u, gamma) = (1e-3, 1e-6, 0.02, 300.0);
        let side = 0.01;
        let l = 2.0 * r - delta;
        let make = |sign: f64| Packing {
            cell: Matrix::identity() * side,
            positions: vec![
                Vector::new(0.005, 0.005, 0.005 - 0.5 * l),
                Vector::new(0.005, 0.005, 0.005 + 0.5 * l),
            ],
            radii: vec![r, r],
            density_kg_per_m3: vec![GRAIN_DENSITY_KG_PER_M3; 2],
            velocities: Some(vec![
                Vector::new(0.0, 0.0, sign * 0.5 * u),
                Vector::new(0.0, 0.0, -sign * 0.5 * u),
            ]),
        };
        let material = Material {
            kn_n_per_m: 1e5,
            ks_n_per_m: 5e4,
            friction: 0.25,
        };
        let m = GRAIN_DENSITY_KG_PER_M3 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let want = 0.5 * m * gamma * u * l / side.powi(3);
        for sign in [1.0, -1.0] {
            let e = Engine::new(&make(sign), material, EngineParams::default()).unwrap();
            let rec = e.record();
            assert_eq!(rec.contacts.len(), 1);
            let s = dashpot_stress_pa(&rec, gamma, false);
            assert!((s[(2, 2)] / (sign * want) - 1.0).abs() < 1e-12, "{s}");
            for (a, b) in [(0, 0), (1, 1), (0, 1), (0, 2), (1, 2), (2, 0)] {
                assert!(s[(a, b)].abs() < 1e-12 * want, "{s}");
            }
            assert!((s.trace() / 3.0 / (sign * want / 3.0) - 1.0).abs() < 1e-12);
        }
        // At rest (no fluctuation) in a cell compressing isotropically at ε̇: the affine
        // approach ε̇ |l| alone, and only with the affine part.
        let mut rec = Engine::new(&make(1.0), material, EngineParams::default())
            .unwrap()
            .record();
        let rate = 5.0;
        rec.velocities = vec![Vector::zeros(); 2];
        rec.velocity_gradient = Matrix::identity() * -rate;
        let s = dashpot_stress_pa(&rec, gamma, true);
        let want_affine = 0.5 * m * gamma * rate * l * l / side.powi(3);
        assert!(s[(0, 0)].abs() < 1e-12 * want_affine && s[(1, 1)].abs() < 1e-12 * want_affine);
        assert!((s[(2, 2)] / want_affine - 1.0).abs() < 1e-9, "{s}");
        assert_eq!(dashpot_stress_pa(&rec, gamma, false), Matrix::zeros());
    }
}
