//! Whole-row tests of the criteria quantities on hand-built configurations with known answers.
//! Each expected number is derived by hand in the
//! comment above its assertion, never by the code under test.

use jam::criteria::inertial::RateMeasure;
use jam::criteria::quantities::{compute_row, CyclicClock, RowContext};
use jam::criteria::second_order_work::micro_second_order_work;
use jam::criteria::series::SeriesRow;
use jam::criteria::testing::{
    build_record, decompress_towards_jamming, fcc, random_spheres, refresh, relax, set_tangential,
    simple_cubic, Config,
};
use jam::engine::record::Record;
use jam::math::{Matrix, Vector};

fn context(rec: &Record, ks: &[f64]) -> RowContext {
    RowContext {
        stage: 0,
        stage_kind: "compress".into(),
        stage_start_cell: rec.cell_at_run_start,
        q_target: None,
        p_target: None,
        cyclic: None,
        percolation_k: ks.to_vec(),
        p_tol_pa: 1.0,
        d50_m: 2.0 * rec.radii[0],
        rate_measure: RateMeasure::Volumetric,
    }
}

fn row(rec: &Record, ks: &[f64]) -> SeriesRow {
    compute_row(rec, None, &context(rec, ks)).expect("valid record")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// Simple cubic lattice: 4³ spheres at spacing a = 1 mm, radius 0.5005 mm, so every sphere
// overlaps its six neighbours by δ = 2r − a = 1 µm.
const A: f64 = 1e-3;
const R_SC: f64 = 0.5005e-3;

#[test]
fn simple_cubic_lattice_by_hand() {
    let cfg = simple_cubic(4, A, R_SC);
    let rec = build_record(&cfg);
    let r = row(&rec, &[1.0]);
    let n = 64.0;
    // N_c = 3N = 192 contacts, each particle 6: C^r = C* = Z_m = Z_m(Thornton) = 6.
    assert_eq!(rec.contacts.len(), 192);
    assert_eq!(r.coord_cr, 6.0);
    assert_eq!(r.coord_star, 6.0);
    assert_eq!(r.coord_mech, Some(6.0));
    assert_eq!(r.coord_mech_thornton, Some(6.0));
    assert_eq!(r.n_rattlers, 0);
    assert_eq!(r.nonrattler_fraction, 1.0);
    // Love–Weber: N contacts along x, each f = k_n δ = 1e5 × 1e-6 = 0.1 N over l = a:
    // σ_xx = N k_n δ a / (N a³) = k_n δ / a² = 0.1 / 1e-6 = 1e5 Pa = p; q = 0, no shear.
    let delta = 2.0 * R_SC - A;
    let p_hand = 1e5 * delta / (A * A);
    assert!(rel(r.p, p_hand) < 1e-9, "p = {} vs {p_hand}", r.p);
    assert!(rel(r.sigma_zz, p_hand) < 1e-9);
    assert!(r.q.abs() < 1e-9 * p_hand);
    for s in [r.sigma_xy, r.sigma_yz, r.sigma_xz] {
        assert!(s.abs() < 1e-9 * p_hand);
    }
    // φ = (4/3)π r³ / a³ = 0.52517 (overlaps not subtracted).
    let phi_hand = 4.0 / 3.0 * std::f64::consts::PI * R_SC.powi(3) / A.powi(3);
    assert!(rel(r.phi, phi_hand) < 1e-12);
    // e_pot = 192 × (0.1 N)² / (2 × 1e5 N/m) = 9.6e-6 J; at rest e_kin = 0 → ratio 0.
    assert!(rel(r.e_pot, 192.0 * (1e5 * delta).powi(2) / 2e5) < 1e-9);
    assert_eq!(r.e_kin, 0.0);
    assert_eq!(r.energy_ratio, Some(0.0));
    // Every particle is balanced by symmetry: the resultants cancel to round-off.
    assert!(r.unbalanced_force.unwrap() < 1e-9);
    // The ±x, ±y, ±z bond shell: Q6 = 0.35355 (Steinhardt et al. 1983, Table I).
    assert!((r.order_q6.unwrap() - 0.353553).abs() < 1e-5);
    // All forces equal the mean: the whole lattice is the k = 1 cluster and wraps x, y, z.
    assert_eq!(r.percolation[0].wraps, [true; 3]);
    assert_eq!(r.percolation[0].index, [1.0; 3]);
    // First record of a stage: no increment.
    assert_eq!(r.w2_micro, None);
    assert_eq!(r.w2_macro, None);
    // No strain from the run start; at rest p > p_tol but L = 0: I = 0.
    assert_eq!((r.eps_v, r.eps_q, r.gamma), (0.0, 0.0, 0.0));
    assert_eq!(r.inertial_number, Some(0.0));
    let _ = n;
}

#[test]
fn cubic_lattice_with_spheres_removed() {
    // From the 4³ lattice keep the 3³ block i, j, k ∈ {1, 2, 3}; add one isolated sphere at
    // the origin and a dimer at (0, 0, 1.5a) and (0, 0, 2.5a) (centre distance a < 2r; every
    // other distance ≥ 1.5a > 2r). In the block a sphere has, per axis, 2 contacts if its
    // index is 2 and 1 otherwise, so z ∈ {3, 4, 5, 6}: 8 corners with 3, 12 edges with 4,
    // 6 faces with 5, 1 centre with 6; N_c = 3 axes × 9 lines × 2 = 54, + 1 for the dimer.
    let mut positions = Vec::new();
    for i in 1..4 {
        for j in 1..4 {
            for k in 1..4 {
                positions.push(Vector::new(i as f64, j as f64, k as f64) * A);
            }
        }
    }
    positions.push(Vector::zeros());
    positions.push(Vector::new(0.0, 0.0, 1.5 * A));
    positions.push(Vector::new(0.0, 0.0, 2.5 * A));
    let cfg = Config::new(Matrix::identity() * 4.0 * A, positions, vec![R_SC; 30]);
    let rec = build_record(&cfg);
    assert_eq!(rec.contacts.len(), 55);
    let r = row(&rec, &[1.0]);
    // N = 30, N_c = 55, N_p^0 = 1, N_p^1 = 2, N_4 = 19, M_4 = 12·4 + 6·5 + 6 = 84.
    assert_eq!(r.coord_cr, 110.0 / 30.0);
    assert_eq!(r.coord_star, 84.0 / 19.0);
    // Paper form 2 (55 − 2)/(30 − 2 − 1) = 106/27; Thornton (110 − 2)/27 = 4.
    assert!(rel(r.coord_mech.unwrap(), 106.0 / 27.0) < 1e-15);
    assert!(rel(r.coord_mech_thornton.unwrap(), 4.0) < 1e-15);
    // Rattlers: 8 corners (3 contacts), the loner and the dimer: 11; f_NR = 19/30.
    assert_eq!(r.n_rattlers, 11);
    assert_eq!(r.nonrattler_fraction, 19.0 / 30.0);
}

/// A ring of 8 spheres along x closing through the periodic boundary, with transverse offsets
/// `dy_k` (m) and a cubic cell of side 8a, a = 1.8 r.
fn chain(r: f64, dy: impl Fn(usize) -> f64) -> Config {
    let a = 1.8 * r;
    let side = 8.0 * a;
    let positions = (0..8)
        .map(|k| Vector::new((k as f64 + 0.5) * a, dy(k), 0.5 * side))
        .collect();
    Config::new(Matrix::identity() * side, positions, vec![r; 8])
}

#[test]
fn chain_percolates_along_x_only() {
    let r = 0.5e-3;
    let cfg = chain(r, |_| 0.5 * 14.4 * r);
    let rec = build_record(&cfg);
    assert_eq!(rec.contacts.len(), 8);
    let row = row(&rec, &[1.0, 2.2]);
    let side = 14.4 * r;
    // k = 1: all 8 equal forces are strong; the ring wraps x; across it spans 2r.
    let p1 = &row.percolation[0];
    assert_eq!(p1.wraps, [true, false, false]);
    assert_eq!(p1.index[0], 1.0);
    assert!(rel(p1.index[1], 2.0 * r / side) < 1e-12);
    assert!(rel(p1.index[2], 2.0 * r / side) < 1e-12);
    // k = 2.2: no contact carries 2.2 × the mean: all indices 0.
    assert_eq!(row.percolation[1].index, [0.0; 3]);
    assert_eq!(row.percolation[1].wraps, [false; 3]);
}

#[test]
fn zigzag_chain_across_the_y_boundary_still_wraps_only_x() {
    // The ring sits at the top y face and zigzags by ±A = ±0.5 r, so part of it is wrapped to
    // the bottom of the cell: wrapped coordinates would span the whole cell in y, the
    // unwrapped cluster spans 2A + 2r = 3r only.
    let r = 0.5e-3;
    let side = 14.4 * r;
    let cfg = chain(r, |k| {
        side - 0.1 * r + 0.5 * r * (2.0 * std::f64::consts::PI * k as f64 / 8.0).sin()
    });
    let rec = build_record(&cfg);
    assert!(
        rec.wraps.iter().any(|w| w[1] == 1),
        "part of the chain must be wrapped in y"
    );
    assert_eq!(rec.contacts.len(), 8);
    // The zigzag makes the overlaps unequal (0.16 r to 0.2 r), so at k = 1 the ring is cut
    // into pieces; at k = 0.5 every contact is strong (min/mean > 0.79) and the ring closes.
    let mean = rec.contacts.iter().map(|c| c.force.norm()).sum::<f64>() / 8.0;
    let strong = rec
        .contacts
        .iter()
        .filter(|c| c.force.norm() >= mean)
        .count();
    assert!(strong < 8, "the zigzag makes the forces unequal");
    let row = compute_row(&rec, None, &context(&rec, &[1.0])).unwrap();
    let p = &row.percolation[0];
    let row_all = compute_row(&rec, None, &context(&rec, &[0.5])).unwrap();
    let p_all = &row_all.percolation[0];
    assert_eq!(p_all.wraps, [true, false, false]);
    assert!(
        rel(p_all.index[1], 3.0 * r / side) < 1e-9,
        "{}",
        p_all.index[1]
    );
    assert!(rel(p_all.index[2], 2.0 * r / side) < 1e-12);
    // At k = 1 the pieces do not wrap, and each is shorter than the cell in x.
    assert_eq!(p.wraps, [false; 3]);
    assert!(p.index[0] < 1.0);
}

#[test]
fn chain_along_a_tilted_cell_vector_wraps() {
    // Sheared cell H = [[L, 0, 0.3 L], [0, L, 0], [0, 0, L]]; the ring follows the third cell
    // vector c = (0.3 L, 0, L), spacing |c|/8 = 1.8 r. Wrapping is along cell vector 3 (z);
    // along s_x the cluster spans 2r |row_0(H⁻¹)| = 2r sqrt(1 + 0.09) / L.
    let r = 0.5e-3;
    let len = 8.0 * 1.8 * r;
    let side = len / 1.09f64.sqrt();
    let mut cell = Matrix::identity() * side;
    cell[(0, 2)] = 0.3 * side;
    let c = cell.column(2).into_owned();
    let origin = Vector::new(0.5 * side, 0.5 * side, 0.0);
    let positions = (0..8)
        .map(|k| origin + c * ((k as f64 + 0.5) / 8.0))
        .collect();
    let cfg = Config::new(cell, positions, vec![r; 8]);
    let rec = build_record(&cfg);
    assert_eq!(rec.contacts.len(), 8);
    let mut ctx = context(&rec, &[1.0]);
    ctx.rate_measure = RateMeasure::Deviatoric;
    let row = compute_row(&rec, None, &ctx).unwrap();
    let p = &row.percolation[0];
    assert_eq!(p.wraps, [false, false, true]);
    assert_eq!(p.index[2], 1.0);
    assert!(
        rel(p.index[0], 2.0 * r * 1.09f64.sqrt() / side) < 1e-9,
        "{}",
        p.index[0]
    );
    assert!(rel(p.index[1], 2.0 * r / side) < 1e-9);
}

fn tangent_of(branch: Vector) -> Vector {
    let n = branch.normalize();
    if n.x.abs() < 0.5 {
        Vector::x()
    } else {
        Vector::y()
    }
}

#[test]
fn isostatic_coordination_limits() {
    let cfg = simple_cubic(4, A, R_SC);
    let base = build_record(&cfg);
    let mu = base.friction;
    assert_eq!(mu, 0.5);
    // All contacts on the Coulomb limit |f_t| = μ f_n: f_s = 1, Z_iso = 12/2 = 6.
    let mut sliding = base.clone();
    for c in 0..sliding.contacts.len() {
        let ft = tangent_of(sliding.contacts[c].branch) * (mu * sliding.contacts[c].normal_force_n);
        set_tangential(&mut sliding, c, ft);
    }
    refresh(&mut sliding);
    let r = row(&sliding, &[]);
    assert_eq!(r.sliding_fraction, 1.0);
    assert_eq!(r.coord_iso, 6.0);
    // e_pot with tangential springs: 192 (f_n²/2k_n + (μ f_n)²/2k_s), f_n = 0.1 N,
    // k_n = 1e5, k_s = 5e4: 192 (5e-8 + 2.5e-8) = 1.44e-5 J.
    let f_n = 1e5 * (2.0 * R_SC - A);
    let hand = 192.0 * (f_n * f_n / 2e5 + (0.5 * f_n).powi(2) / 1e5);
    assert!(rel(r.e_pot, hand) < 1e-9, "{} vs {hand}", r.e_pot);
    // None sliding (|f_t| = μ f_n / 2): f_s = 0, Z_iso = 4.
    let mut sticking = base.clone();
    for c in 0..sticking.contacts.len() {
        let ft = tangent_of(sticking.contacts[c].branch)
            * (0.5 * mu * sticking.contacts[c].normal_force_n);
        set_tangential(&mut sticking, c, ft);
    }
    refresh(&mut sticking);
    let r = row(&sticking, &[]);
    assert_eq!(r.sliding_fraction, 0.0);
    assert_eq!(r.coord_iso, 4.0);
    // Frictionless: every contact counts as sliding.
    let mut frictionless = base.clone();
    frictionless.friction = 0.0;
    let r = row(&frictionless, &[]);
    assert_eq!(r.sliding_fraction, 1.0);
    assert_eq!(r.coord_iso, 6.0);
}

#[test]
fn energy_of_known_overlaps_and_motion() {
    // Two spheres r = 1 mm at distance 1.99 mm: δ = 10 µm, f_n = 1 N, e_pot = 1/(2e5) = 5e-6 J.
    let r = 1e-3;
    let cell = Matrix::identity() * 1e-2;
    let cfg = Config::new(
        cell,
        vec![
            Vector::new(4e-3, 5e-3, 5e-3),
            Vector::new(5.99e-3, 5e-3, 5e-3),
        ],
        vec![r, r],
    );
    let mut rec = build_record(&cfg);
    assert_eq!(rec.contacts.len(), 1);
    // Moving: sphere 0 translates at 0.1 m/s and spins at 50 rad/s; m = 2500 (4/3)π 1e-9.
    rec.velocities[0] = Vector::new(0.1, 0.0, 0.0);
    rec.spins[0] = Vector::new(0.0, 0.0, 50.0);
    let row = row(&rec, &[1.0]);
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9;
    let e_kin = 0.5 * m * 0.01 + 0.5 * 0.4 * m * r * r * 2500.0;
    assert!(rel(row.e_pot, 5e-6) < 1e-9, "{}", row.e_pot);
    assert!(rel(row.e_kin, e_kin) < 1e-12);
    assert!(rel(row.energy_ratio.unwrap(), e_kin / 5e-6) < 1e-9);
    // An isolated pair: each sphere carries its one contact force as resultant, ratio 1.
    assert!(rel(row.unbalanced_force.unwrap(), 1.0) < 1e-12);
    // C* = 0 (nobody has 4 contacts), Z_m null (both have one contact).
    assert_eq!(row.coord_star, 0.0);
    assert_eq!(row.coord_mech, None);
}

/// Two spheres in a cell of length L along x: contact A (length 0.4 L, image 0) and contact B
/// (length 0.6 L through the boundary) — two linear springs in series around the ring.
fn two_springs() -> (Config, f64) {
    let l = 1e-3;
    let cell = Matrix::from_diagonal(&Vector::new(l, 5e-3, 5e-3));
    let cfg = Config::new(
        cell,
        vec![
            Vector::new(0.0, 2.5e-3, 2.5e-3),
            Vector::new(0.4 * l, 2.5e-3, 2.5e-3),
        ],
        vec![0.31 * l, 0.31 * l],
    );
    (cfg, l)
}

fn increment(a: &Record, b: &Record) -> SeriesRow {
    let ctx = context(a, &[1.0]);
    let row_a = compute_row(a, None, &ctx).unwrap();
    compute_row(b, Some((a, &row_a)), &ctx).unwrap()
}

#[test]
fn two_springs_loaded_affinely() {
    // Compress the cell along x by e = 1e-4: the springs shorten by 0.4 L e and 0.6 L e, so
    // W2μ = k_n [(0.4 L e)² + (0.6 L e)²] (collinear springs, no non-affine motion).
    let (cfg, l) = two_springs();
    let e = 1e-4;
    let a = build_record(&cfg);
    assert_eq!(a.contacts.len(), 2);
    let b = build_record(&cfg.deformed(&Matrix::from_diagonal(&Vector::new(1.0 - e, 1.0, 1.0))));
    let hand = 1e5 * ((0.4 * l * e).powi(2) + (0.6 * l * e).powi(2));
    let row = increment(&a, &b);
    let w2 = row.w2_micro.unwrap();
    assert!(w2 > 0.0);
    assert!(rel(w2, hand) < 1e-6, "{w2} vs {hand}");
    // Collinear, all in phase: the normalised form is 1.
    assert!(rel(row.w2_micro_norm.unwrap(), 1.0) < 1e-6);
}

#[test]
fn two_springs_with_a_particle_crossing_the_boundary() {
    // The same compression, and both spheres translate by −0.05 L (a non-affine rigid motion,
    // recorded in the non-affine displacements): sphere 0 leaves through x = 0 and is wrapped
    // to 0.95 L, so the contacts swap their stored images. A rigid translation does no work:
    // W2μ is the same analytical value.
    let (cfg, l) = two_springs();
    let e = 1e-4;
    let a = build_record(&cfg);
    let mut moved = cfg.deformed(&Matrix::from_diagonal(&Vector::new(1.0 - e, 1.0, 1.0)));
    let shift = Vector::new(-0.05 * l, 0.0, 0.0);
    for x in &mut moved.positions {
        *x += shift;
    }
    let mut b = build_record(&moved);
    b.nonaffine_displacement = vec![shift; 2];
    assert_eq!(b.wraps[0], [-1, 0, 0]);
    let images_a: Vec<_> = a.contacts.iter().map(|c| c.image).collect();
    let images_b: Vec<_> = b.contacts.iter().map(|c| c.image).collect();
    assert_ne!(images_a, images_b, "the wrap must change the stored images");
    let hand = 1e5 * ((0.4 * l * e).powi(2) + (0.6 * l * e).powi(2));
    let w2 = increment(&a, &b).w2_micro.unwrap();
    assert!(rel(w2, hand) < 1e-6, "{w2} vs {hand}");
}

#[test]
fn two_springs_one_opening_counts_in_the_union() {
    // Extend by e = 0.05: spring A (overlap 0.22 L) lengthens by 0.4 L e and stays closed,
    // spring B (overlap 0.02 L, force 0.02 L k_n) lengthens by 0.6 L e > 0.02 L and opens.
    // W2μ = k_n (0.4 L e)² + (0.02 L k_n)(0.6 L e): B's term exists only through the union.
    let (cfg, l) = two_springs();
    let e = 0.05;
    let a = build_record(&cfg);
    let b = build_record(&cfg.deformed(&Matrix::from_diagonal(&Vector::new(1.0 + e, 1.0, 1.0))));
    assert_eq!(b.contacts.len(), 1);
    let hand = 1e5 * (0.4 * l * e).powi(2) + 0.02 * l * 1e5 * 0.6 * l * e;
    let w2 = increment(&a, &b).w2_micro.unwrap();
    assert!(w2 > 0.0);
    assert!(rel(w2, hand) < 1e-9, "{w2} vs {hand}");
}

#[test]
fn non_affine_motion_at_fixed_cell_does_no_micro_work() {
    // Eq. 2 with δu the non-affine displacement: when the cell does not deform, δl^c equals
    // δu_j − δu_i, and Σ_c δf·δl = Σ_p δF·δu identically, so W2μ = 0 — only the affine part
    // of the motion works. Push sphere 1 of the two-spring ring by 0.01 L.
    let (cfg, l) = two_springs();
    let a = build_record(&cfg);
    let mut moved = cfg.clone();
    let push = Vector::new(0.01 * l, 0.0, 0.0);
    moved.positions[1] += push;
    let mut b = build_record(&moved);
    b.nonaffine_displacement[1] = push;
    let row = increment(&a, &b);
    let scale = 1e5 * (0.01 * l).powi(2);
    assert!(
        row.w2_micro.unwrap().abs() < 1e-9 * scale,
        "{:?}",
        row.w2_micro
    );
}

/// A jammed frictionless random packing: 1000 spheres, radii 0.5 mm ± 20 %, placed at random
/// at φ = 0.70 and relaxed by FIRE at fixed cell.
/// Built once and shared by the tests that read it.
fn jammed_packing() -> Config {
    static PACKING: std::sync::OnceLock<Config> = std::sync::OnceLock::new();
    PACKING
        .get_or_init(|| {
            let mut cfg = random_spheres(1000, 0.70, 0.2, 7);
            cfg.friction = 0.0;
            let left = relax(&mut cfg, 20_000, 1e-6);
            assert!(left < 1e-4, "relaxation left a force of {left} N");
            cfg
        })
        .clone()
}

/// Record b of an increment from a: the run started at a's cell.
fn later(a: &Record, cfg: &Config) -> Record {
    let mut b = build_record(cfg);
    b.cell_at_run_start = a.cell_at_run_start;
    b
}

#[test]
fn affine_increment_of_a_jammed_packing_matches_macro_work() {
    // Micro and macro forms differ by terms of relative order overlap/diameter (geometric
    // stiffness, f ⊗ δl and σ δV): decompress the φ = 0.70 packing towards jamming until the
    // mean overlap is below 0.05 % of the diameter, so that 1e-3 agreement is meaningful.
    let mut cfg = random_spheres(500, 0.70, 0.2, 11);
    cfg.friction = 0.0;
    relax(&mut cfg, 5_000, 1e-5);
    let ratio = decompress_towards_jamming(&mut cfg, 5e-4, 80, 4_000, 1e-6);
    assert!(ratio <= 5e-4, "mean overlap/d = {ratio}");
    let a = build_record(&cfg);
    let overlap_ratio = a
        .contacts
        .iter()
        .map(|c| c.overlap_m / (2.0 * a.radii[c.i as usize]))
        .sum::<f64>()
        / a.contacts.len() as f64;
    let ra = row(&a, &[1.0]);
    // Jammed: well above isostatic contact number, stressed, nearly balanced.
    assert!(ra.coord_star > 6.0, "C* = {}", ra.coord_star);
    assert!(ra.unbalanced_force.unwrap() < 1e-3);
    // A small axisymmetric strain increment (compression positive): ε_z = 1e-6,
    // ε_x = ε_y = −2.5e-7 (ε_v = 5e-7, ε_q = 8.33e-7), applied affinely, forces recomputed.
    let (ex, ez) = (-2.5e-7_f64, 1e-6_f64);
    let f = Matrix::from_diagonal(&Vector::new((-ex).exp(), (-ex).exp(), (-ez).exp()));
    let b = later(&a, &cfg.deformed(&f));
    let ctx = context(&a, &[1.0]);
    let rb = compute_row(&b, Some((&a, &ra)), &ctx).unwrap();
    let micro = rb.w2_micro.unwrap();
    let macro_ = rb.w2_macro.unwrap();
    // V δσ:δε with the full tensors (δε diagonal here).
    let ds = b.stress_contact - a.stress_contact;
    let v = 0.5 * (a.volume_m3() + b.volume_m3());
    let full = v * (ds[(0, 0)] * ex + ds[(1, 1)] * ex + ds[(2, 2)] * ez);
    eprintln!(
        "jammed packing: phi = {:.4}, C* = {:.3}, p = {:.4e} Pa, mean overlap/d = {:.3e}, \
         W2micro = {micro:.6e} J, W2macro = {macro_:.6e} J, V dsigma:deps = {full:.6e} J, \
         rel = {:.3e}",
        ra.phi,
        ra.coord_star,
        ra.p,
        overlap_ratio,
        rel(micro, macro_)
    );
    assert!(micro > 0.0);
    assert!(rel(micro, macro_) < 0.01, "micro {micro} vs macro {macro_}");
    // For an axisymmetric increment Eq. 1 is exactly V δσ:δε.
    assert!(rel(macro_, full) < 1e-9);
    // The Nicot–Darve normaliser V |δσ| |δε|: on this affine increment W2μ ≈ V δσ:δε, so
    // w2_micro_norm is the cosine of the angle between δσ and δε (to overlap/d).
    let de = Matrix::from_diagonal(&Vector::new(ex, ex, ez));
    let cosine = ds.dot(&de) / (ds.norm() * de.norm());
    let norm = rb.w2_micro_norm.unwrap();
    eprintln!("w2_micro_norm = {norm:.6}, cos(δσ, δε) = {cosine:.6}");
    assert!((norm - cosine).abs() < 1e-3, "{norm} vs {cosine}");
    assert!(cosine > 0.0 && cosine <= 1.0);
    assert!(rel(rb.w2_macro_norm.unwrap(), cosine) < 1e-9);
}

#[test]
fn q6_of_fcc_and_of_a_random_packing() {
    // Perfect FCC, 4·3³ = 108 spheres, each touching its 12 neighbours at a/√2:
    // Q6 = 0.57452 (Steinhardt et al. 1983, Table I).
    let a = 1.5e-3;
    let r_fcc = a / (2.0 * 2f64.sqrt()) * (1.0 + 1e-3);
    let rec = build_record(&fcc(3, a, r_fcc));
    assert_eq!(rec.contacts.len(), 108 * 6);
    let q6 = row(&rec, &[]).order_q6.unwrap();
    assert!((q6 - 0.57452).abs() < 1e-4, "FCC Q6 = {q6}");
    // A jammed random packing: amorphous, Q6 ≈ 1/sqrt(N_c) ≪ 0.05.
    let rec = build_record(&jammed_packing());
    let q6 = row(&rec, &[]).order_q6.unwrap();
    eprintln!(
        "random packing: {} contacts, Q6 = {q6:.4}",
        rec.contacts.len()
    );
    assert!(q6 < 0.05, "random Q6 = {q6}");
}

#[test]
fn strains_cycle_and_inertial_number_in_a_row() {
    // A triaxial stage on the SC lattice: the run started at a cell 1 % larger in z, the
    // stage at the present cell except z 0.5 % larger.
    let cfg = simple_cubic(4, A, R_SC);
    let mut rec = build_record(&cfg);
    rec.cell_at_run_start[(2, 2)] *= 1.01;
    rec.time_s = 0.65;
    rec.velocity_gradient = Matrix::from_diagonal(&Vector::new(0.05, 0.05, -0.1));
    let mut ctx = context(&rec, &[1.0]);
    ctx.stage_kind = "cyclic".into();
    ctx.stage_start_cell = rec.cell;
    ctx.stage_start_cell[(2, 2)] *= 1.005;
    ctx.cyclic = Some(CyclicClock {
        omega_rad_per_s: 10.0 * std::f64::consts::PI,
        stage_start_time_s: 0.5,
    });
    ctx.q_target = Some(5e3);
    ctx.rate_measure = RateMeasure::Deviatoric;
    let row = compute_row(&rec, None, &ctx).unwrap();
    // ε_a = ln 1.01, ε_q = (2/3) ε_a; stage: ln 1.005.
    assert!(rel(row.eps_a, 1.01f64.ln()) < 1e-12);
    assert!(rel(row.eps_v, 1.01f64.ln()) < 1e-12);
    assert!(rel(row.eps_q, 2.0 / 3.0 * 1.01f64.ln()) < 1e-12);
    assert!(rel(row.eps_a_stage, 1.005f64.ln()) < 1e-12);
    // cycle = ω (t − t0)/2π = 10π × 0.15 / 2π = 0.75.
    assert!(rel(row.cycle.unwrap(), 0.75) < 1e-12);
    assert_eq!(row.q_target, Some(5e3));
    assert_eq!(row.p_target, None);
    // ε̇_q = sqrt(2/3 ė:ė) = 0.1 /s (isochoric triaxial rate 0.1 /s); d50 = 2r;
    // ρ s = 2500 kg/m³; p = 1e5 Pa: I = 0.1 × 1.001e-3 × sqrt(2500/1e5) = 1.5827e-5.
    let p = 1e5 * (2.0 * R_SC - A) / (A * A);
    let hand = 0.1 * 2.0 * R_SC * (2500.0 / p).sqrt();
    assert!(rel(row.inertial_number.unwrap(), hand) < 1e-9);
    // Below p_tol the inertial number is null.
    ctx.p_tol_pa = 2e5;
    assert_eq!(compute_row(&rec, None, &ctx).unwrap().inertial_number, None);
}

#[test]
fn rows_are_bitwise_reproducible() {
    let cfg = jammed_packing();
    let a = build_record(&cfg);
    let b = later(
        &a,
        &cfg.deformed(&Matrix::from_diagonal(&Vector::new(1.0, 1.0, 1.0 - 1e-6))),
    );
    let ctx = context(&a, &[1.0, 2.2]);
    let ra = compute_row(&a, None, &ctx).unwrap();
    let one = compute_row(&b, Some((&a, &ra)), &ctx).unwrap();
    let two = compute_row(&b, Some((&a, &ra)), &ctx).unwrap();
    assert_eq!(
        one.w2_micro.unwrap().to_bits(),
        two.w2_micro.unwrap().to_bits()
    );
    assert_eq!(
        one.order_q6.unwrap().to_bits(),
        two.order_q6.unwrap().to_bits()
    );
    assert_eq!(one, two);
}

#[test]
fn bad_records_are_errors_not_panics() {
    let cfg = simple_cubic(4, A, R_SC);
    let rec = build_record(&cfg);
    let ctx = context(&rec, &[1.0]);
    let mut short = rec.clone();
    short.masses.pop();
    let err = compute_row(&short, None, &ctx).unwrap_err();
    assert!(err.to_string().contains("masses"), "{err}");
    let mut bad_contact = rec.clone();
    bad_contact.contacts[0].j = 999;
    assert!(compute_row(&bad_contact, None, &ctx).is_err());
    let row0 = compute_row(&rec, None, &ctx).unwrap();
    let other = build_record(&simple_cubic(3, A, R_SC));
    let err = compute_row(&rec, Some((&other, &row0)), &ctx).unwrap_err();
    assert!(err.to_string().contains("particles"), "{err}");
    let mut bad_ctx = ctx.clone();
    bad_ctx.percolation_k = vec![-1.0];
    assert!(compute_row(&rec, None, &bad_ctx).is_err());
    let mut no_stiffness = rec.clone();
    no_stiffness.kn_n_per_m = 0.0;
    assert!(compute_row(&no_stiffness, None, &ctx).is_err());
}

#[test]
fn macro_second_order_work_by_hand() {
    use jam::criteria::second_order_work::macro_second_order_work;
    let rec = build_record(&simple_cubic(4, A, R_SC));
    let a = row(&rec, &[]);
    let mut b = a.clone();
    // dε_v = 1e-3, dp = 10 Pa, dε_q = 2e-3, dq = ±4 Pa, V = 1e-6 m³ (mean of both ends):
    // W2 = (1e-2 ± 8e-3) × 1e-6 J.
    b.eps_v += 1e-3;
    b.p += 10.0;
    b.eps_q += 2e-3;
    b.q += 4.0;
    let w = macro_second_order_work(&a, &b, 1e-6);
    assert!(rel(w.w2, 1.8e-8) < 1e-9);
    b.q -= 8.0;
    let w = macro_second_order_work(&a, &b, 1e-6);
    assert!(rel(w.w2, 2e-9) < 1e-6);
    // No change: no work.
    assert_eq!(macro_second_order_work(&a, &a, 1e-6).w2, 0.0);
}

#[test]
fn open_chain_longer_than_the_cell_has_index_one_but_does_not_wrap() {
    // Ten spheres along x at spacing a = 1.8 r, drifting by h = 0.3 r in y per sphere, in a
    // cube of side 8a: the chain is 9a + 2r long (> L) but sphere 8, at x = 8a ≡ 0, is 8h =
    // 2.4 r > 2r above sphere 0, so the ring never closes. Index x = 1, no wrap; across it
    // spans 9h + 2r = 4.7 r.
    let r = 0.5e-3;
    let (a, h) = (1.8 * r, 0.3 * r);
    let side = 8.0 * a;
    let positions = (0..10)
        .map(|k| Vector::new((k as f64 + 0.5) * a, 0.2 * side + k as f64 * h, 0.5 * side))
        .collect();
    let rec = build_record(&Config::new(
        Matrix::identity() * side,
        positions,
        vec![r; 10],
    ));
    assert_eq!(rec.contacts.len(), 9);
    let p = &row(&rec, &[1.0]).percolation[0];
    assert_eq!(p.wraps, [false; 3]);
    assert_eq!(p.index[0], 1.0);
    assert!(rel(p.index[1], 4.7 * r / side) < 1e-9, "{}", p.index[1]);
}

#[test]
fn largest_cluster_ties_go_to_more_contacts_then_lowest_id() {
    // Spheres r = 0.5 mm, contact distance s = 1.8 r, in a cube of side 40 r.
    let r = 0.5e-3;
    let s = 1.8 * r;
    let side = 40.0 * r;
    let c0 = Vector::new(5.0 * r, 5.0 * r, 5.0 * r);
    let c1 = Vector::new(20.0 * r, 20.0 * r, 20.0 * r);
    let line_x = |o: Vector| (0..3).map(move |k| o + Vector::new(k as f64 * s, 0.0, 0.0));
    let line_y = |o: Vector| (0..3).map(move |k| o + Vector::new(0.0, k as f64 * s, 0.0));
    let triangle = |o: Vector| {
        [
            o,
            o + Vector::new(s, 0.0, 0.0),
            o + Vector::new(0.5 * s, 0.75f64.sqrt() * s, 0.0),
        ]
    };
    // A 3-sphere line (ids 0–2, 2 contacts) and a triangle (ids 3–5, 3 contacts), all forces
    // equal: the triangle wins on contacts; its x extent is s + 2r.
    let positions: Vec<Vector> = line_x(c0).chain(triangle(c1)).collect();
    let rec = build_record(&Config::new(
        Matrix::identity() * side,
        positions,
        vec![r; 6],
    ));
    assert_eq!(rec.contacts.len(), 5);
    let p = &row(&rec, &[1.0]).percolation[0];
    assert!(
        rel(p.index[0], (s + 2.0 * r) / side) < 1e-9,
        "{}",
        p.index[0]
    );
    // Two equal lines, ids 0–2 along y and ids 3–5 along x: the tie goes to the lowest id,
    // so the y line: x extent 2r, y extent 2s + 2r.
    let positions: Vec<Vector> = line_y(c0).chain(line_x(c1)).collect();
    let rec = build_record(&Config::new(
        Matrix::identity() * side,
        positions,
        vec![r; 6],
    ));
    let p = &row(&rec, &[1.0]).percolation[0];
    assert!(rel(p.index[0], 2.0 * r / side) < 1e-9, "{}", p.index[0]);
    assert!(rel(p.index[1], (2.0 * s + 2.0 * r) / side) < 1e-9);
}

#[test]
fn percolation_and_work_do_not_depend_on_where_the_cell_boundary_falls() {
    // Translational symmetry: shifting every sphere by the same vector (so that different
    // spheres are wrapped) changes neither the cluster's wrap flags and indices nor W2μ of an
    // affine increment.
    let r = 0.5e-3;
    let side = 14.4 * r;
    let base = chain(r, |k| {
        0.5 * side + 0.5 * r * (2.0 * std::f64::consts::PI * k as f64 / 8.0).sin()
    });
    let f = Matrix::from_diagonal(&Vector::new(1.0 - 1e-5, 1.0, 1.0));
    let reference = {
        let a = build_record(&base);
        let b = later(&a, &base.deformed(&f));
        increment(&a, &b)
    };
    for shift in [
        Vector::new(0.37, 0.5, 0.0),
        Vector::new(-0.9, 0.45, 0.21),
        Vector::new(0.05, -0.52, 0.77),
    ] {
        let mut moved = base.clone();
        for x in &mut moved.positions {
            *x += shift * side;
        }
        let a = build_record(&moved);
        let b = later(&a, &moved.deformed(&f));
        let got = increment(&a, &b);
        let (p, q) = (&got.percolation[0], &reference.percolation[0]);
        assert_eq!(p.wraps, q.wraps);
        for d in 0..3 {
            assert!(
                (p.index[d] - q.index[d]).abs() < 1e-9,
                "{:?} vs {:?}",
                p.index,
                q.index
            );
        }
        let (w, w0) = (got.w2_micro.unwrap(), reference.w2_micro.unwrap());
        assert!(rel(w, w0) < 1e-6, "{w} vs {w0}");
    }
}

#[test]
fn normalised_micro_work_of_affine_and_non_affine_increments() {
    // Random affine strains (all directions, loading and unloading) plus random non-affine
    // displacements of a jammed packing, 20 seeded draws. Hill's condition: a jammed elastic
    // packing is stable, its stiffness positive definite, so a purely affine increment in any
    // direction has W2μ > 0, and W2μ ≈ V δσ:δε puts the Nicot–Darve form W2μ / (V|δσ||δε|)
    // in (0, 1] up to terms of relative order overlap/d (the φ = 0.70 packing's geometric
    // stiffness and the rotation of its stress by the draw's antisymmetric part: up to 3 %
    // above 1 in these draws). With non-affine motion Cauchy–Schwarz bounds W2μ by both sums,
    // |W2μ| ≤ Σ_c |δf||δl| + Σ_p |δF||δu|, and the column is W2μ over the same scale.
    use rand::{Rng, SeedableRng};
    let base = jammed_packing();
    let a = build_record(&base);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..20 {
        let mut f = Matrix::identity();
        for v in f.iter_mut() {
            *v += 1e-4 * (2.0 * rng.gen::<f64>() - 1.0);
        }
        let affine = base.deformed(&f);
        let b = later(&a, &affine);
        let norm = increment(&a, &b).w2_micro_norm.unwrap();
        assert!(norm > 0.0 && norm < 1.05, "affine: {norm}");
        let mut moved = affine.clone();
        let mut du = Vec::with_capacity(moved.positions.len());
        for x in &mut moved.positions {
            let d = Vector::new(rng.gen(), rng.gen(), rng.gen()).map(|c| 2e-7 * (2.0 * c - 1.0));
            *x += d;
            du.push(d);
        }
        let mut b = later(&a, &moved);
        b.nonaffine_displacement = du;
        let row = increment(&a, &b);
        let w = micro_second_order_work(&a, &b).unwrap();
        assert!(w.particle_scale_j > 0.0);
        assert!(
            w.w2.abs() <= (w.contact_scale_j + w.particle_scale_j) * (1.0 + 1e-12),
            "with non-affine motion: {w:?}"
        );
        assert_eq!(row.w2_micro, Some(w.w2));
        let v = 0.5 * (a.volume_m3() + b.volume_m3());
        let scale = jam::criteria::second_order_work::nicot_darve_scale_j(&a, &b, v).unwrap();
        assert_eq!(row.w2_micro_norm, Some(w.w2 / scale));
    }
}

#[test]
fn love_weber_stress_of_one_frictional_contact_by_hand() {
    // Two spheres r = 1 mm along x at d = 1.99 mm in a 1 cm cube: f_n = 1 N. Add a tangential
    // force f_t = 0.2 N along y. σ = (1/V) sym(f ⊗ l): σ_xx = f_n d / V = 1.99e-3 / 1e-6 = 1990 Pa,
    // σ_xy = f_t d / 2V = 199 Pa, p = σ_xx / 3, q = −σ_xx / 2.
    let cell = Matrix::identity() * 1e-2;
    let cfg = Config::new(
        cell,
        vec![
            Vector::new(4e-3, 5e-3, 5e-3),
            Vector::new(5.99e-3, 5e-3, 5e-3),
        ],
        vec![1e-3, 1e-3],
    );
    let mut rec = build_record(&cfg);
    set_tangential(&mut rec, 0, Vector::new(0.0, 0.2, 0.0));
    refresh(&mut rec);
    let r = row(&rec, &[]);
    assert!(rel(r.sigma_xx, 1990.0) < 1e-9, "{}", r.sigma_xx);
    assert!(rel(r.sigma_xy, 199.0) < 1e-9, "{}", r.sigma_xy);
    assert!(r.sigma_yy.abs() < 1e-9 && r.sigma_xz.abs() < 1e-9);
    assert!(rel(r.p, 1990.0 / 3.0) < 1e-9);
    assert!(rel(r.q, -1990.0 / 2.0) < 1e-9);
    // |f_t| = 0.2 < μ f_n = 0.5: not sliding.
    assert_eq!(r.sliding_fraction, 0.0);
}

/// A jamming compression stage of six records whose k = 1 network is absent for the first two
/// and that of `row` afterwards; the percolation detectors' rows for it, by id.
fn percolation_detectors(row: &SeriesRow) -> Vec<(String, bool)> {
    use jam::criteria::detect::{detect_run, split_stages, DetectConfig};
    let cfg = DetectConfig {
        percolation_k: vec![1.0],
        ..DetectConfig::default()
    };
    let rows: Vec<SeriesRow> = (0..6)
        .map(|i| {
            let mut r = jam::criteria::testing::quiet_row(0, "compress", i, i as f64, 0.6);
            r.percolation = row.percolation.clone();
            if i < 2 {
                r.percolation[0].index = [0.0; 3];
                r.percolation[0].wraps = [false; 3];
            }
            r
        })
        .collect();
    detect_run(&split_stages(&rows).unwrap(), &cfg)
        .into_iter()
        .filter(|t| t.detector.starts_with("percolation"))
        .map(|t| (t.detector, t.fired))
        .collect()
}

#[test]
fn a_cluster_spanning_the_cell_without_wrapping_percolates_by_extent_only() {
    // Eight spheres r along z at spacing a = 1.8 r, each shifted by 0.3 r in x from the one
    // before (centre distance 1.825 r < 2r: seven equal contacts), in a cube of side 8a =
    // 14.4 r. Along z the chain spans 7a + 2r = 14.6 r ≥ L, so ξ_z / L ≥ 1; but the last
    // sphere and the image of the first are 2.1 r apart in x (distance 2.77 r > 2r): the
    // cluster does not close on itself across the boundary, it does not wrap.
    let r = 0.5e-3;
    let a = 1.8 * r;
    let side = 8.0 * a;
    let positions = (0..8)
        .map(|k| {
            Vector::new(
                0.3 * side + 0.3 * r * k as f64,
                0.5 * side,
                (k as f64 + 0.5) * a,
            )
        })
        .collect();
    let rec = build_record(&Config::new(
        Matrix::identity() * side,
        positions,
        vec![r; 8],
    ));
    assert_eq!(rec.contacts.len(), 7);
    let open = row(&rec, &[1.0]);
    let p = &open.percolation[0];
    assert_eq!(p.index[2], 1.0);
    assert_eq!(p.wraps, [false; 3]);
    assert!(
        rel(p.index[0], (2.1 * r + 2.0 * r) / side) < 1e-9,
        "{}",
        p.index[0]
    );
    let fired = percolation_detectors(&open);
    assert_eq!(
        fired,
        [
            ("percolation_k1".to_string(), false),
            ("percolation_k1_fragile".to_string(), true),
            ("percolation_k1_wrap".to_string(), false),
            ("percolation_k1_wrap_fragile".to_string(), false),
        ]
    );
    // Closed into the ring of `chain` (along x, through the boundary): it wraps, and both
    // fragile rules fire.
    let ring = row(&build_record(&chain(r, |_| 0.5 * side)), &[1.0]);
    assert_eq!(ring.percolation[0].wraps, [true, false, false]);
    let fired = percolation_detectors(&ring);
    assert_eq!(
        fired,
        [
            ("percolation_k1".to_string(), false),
            ("percolation_k1_fragile".to_string(), true),
            ("percolation_k1_wrap".to_string(), false),
            ("percolation_k1_wrap_fragile".to_string(), true),
        ]
    );
    // The simple cubic lattice wraps in all three directions: all four rules fire.
    let lattice = row(&build_record(&simple_cubic(4, A, R_SC)), &[1.0]);
    assert!(percolation_detectors(&lattice).iter().all(|(_, f)| *f));
}
