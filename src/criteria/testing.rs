//! Hand-built records for tests and benchmarks (not part of the tool's API).
//!
//! Owns: turning particle centres, radii and a periodic cell into a [`Record`] exactly as the
//! engine's contract describes it — contacts of overlapping pairs found through the minimum
//! image (all images in small cells), linear-spring normal forces `f_n = k_n δ`, optional
//! tangential forces, contact-force resultants, Love–Weber and kinetic stress, energies — and
//! a few configurations with known answers (simple cubic, FCC, a relaxed random packing).
//! May not touch: anything outside tests and examples; the engine is not used.

use super::energy::{elastic_energy, kinetic_energy};
use super::stress_strain::love_weber_stress;
use crate::engine::record::{ContactRecord, Record};
use crate::math::{Image, Matrix, Vector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A configuration to build a record from.
#[derive(Clone, Debug)]
pub struct Config {
    /// Cell matrix H (columns are cell vectors), m.
    pub cell: Matrix,
    /// Continuous (unwrapped) centres, any periodic image (m): the record wraps them into the
    /// cell and keeps the wrap counters, so `x + H·wraps` gives these back.
    pub positions: Vec<Vector>,
    /// Radii (m).
    pub radii: Vec<f64>,
    /// Material density (kg/m³).
    pub density_kg_per_m3: f64,
    /// Normal stiffness (N/m).
    pub kn_n_per_m: f64,
    /// Tangential stiffness (N/m).
    pub ks_n_per_m: f64,
    /// Friction coefficient μ.
    pub friction: f64,
}

impl Config {
    /// A configuration with density 2500 kg/m³, `k_n = 1e5 N/m`, `k_s = k_n/2`, `μ = 0.5`.
    pub fn new(cell: Matrix, positions: Vec<Vector>, radii: Vec<f64>) -> Self {
        Self {
            cell,
            positions,
            radii,
            density_kg_per_m3: 2500.0,
            kn_n_per_m: 1e5,
            ks_n_per_m: 5e4,
            friction: 0.5,
        }
    }

    /// The same configuration deformed affinely by `F`: `H → F H`, `x → F x`.
    pub fn deformed(&self, f: &Matrix) -> Self {
        let mut out = self.clone();
        out.cell = f * self.cell;
        for x in &mut out.positions {
            *x = f * *x;
        }
        out
    }
}

/// A pair in contact: `(i, j, image, branch)` with `branch = x_j + H·image − x_i`.
pub type Pair = (u32, u32, Image, Vector);

fn v_of(m: Image) -> Vector {
    Vector::new(m[0] as f64, m[1] as f64, m[2] as f64)
}

/// All overlapping pairs (i < j, or i == j across a lexicographically positive image), sorted
/// by (i, j, image). Positions must be wrapped into the cell. Uses a cell list in fractional
/// coordinates when every cell width holds three bins of `2 r_max`, else all pairs and all
/// images around the minimum one. Panics (test helper) if a cell width is below `2 r_max`.
pub fn find_contacts(cell: &Matrix, positions: &[Vector], radii: &[f64]) -> Vec<Pair> {
    let inv = cell.try_inverse().expect("test cell must be invertible");
    let cutoff = 2.0 * radii.iter().cloned().fold(0.0, f64::max);
    let widths = [0, 1, 2].map(|k| 1.0 / inv.row(k).norm());
    assert!(
        widths.iter().all(|&w| w > cutoff),
        "test helper: cell widths {widths:?} must exceed 2 r_max = {cutoff}"
    );
    let diagonal = cell[(0, 1)] == 0.0
        && cell[(0, 2)] == 0.0
        && cell[(1, 2)] == 0.0
        && cell[(1, 0)] == 0.0
        && cell[(2, 0)] == 0.0
        && cell[(2, 1)] == 0.0;
    let s: Vec<Vector> = positions.iter().map(|x| inv * x).collect();
    let mut out = Vec::new();
    let try_pair = |i: usize, j: usize, out: &mut Vec<Pair>, all_images: bool| {
        let ds = s[j] - s[i];
        let m0 = [
            -ds.x.round() as i32,
            -ds.y.round() as i32,
            -ds.z.round() as i32,
        ];
        let reach = radii[i] + radii[j];
        let check = |m: Image, out: &mut Vec<Pair>| {
            let l = positions[j] + cell * v_of(m) - positions[i];
            if l.norm() < reach {
                out.push((i as u32, j as u32, m, l));
            }
        };
        if all_images {
            for a in -1..=1 {
                for b in -1..=1 {
                    for c in -1..=1 {
                        check([m0[0] + a, m0[1] + b, m0[2] + c], out);
                    }
                }
            }
        } else {
            check(m0, out);
        }
    };
    let bins = widths.map(|w| (w / cutoff).floor() as usize);
    let n = positions.len();
    if bins.iter().all(|&b| b >= 3) {
        let bin_of = |p: usize| -> [usize; 3] {
            [0, 1, 2]
                .map(|k| ((s[p][k].rem_euclid(1.0) * bins[k] as f64) as usize).min(bins[k] - 1))
        };
        let flat = |b: [usize; 3]| (b[0] * bins[1] + b[1]) * bins[2] + b[2];
        let nbins = bins[0] * bins[1] * bins[2];
        let mut head = vec![usize::MAX; nbins];
        let mut next = vec![usize::MAX; n];
        for p in (0..n).rev() {
            let b = flat(bin_of(p));
            next[p] = head[b];
            head[b] = p;
        }
        for i in 0..n {
            let bi = bin_of(i);
            for da in 0..3 {
                for db in 0..3 {
                    for dc in 0..3 {
                        let b = [
                            (bi[0] + bins[0] + da - 1) % bins[0],
                            (bi[1] + bins[1] + db - 1) % bins[1],
                            (bi[2] + bins[2] + dc - 1) % bins[2],
                        ];
                        let mut j = head[flat(b)];
                        while j != usize::MAX {
                            if j > i {
                                try_pair(i, j, &mut out, !diagonal);
                            }
                            j = next[j];
                        }
                    }
                }
            }
        }
    } else {
        for (i, &ri) in radii.iter().enumerate() {
            for j in i + 1..n {
                try_pair(i, j, &mut out, true);
            }
            // A particle touching its own image.
            for a in -1..=1i32 {
                for b in -1..=1i32 {
                    for c in -1..=1i32 {
                        let m = [a, b, c];
                        if m > [0; 3] && (cell * v_of(m)).norm() < 2.0 * ri {
                            out.push((i as u32, i as u32, m, cell * v_of(m)));
                        }
                    }
                }
            }
        }
    }
    out.sort_by_key(|p| (p.0, p.1, p.2));
    out
}

/// Builds the record of a configuration: wrapped positions and wrap counters, contacts with
/// linear-spring normal forces and no tangential force, fluctuating velocities, spins and
/// non-affine displacements zero, `cell_at_run_start = cell`, `L = 0`; then [`refresh`].
pub fn build_record(cfg: &Config) -> Record {
    let inv = cfg
        .cell
        .try_inverse()
        .expect("test cell must be invertible");
    let n = cfg.positions.len();
    let mut positions = Vec::with_capacity(n);
    let mut wraps = Vec::with_capacity(n);
    for x in &cfg.positions {
        let s = inv * x;
        let w = [s.x.floor() as i32, s.y.floor() as i32, s.z.floor() as i32];
        positions.push(x - cfg.cell * v_of(w));
        wraps.push(w);
    }
    let pairs = find_contacts(&cfg.cell, &positions, &cfg.radii);
    let contacts = pairs
        .into_iter()
        .map(|(i, j, image, l)| {
            let d = l.norm();
            let overlap = cfg.radii[i as usize] + cfg.radii[j as usize] - d;
            let f_n = cfg.kn_n_per_m * overlap;
            ContactRecord {
                i,
                j,
                image,
                branch: l,
                overlap_m: overlap,
                normal_force_n: f_n,
                tangential_force: Vector::zeros(),
                force: l / d * f_n,
                sliding: false,
            }
        })
        .collect();
    let masses = cfg
        .radii
        .iter()
        .map(|r| cfg.density_kg_per_m3 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .collect();
    let mut rec = Record {
        step: 0,
        time_s: 0.0,
        cell: cfg.cell,
        cell_at_run_start: cfg.cell,
        velocity_gradient: Matrix::zeros(),
        positions,
        wraps,
        velocities: vec![Vector::zeros(); n],
        spins: vec![Vector::zeros(); n],
        radii: cfg.radii.clone(),
        masses,
        contact_force: vec![Vector::zeros(); n],
        nonaffine_displacement: vec![Vector::zeros(); n],
        contacts,
        stress_contact: Matrix::zeros(),
        stress_kinetic: Matrix::zeros(),
        e_kin: 0.0,
        e_pot: 0.0,
        kn_n_per_m: cfg.kn_n_per_m,
        ks_n_per_m: cfg.ks_n_per_m,
        friction: cfg.friction,
        density_scale: 1.0,
    };
    refresh(&mut rec);
    rec
}

/// Sets the tangential force of contact `c` (projected perpendicular to its branch), its total
/// force and its sliding flag (`|f_t| ≥ (1 − 1e-9) μ f_n`). Call [`refresh`] afterwards.
pub fn set_tangential(rec: &mut Record, c: usize, f_t: Vector) {
    let friction = rec.friction;
    let contact = &mut rec.contacts[c];
    let n = contact.branch.normalize();
    let f_t = f_t - n * n.dot(&f_t);
    contact.tangential_force = f_t;
    contact.force = n * contact.normal_force_n + f_t;
    contact.sliding =
        friction > 0.0 && f_t.norm() >= (1.0 - 1e-9) * friction * contact.normal_force_n;
}

/// Recomputes everything derived from the contacts and velocities: resultants, contact and
/// kinetic stress, energies.
pub fn refresh(rec: &mut Record) {
    let v = rec.volume_m3();
    for f in &mut rec.contact_force {
        *f = Vector::zeros();
    }
    for c in &rec.contacts {
        rec.contact_force[c.j as usize] += c.force;
        rec.contact_force[c.i as usize] -= c.force;
    }
    rec.stress_contact = love_weber_stress(&rec.contacts, v);
    let mut kin = Matrix::zeros();
    for (m, u) in rec.masses.iter().zip(&rec.velocities) {
        kin += *m * u * u.transpose();
    }
    rec.stress_kinetic = kin / v;
    rec.e_kin = kinetic_energy(&rec.masses, &rec.radii, &rec.velocities, &rec.spins);
    rec.e_pot = elastic_energy(&rec.contacts, rec.kn_n_per_m, rec.ks_n_per_m)
        .expect("test helper: stiffnesses are positive");
}

/// Simple cubic lattice of `n³` spheres of radius `radius` at spacing `spacing` in a cube of
/// side `n · spacing`, sites at `spacing · (i, j, k)`.
pub fn simple_cubic(n: usize, spacing: f64, radius: f64) -> Config {
    let mut positions = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                positions.push(Vector::new(i as f64, j as f64, k as f64) * spacing);
            }
        }
    }
    let count = positions.len();
    Config::new(
        Matrix::identity() * (n as f64 * spacing),
        positions,
        vec![radius; count],
    )
}

/// FCC lattice of `4 n³` spheres, cubic lattice constant `a` (nearest neighbours at `a/√2`).
pub fn fcc(n: usize, a: f64, radius: f64) -> Config {
    let basis = [
        Vector::new(0.0, 0.0, 0.0),
        Vector::new(0.5, 0.5, 0.0),
        Vector::new(0.5, 0.0, 0.5),
        Vector::new(0.0, 0.5, 0.5),
    ];
    let mut positions = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                for b in &basis {
                    positions.push((Vector::new(i as f64, j as f64, k as f64) + b) * a);
                }
            }
        }
    }
    let count = positions.len();
    Config::new(
        Matrix::identity() * (n as f64 * a),
        positions,
        vec![radius; count],
    )
}

/// `n` spheres with radii uniform in `r0 (1 ± polydispersity)`, `r0 = 0.5 mm`, at uniformly
/// random positions in a cube sized for solid fraction `phi` (seeded, reproducible).
pub fn random_spheres(n: usize, phi: f64, polydispersity: f64, seed: u64) -> Config {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r0 = 0.5e-3;
    let radii: Vec<f64> = (0..n)
        .map(|_| r0 * (1.0 + polydispersity * (2.0 * rng.gen::<f64>() - 1.0)))
        .collect();
    let vs: f64 = radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    let side = (vs / phi).cbrt();
    let positions = (0..n)
        .map(|_| Vector::new(rng.gen(), rng.gen(), rng.gen()) * side)
        .collect();
    Config::new(Matrix::identity() * side, positions, radii)
}

/// Relaxes the overlaps of a configuration at fixed cell by FIRE (Bitzek et al. 2006) on the
/// harmonic contact energy, unit masses; stops when the largest net force is below
/// `force_tol_n` or after `max_iter` steps. Returns the largest net force left (N).
pub fn relax(cfg: &mut Config, max_iter: usize, force_tol_n: f64) -> f64 {
    let n = cfg.positions.len();
    let inv = cfg
        .cell
        .try_inverse()
        .expect("test cell must be invertible");
    let dt_max = 0.2 / cfg.kn_n_per_m.sqrt();
    let (mut dt, mut alpha, mut positive) = (0.2 * dt_max, 0.1, 0usize);
    let mut v = vec![Vector::zeros(); n];
    let mut force = vec![Vector::zeros(); n];
    let mut max_force = f64::INFINITY;
    for _ in 0..max_iter {
        for x in &mut cfg.positions {
            let s = inv * *x;
            *x = cfg.cell * s.map(|c| c.rem_euclid(1.0));
        }
        for f in &mut force {
            *f = Vector::zeros();
        }
        for (i, j, _, l) in find_contacts(&cfg.cell, &cfg.positions, &cfg.radii) {
            let d = l.norm();
            let overlap = cfg.radii[i as usize] + cfg.radii[j as usize] - d;
            let f = l / d * (cfg.kn_n_per_m * overlap);
            force[j as usize] += f;
            force[i as usize] -= f;
        }
        max_force = force.iter().map(|f| f.norm()).fold(0.0, f64::max);
        if max_force < force_tol_n {
            break;
        }
        let power: f64 = force.iter().zip(&v).map(|(f, u)| f.dot(u)).sum();
        let vnorm = v.iter().map(|u| u.norm_squared()).sum::<f64>().sqrt();
        let fnorm = force.iter().map(|f| f.norm_squared()).sum::<f64>().sqrt();
        if power > 0.0 {
            for (u, f) in v.iter_mut().zip(&force) {
                *u = *u * (1.0 - alpha) + *f * (alpha * vnorm / fnorm);
            }
            positive += 1;
            if positive > 5 {
                dt = (dt * 1.1).min(dt_max);
                alpha *= 0.99;
            }
        } else {
            for u in &mut v {
                *u = Vector::zeros();
            }
            positive = 0;
            dt *= 0.5;
            alpha = 0.1;
        }
        for ((x, u), f) in cfg.positions.iter_mut().zip(v.iter_mut()).zip(&force) {
            *u += *f * dt;
            *x += *u * dt;
        }
    }
    max_force
}

/// Mean overlap over mean diameter of the overlapping pairs of a configuration (0 without).
pub fn mean_overlap_ratio(cfg: &Config) -> f64 {
    let inv = cfg
        .cell
        .try_inverse()
        .expect("test cell must be invertible");
    let wrapped: Vec<Vector> = cfg
        .positions
        .iter()
        .map(|x| cfg.cell * (inv * x).map(|c| c.rem_euclid(1.0)))
        .collect();
    let pairs = find_contacts(&cfg.cell, &wrapped, &cfg.radii);
    if pairs.is_empty() {
        return 0.0;
    }
    let (mut overlap, mut diameter) = (0.0, 0.0);
    for (i, j, _, l) in &pairs {
        let reach = cfg.radii[*i as usize] + cfg.radii[*j as usize];
        overlap += reach - l.norm();
        diameter += reach;
    }
    overlap / diameter
}

/// Decompresses a relaxed jammed configuration towards jamming: repeatedly dilates cell and
/// positions affinely to remove about half of the mean overlap in excess of
/// `target_overlap_ratio`, then relaxes (FIRE, `max_iter`, `force_tol_n`), until the mean
/// overlap over diameter is below the target. Returns the final mean overlap ratio.
pub fn decompress_towards_jamming(
    cfg: &mut Config,
    target_overlap_ratio: f64,
    max_rounds: usize,
    max_iter: usize,
    force_tol_n: f64,
) -> f64 {
    let mut ratio = mean_overlap_ratio(cfg);
    for _ in 0..max_rounds {
        if ratio <= target_overlap_ratio {
            break;
        }
        let dilation = 1.0 + 0.5 * (ratio - target_overlap_ratio);
        *cfg = cfg.deformed(&(Matrix::identity() * dilation));
        relax(cfg, max_iter, force_tol_n);
        ratio = mean_overlap_ratio(cfg);
    }
    ratio
}

/// The criteria workload of the benchmarks: `n` spheres (radii 0.5 mm ± 20 %) at φ = 0.70,
/// frictionless, relaxed for `relax_iterations`; its record, the record of a copy strained by
/// 1e-6 along z (so the second-order work has an increment), and a triaxial row context with
/// two percolation thresholds (k = 1, 2.2). Returns also the largest force left by the
/// relaxation (N).
pub fn strained_record_pair(
    n: usize,
    relax_iterations: usize,
) -> (Record, Record, super::quantities::RowContext, f64) {
    let mut cfg = random_spheres(n, 0.70, 0.2, 2026);
    cfg.friction = 0.0;
    let left = relax(&mut cfg, relax_iterations, 1e-5);
    let a = build_record(&cfg);
    let b = build_record(&cfg.deformed(&Matrix::from_diagonal(&Vector::new(1.0, 1.0, 1.0 - 1e-6))));
    let ctx = super::quantities::RowContext {
        stage: 0,
        stage_kind: "triaxial".into(),
        stage_start_cell: a.cell,
        q_target: None,
        p_target: None,
        cyclic: None,
        percolation_k: vec![1.0, 2.2],
        p_tol_pa: 1.0,
        d50_m: 1e-3,
        rate_measure: super::inertial::RateMeasure::Deviatoric,
    };
    (a, b, ctx, left)
}

/// A series row of a sample at rest: no stress, no contacts, no strain, every nullable column
/// null, no percolation columns (`coord_iso` = 4, its value with no sliding contact). Tests set
/// the columns they check with struct-update syntax.
pub fn quiet_row(
    stage: u32,
    kind: &str,
    step: u64,
    time: f64,
    phi: f64,
) -> super::series::SeriesRow {
    use super::series::SeriesRow;
    SeriesRow {
        step,
        time,
        stage,
        stage_kind: kind.to_string(),
        phi,
        p: 0.0,
        q: 0.0,
        sigma_xx: 0.0,
        sigma_yy: 0.0,
        sigma_zz: 0.0,
        sigma_xy: 0.0,
        sigma_yz: 0.0,
        sigma_xz: 0.0,
        q_target: None,
        p_target: None,
        eps_v: 0.0,
        eps_a: 0.0,
        eps_q: 0.0,
        gamma: 0.0,
        eps_v_stage: 0.0,
        eps_a_stage: 0.0,
        eps_q_stage: 0.0,
        gamma_stage: 0.0,
        cycle: None,
        coord_cr: 0.0,
        coord_star: 0.0,
        coord_mech: None,
        coord_mech_thornton: None,
        sliding_fraction: 0.0,
        coord_iso: 4.0,
        n_rattlers: 0,
        nonrattler_fraction: 0.0,
        e_kin: 0.0,
        e_pot: 0.0,
        energy_ratio: None,
        percolation: Vec::new(),
        w2_micro: None,
        w2_micro_norm: None,
        w2_macro: None,
        w2_macro_norm: None,
        inertial_number: None,
        unbalanced_force: None,
        order_q6: None,
        overlap_max: None,
    }
}
