//! Symmetries of the engine: translation by a cell vector or any vector, relabelling,
//! symmetric stress in equilibrium, a contact-free gas under homogeneous deformation,
//! checkpoint round trips and thread-count independence, bit for bit where it must be.

use jam::engine::sample::Packing;
use jam::engine::testing::{compress_frictionless, random_gas};
use jam::engine::{CellControl, Damping, Engine, EngineParams, Material, TimeStep};
use jam::math::{Matrix, Vector};

const KN: f64 = 1.0e5;
const D: f64 = 1.0e-3;

fn frictional() -> Material {
    Material {
        kn_n_per_m: KN,
        ks_n_per_m: 0.5 * KN,
        friction: 0.3,
    }
}

fn params(alpha: f64) -> EngineParams {
    EngineParams {
        time_step: TimeStep::Auto(0.1),
        damping: Damping {
            local_alpha: alpha,
            ..Damping::default()
        },
        ..EngineParams::default()
    }
}

fn dense(n: usize, seed: u64) -> Packing {
    let gas = random_gas(n, 0.3, D, 0.2, 2650.0, seed).unwrap();
    compress_frictionless(&gas, KN, 1e-3, 2e-5).unwrap()
}

/// A packing sheared with friction for `steps`, so contacts carry tangential history.
fn sheared(p: &Packing, steps: u64) -> Engine {
    let mut e = Engine::new(p, frictional(), params(0.2)).unwrap();
    e.set_control(CellControl::simple_shear(1e-4 / e.dt_s()))
        .unwrap();
    e.run(steps).unwrap();
    e
}

fn max_rel_diff(a: &[Vector], b: &[Vector]) -> f64 {
    let scale = a.iter().map(|v| v.norm()).fold(0.0, f64::max);
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / scale)
        .fold(0.0, f64::max)
}

#[test]
fn translation_and_relabelling_leave_forces_and_stress_unchanged() {
    let p = dense(400, 1);
    let base = sheared(&p, 300).record();
    assert!(
        base.contacts.len() > 600,
        "{} contacts",
        base.contacts.len()
    );
    assert!(base
        .contacts
        .iter()
        .any(|c| c.tangential_force.norm() > 0.0));
    // By a cell vector, and by an arbitrary vector.
    let shifts = [
        p.cell.column(0) + p.cell.column(2),
        Vector::new(0.37, -0.21, 0.55) * p.cell[(0, 0)],
    ];
    for (k, shift) in shifts.iter().enumerate() {
        let mut q = p.clone();
        q.positions.iter_mut().for_each(|x| *x += shift);
        let r = sheared(&q, 300).record();
        let df = max_rel_diff(&base.contact_force, &r.contact_force);
        let ds = (base.stress_contact - r.stress_contact).norm() / base.stress_contact.norm();
        println!("shift {k}: force diff {df:.2e}, stress diff {ds:.2e}");
        assert!(df < 1e-9 && ds < 1e-10, "shift {k}: {df:e} {ds:e}");
        assert_eq!(base.contacts.len(), r.contacts.len());
    }
    // Relabelling: reverse the particle order.
    let n = p.radii.len();
    let mut q = p.clone();
    q.positions.reverse();
    q.radii.reverse();
    let r = sheared(&q, 300).record();
    let permuted: Vec<Vector> = (0..n).map(|k| r.contact_force[n - 1 - k]).collect();
    let df = max_rel_diff(&base.contact_force, &permuted);
    let ds = (base.stress_contact - r.stress_contact).norm() / base.stress_contact.norm();
    println!("relabel: force diff {df:.2e}, stress diff {ds:.2e}");
    assert!(df < 1e-9 && ds < 1e-10, "relabel: {df:e} {ds:e}");
}

/// The record's contacts are what the criteria recompute from: compressive, branch vectors
/// consistent with wrapped positions and images, and their Love–Weber sum equal to the stress.
#[test]
fn record_contacts_reproduce_the_stress_and_the_geometry() {
    let p = dense(300, 4);
    let r = sheared(&p, 300).record();
    let v = r.volume_m3();
    let mut s = Matrix::zeros();
    for c in &r.contacts {
        assert!(c.force.dot(&c.branch) > 0.0 && c.i < c.j);
        let img = Vector::new(c.image[0] as f64, c.image[1] as f64, c.image[2] as f64);
        let l = r.positions[c.j as usize] + r.cell * img - r.positions[c.i as usize];
        assert!((l - c.branch).norm() < 1e-12 * D);
        let overlap = r.radii[c.i as usize] + r.radii[c.j as usize] - l.norm();
        assert!((overlap - c.overlap_m).abs() < 1e-12 * D);
        assert!(c.tangential_force.dot(&c.branch).abs() < 1e-9 * c.force.norm() * D);
        s += c.force * c.branch.transpose() / v;
    }
    let s = (s + s.transpose()) * 0.5;
    let err = (s - r.stress_contact).norm() / r.stress_contact.norm();
    println!("Love-Weber from record contacts vs engine stress: {err:.2e}");
    assert!(err < 1e-12, "{err:e}");
    // Particle resultants are the sums of the contact forces (j receives +f, i receives −f).
    assert!(assert_resultants_sum_contacts(&r) > 0.0);
}

#[test]
fn stress_is_symmetric_in_rotational_equilibrium() {
    let p = dense(400, 2);
    let mut e = sheared(&p, 300);
    let raw = e.stress_contact_unsymmetrised_pa();
    let asym_sheared = (raw - raw.transpose()).norm() / raw.norm();
    e.set_control(CellControl::hold()).unwrap();
    e.set_damping(Damping {
        local_alpha: 0.7,
        ..Damping::default()
    })
    .unwrap();
    e.run(20_000).unwrap();
    let raw = e.stress_contact_unsymmetrised_pa();
    let asym = (raw - raw.transpose()).norm() / raw.norm();
    println!("antisymmetric part / |sigma|: sheared {asym_sheared:.2e}, relaxed {asym:.2e}");
    assert!(asym < 1e-4, "{asym:e}");
    assert!(e.observables().p_pa > 0.0);
}

#[test]
fn contact_free_gas_deforms_affinely_with_zero_fluctuations() {
    let gas = random_gas(200, 0.003, D, 0.2, 2650.0, 5).unwrap();
    let mut e = Engine::new(&gas, frictional(), params(0.0)).unwrap();
    let r0 = e.record();
    let dt = e.dt_s();
    let mut ctl = CellControl::isotropic_strain_rate(2e-5 / dt);
    ctl.shear_rate_xz_per_s = 1e-4 / dt;
    e.set_control(ctl).unwrap();
    for _ in 0..3000 {
        e.step().unwrap();
        assert_eq!(e.observables().n_contacts, 0);
    }
    let r = e.record();
    assert_eq!(r.e_kin, 0.0);
    assert!(r.velocities.iter().all(|v| *v == Vector::zeros()));
    // Unwrapped positions follow x = F x0 with F = H H0⁻¹.
    let f = r.cell * r0.cell.try_inverse().unwrap();
    let unwrap = |rec: &jam::engine::record::Record, k: usize| {
        let w = rec.wraps[k];
        rec.positions[k] + rec.cell * Vector::new(w[0] as f64, w[1] as f64, w[2] as f64)
    };
    let mut err: f64 = 0.0;
    for k in 0..200 {
        err = err.max((unwrap(&r, k) - f * unwrap(&r0, k)).norm() / r.cell[(0, 0)]);
    }
    println!("affine error {err:.2e}, gamma {}", e.observables().gamma);
    assert!(err < 1e-12, "{err:e}");
    // Each step adds Δt γ̇ H_zz,old to H_xz while H_zz shrinks by f = 1 − 2e-5, so
    // γ = H_xz/H_zz grows by Δt γ̇ / f per step: γ = 3000 · 1e-4 / f.
    assert!((e.observables().gamma - 0.3 / (1.0 - 2e-5)).abs() < 1e-12);
}

#[test]
fn checkpoint_round_trip_is_bit_identical() {
    let p = dense(300, 3);
    let mut a = Engine::new(&p, frictional(), params(0.1)).unwrap();
    a.set_control(CellControl::drained_triaxial(
        2e-5 / a.dt_s(),
        2e4,
        1e-4 / a.dt_s(),
    ))
    .unwrap();
    a.run(500).unwrap();
    let bytes = a.checkpoint();
    let mut b = Engine::restore(&bytes).unwrap();
    assert_eq!(b.checkpoint(), bytes, "restore then save changes the bytes");
    a.run(2000).unwrap();
    b.run(2000).unwrap();
    let (ra, rb) = (a.record(), b.record());
    for k in 0..ra.positions.len() {
        for c in 0..3 {
            assert_eq!(ra.positions[k][c].to_bits(), rb.positions[k][c].to_bits());
            assert_eq!(ra.velocities[k][c].to_bits(), rb.velocities[k][c].to_bits());
            assert_eq!(ra.spins[k][c].to_bits(), rb.spins[k][c].to_bits());
        }
    }
    assert_eq!(a.checkpoint(), b.checkpoint());
    assert!(ra
        .contacts
        .iter()
        .any(|c| c.sliding || c.tangential_force.norm() > 0.0));
    // Damaged input is an error, not a panic.
    assert!(Engine::restore(&bytes[..bytes.len() / 2]).is_err());
    assert!(Engine::restore(b"not a checkpoint").is_err());
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    // 6000 particles: several contact chunks and particle blocks, so the pool really splits.
    let gas = random_gas(6000, 0.3, D, 0.3, 2650.0, 7).unwrap();
    let run = |threads: usize| -> Vec<u8> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut e = Engine::new(&gas, frictional(), params(0.1)).unwrap();
            e.set_control(CellControl::isotropic_strain_rate(1e-4 / e.dt_s()))
                .unwrap();
            e.run(1500).unwrap();
            assert!(e.observables().n_contacts > 1000);
            e.checkpoint()
        })
    };
    assert!(run(1) == run(2));
}

/// On one thread the force pass adds each share that crosses into a later block at once
/// (`contact::store::blocks_in_order`), on more it leaves it in a buffer for a second pass:
/// the same additions in the same order. A run that changes its thread count between
/// stretches (1, 2, 1, 2 threads) keeps the bits of one on two threads throughout, so the
/// buffer is right again whenever the parallel pass takes over from the one-thread pass.
#[test]
fn a_run_may_change_its_thread_count_between_steps() {
    let gas = random_gas(6000, 0.3, D, 0.3, 2650.0, 11).unwrap();
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
        })
        .collect();
    let new_engine = || {
        let mut e = Engine::new(&gas, frictional(), params(0.1)).unwrap();
        e.set_control(CellControl::isotropic_strain_rate(1e-4 / e.dt_s()))
            .unwrap();
        e
    };
    let (mut a, mut b) = (new_engine(), new_engine());
    for (stretch, steps) in [400, 400, 400, 300].into_iter().enumerate() {
        pools[stretch % 2].install(|| a.run(steps)).unwrap();
        pools[1].install(|| b.run(steps)).unwrap();
        assert!(a.checkpoint() == b.checkpoint(), "after stretch {stretch}");
    }
    assert!(a.observables().n_contacts > 1000);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut p = random_gas(50, 0.05, D, 0.0, 2650.0, 9).unwrap();
    let ok = Engine::new(&p, frictional(), params(0.0));
    assert!(ok.is_ok());
    let too_big = EngineParams {
        time_step: TimeStep::Auto(0.8),
        ..params(0.0)
    };
    let err = Engine::new(&p, frictional(), too_big)
        .unwrap_err()
        .to_string();
    assert!(err.contains("time step"), "{err}");
    p.cell = Matrix::identity() * 3.0 * D;
    let err = Engine::new(&p, frictional(), params(0.0))
        .unwrap_err()
        .to_string();
    assert!(err.contains("4 x the largest particle diameter"), "{err}");
    p.radii[0] = -1.0;
    assert!(Engine::new(&p, frictional(), params(0.0)).is_err());
}

/// The overlapping pairs of spheres in a periodic cell, by brute force over all pairs and the
/// nearest image, in (i, j) order.
fn overlapping_pairs(cell: &Matrix, positions: &[Vector], radii: &[f64]) -> Vec<(u32, u32)> {
    let h_inv = cell.try_inverse().unwrap();
    let mut pairs = Vec::new();
    for i in 0..radii.len() {
        for j in i + 1..radii.len() {
            let ds = h_inv * (positions[j] - positions[i]);
            let l = cell * ds.map(|x| x - x.round());
            if l.norm() < radii[i] + radii[j] {
                pairs.push((i as u32, j as u32));
            }
        }
    }
    pairs
}

/// Each particle's resultant in a record is the sum of its contact forces (j receives +f, i
/// −f), to 1e-12 of the largest resultant. Returns that largest resultant.
fn assert_resultants_sum_contacts(r: &jam::engine::record::Record) -> f64 {
    let mut fsum = vec![Vector::zeros(); r.positions.len()];
    for c in &r.contacts {
        fsum[c.j as usize] += c.force;
        fsum[c.i as usize] -= c.force;
    }
    let scale = r.contact_force.iter().map(|f| f.norm()).fold(0.0, f64::max);
    for (k, (a, b)) in fsum.iter().zip(&r.contact_force).enumerate() {
        let d = (a - b).norm();
        assert!(d < 1e-12 * scale || d == 0.0, "particle {k}: {a} vs {b}");
    }
    scale
}

/// The engine keeps its particles in a spatial (Morton) order inside; what it hands out — the
/// record and a packing — is in the order of the packing it was built from, and the record's
/// contacts are exactly the overlapping pairs of that packing (brute force over all pairs and
/// the nearest image), sorted by (i, j).
#[test]
fn records_and_packings_come_back_in_the_input_order() {
    let p = dense(300, 5);
    let e = Engine::new(&p, frictional(), params(0.2)).unwrap();
    let r = e.record();
    let h_inv = p.cell.try_inverse().unwrap();
    for k in 0..p.radii.len() {
        assert_eq!(r.radii[k], p.radii[k]);
        // Same point modulo the cell.
        let ds = h_inv * (r.positions[k] - p.positions[k]);
        let off = ds.map(|x| x - x.round());
        assert!((p.cell * off).norm() < 1e-12 * D, "particle {k} moved");
    }
    let brute = overlapping_pairs(&p.cell, &p.positions, &p.radii);
    let listed: Vec<_> = r.contacts.iter().map(|c| (c.i, c.j)).collect();
    assert!(brute.len() > 300, "{} contacts", brute.len());
    assert_eq!(listed, brute);
    for c in &r.contacts {
        let img = Vector::new(c.image[0] as f64, c.image[1] as f64, c.image[2] as f64);
        let l = r.positions[c.j as usize] + r.cell * img - r.positions[c.i as usize];
        assert!((l - c.branch).norm() < 1e-12 * D);
        assert!(c.force.dot(&c.branch) > 0.0);
    }
    let back = e.to_packing();
    assert_eq!(back.radii, p.radii);
    for k in 0..p.radii.len() {
        let rel = (back.density_kg_per_m3[k] - p.density_kg_per_m3[k]).abs();
        assert!(rel < 1e-12 * p.density_kg_per_m3[k]);
    }
}

/// The record's order of the listed pairs is made once per build of the store's index and
/// kept between builds. Through a compression that rebuilds the neighbour list many times
/// and re-sorts the particles (every 8th build), each record still holds exactly the
/// overlapping pairs of its own positions, in (i, j) order of the input numbering, and their
/// forces still sum to each particle's resultant.
#[test]
fn records_keep_the_input_order_across_builds_and_re_sorts() {
    let gas = random_gas(400, 0.3, D, 0.3, 2650.0, 21).unwrap();
    let mut e = Engine::new(&gas, frictional(), params(0.1)).unwrap();
    e.set_control(CellControl::isotropic_strain_rate(1e-4 / e.dt_s()))
        .unwrap();
    let builds0 = e.neighbor_builds();
    let (mut checked, mut most, mut sheared) = (0, 0, false);
    // A record refilled again and again (`record_into`), with another size each time, must be
    // the fresh record to the bit.
    let mut reused = e.record();
    while e.neighbor_builds() < builds0 + 20 {
        e.run(150).unwrap();
        // Compressed into contact, then sheared at constant volume (the list keeps changing).
        if !sheared && e.n_contacts() > 400 {
            e.set_control(CellControl::simple_shear(1e-4 / e.dt_s()))
                .unwrap();
            sheared = true;
        }
        // Twice between the same two builds (the kept order), and after each new one.
        for _ in 0..2 {
            let r = e.record();
            e.record_into(&mut reused);
            assert_eq!(
                serde_json::to_string(&reused).unwrap(),
                serde_json::to_string(&r).unwrap(),
                "record_into at step {}",
                r.step
            );
            let listed: Vec<_> = r.contacts.iter().map(|c| (c.i, c.j)).collect();
            let brute = overlapping_pairs(&r.cell, &r.positions, &r.radii);
            assert_eq!(listed, brute, "at step {}", r.step);
            assert_resultants_sum_contacts(&r);
            most = most.max(listed.len());
            checked += 1;
            e.run(1).unwrap();
        }
    }
    assert!(
        sheared && checked >= 20 && most > 300,
        "{checked} records, at most {most} contacts"
    );
}

/// With several particle blocks (3,000 particles, blocks of 1,024), many contacts join two
/// blocks and reach their second particle through the force pass's cross-block buffer: every
/// particle's resultant must still be the sum of its contact forces (j receives +f, i −f).
#[test]
fn particle_resultants_sum_their_contacts_across_blocks() {
    let gas = random_gas(3000, 0.3, D, 0.3, 2650.0, 11).unwrap();
    let mut e = Engine::new(&gas, frictional(), params(0.1)).unwrap();
    e.set_control(CellControl::isotropic_strain_rate(1e-4 / e.dt_s()))
        .unwrap();
    // Checked twice: with few of the listed pairs touching (the sparse screen, whose gather
    // of cross-block shares passes by the pairs apart) and with many (the dense one).
    let mut fractions = Vec::new();
    for steps in [1200, 550] {
        e.run(steps).unwrap();
        fractions.push(e.n_contacts() as f64 / e.n_candidate_pairs() as f64);
        let r = e.record();
        assert!(r.contacts.len() > 300, "{} contacts", r.contacts.len());
        assert!(assert_resultants_sum_contacts(&r) > 0.0);
    }
    assert!(
        fractions[0] < 0.2 && fractions[1] > 0.2,
        "touching fractions {fractions:?}"
    );
}

/// `Engine::advance` defers a step's second half kick to the next step's first pass; settled
/// at any points (records, setters), it must give `Engine::step`'s numbers bit for bit: through
/// a sparse gas, a compression into contact (the dense screen), local damping and drag, a
/// change of damping between steps, a rectangular cell (diagonal H) and simple shear (a general
/// H). 2,500 spheres: three particle blocks, so pairs cross between blocks. Run with drag,
/// without it (the drift's four-lane pass for a rectangular cell) and without local damping.
#[test]
fn deferred_half_kick_gives_the_steps_numbers_bit_for_bit() {
    let mut with_drag = params(0.1);
    with_drag.damping.background_drag = 0.02;
    let n_contacts = deferred_half_kick_matches_step(with_drag);
    // (touching, listed) pairs after each stage of the run with drag: the compression went
    // from a gas into contact, more than 20 % of the listed pairs touching (the dense screen
    // and gather); the shear stages relax it below (the sparse ones).
    let fraction = |(touching, listed): (usize, usize)| touching as f64 / listed as f64;
    assert!(fraction(n_contacts[0]) > 0.2, "{n_contacts:?}");
    assert!(fraction(n_contacts[2]) < 0.2, "{n_contacts:?}");
    for p in [params(0.1), params(0.0)] {
        deferred_half_kick_matches_step(p);
    }
}

/// The stages of the bit-for-bit comparisons below, at a strain of 1e-4 per step: a gas
/// compressed isotropically into contact for 1,700 steps, then `shear_steps` of simple shear
/// and as many of constant-volume triaxial shear.
fn gas_compressed_then_sheared(e: &Engine, shear_steps: u64) -> [(CellControl, u64); 3] {
    let rate = 1e-4 / e.dt_s();
    [
        (CellControl::isotropic_strain_rate(rate), 1700),
        (CellControl::simple_shear(rate), shear_steps),
        (CellControl::constant_volume_triaxial(rate), shear_steps),
    ]
}

/// The stages of [`deferred_half_kick_gives_the_steps_numbers_bit_for_bit`] under `params`;
/// returns the (touching, listed) pairs after each.
fn deferred_half_kick_matches_step(params: EngineParams) -> Vec<(usize, usize)> {
    let gas = random_gas(2500, 0.3, D, 0.3, 2650.0, 11).unwrap();
    let mut a = Engine::new(&gas, frictional(), params).unwrap();
    let mut b = a.clone();
    let stages = gas_compressed_then_sheared(&a, 300);
    let mut n_contacts = Vec::new();
    for (k, (control, steps)) in stages.into_iter().enumerate() {
        a.set_control(control).unwrap();
        b.set_control(control).unwrap();
        for s in 1..=steps {
            a.step().unwrap();
            b.advance().unwrap();
            if s % 97 == 0 {
                b.settle().unwrap();
                assert!(a.checkpoint() == b.checkpoint(), "stage {k}, step {s}");
            }
            if k == 1 && s == 150 {
                // A setter settles first, so the pending kick keeps the damping of its step.
                let damping = Damping {
                    local_alpha: 0.3,
                    ..a.params().damping
                };
                a.set_damping(damping).unwrap();
                b.set_damping(damping).unwrap();
            }
        }
        b.settle().unwrap();
        assert!(a.checkpoint() == b.checkpoint(), "after stage {k}");
        n_contacts.push((a.n_contacts(), a.n_candidate_pairs()));
    }
    n_contacts
}

#[test]
#[should_panic(expected = "unsettled engine")]
fn an_unsettled_engine_refuses_to_be_recorded() {
    let gas = random_gas(300, 0.3, D, 0.3, 2650.0, 12).unwrap();
    let mut e = Engine::new(&gas, frictional(), params(0.0)).unwrap();
    e.advance().unwrap();
    let _ = e.record();
}

/// The reach ladder (`contact::store`): a step's force pass reads only the listed pairs whose
/// gap at the neighbour build is within their spheres' allowances (each sphere's motion since
/// the build plus a rung, and the strain term plus a rung), and must give the
/// numbers of the pass that screens every pair, bit for bit: through a gas compressed into
/// contact (the dense screen), simple shear and constant-volume triaxial shear (the sparse
/// one, relaxed), across neighbour rebuilds and reorderings, three particle blocks. The
/// ladder must also have skipped pairs: in the relaxed shear most listed pairs are apart and
/// farther than their allowances, so fewer than 80 % of them are read at some step.
#[test]
fn reach_ladder_reads_fewer_pairs_and_gives_the_same_bits() {
    let gas = random_gas(2500, 0.3, D, 0.3, 2650.0, 13).unwrap();
    let mut a = Engine::new(&gas, frictional(), params(0.1)).unwrap();
    let mut b = a.clone();
    b.set_reach_ladder(false);
    let stages = gas_compressed_then_sheared(&a, 400);
    let builds0 = a.neighbor_builds();
    let mut least_read = 1.0f64;
    for (k, (control, steps)) in stages.into_iter().enumerate() {
        a.set_control(control).unwrap();
        b.set_control(control).unwrap();
        for s in 1..=steps {
            a.advance().unwrap();
            b.advance().unwrap();
            assert_eq!(b.n_pairs_read(), None);
            if let Some(read) = a.n_pairs_read() {
                least_read = least_read.min(read as f64 / a.n_candidate_pairs() as f64);
            }
            if s % 50 == 0 {
                a.settle().unwrap();
                b.settle().unwrap();
                assert!(a.checkpoint() == b.checkpoint(), "stage {k}, step {s}");
            }
        }
    }
    assert!(
        a.neighbor_builds() - builds0 >= 3,
        "{} builds",
        a.neighbor_builds() - builds0
    );
    assert!(
        least_read < 0.8,
        "the ladder read {least_read:.2} of the pairs at least"
    );
}

/// `Engine::set_elastic_sums_every_step(false)`: the force pass of a strain-controlled step
/// leaves `Σ f ⊗ l`, the elastic energy and `Σ k_n |l|²` to the read that asks for them, which
/// forms them from the pass's records. Every read must give the numbers of the pass that sums
/// them, bit for bit: the stress, the energy and the checkpoint (which holds all three sums),
/// read at irregular steps with the kick pending or settled, through a gas compressed into
/// contact, simple shear and constant-volume triaxial shear, then an isotropic stress servo
/// (whose passes sum them, since the servo reads them every step), on one thread and on two;
/// and a pass of a strain-controlled step must have left them, one of the servo's not.
#[test]
fn elastic_sums_left_to_their_reads_are_the_passes_bit_for_bit() {
    let gas = random_gas(2500, 0.3, D, 0.3, 2650.0, 14).unwrap();
    let mut a = Engine::new(&gas, frictional(), params(0.1)).unwrap();
    let mut b = a.clone();
    b.set_elastic_sums_every_step(false);
    let mut c = b.clone();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let stages = gas_compressed_then_sheared(&a, 300);
    let (mut left, mut servo_left) = (0, 0);
    for k in 0..stages.len() + 1 {
        let (control, steps) = if k < stages.len() {
            stages[k]
        } else {
            // The servo holds the mean stress the shear left.
            let p = a.stress_contact_pa().trace() / 3.0;
            (CellControl::consolidation(p, 1e-4 / a.dt_s()), 300)
        };
        for e in [&mut a, &mut b] {
            e.set_control(control).unwrap();
        }
        two.install(|| c.set_control(control)).unwrap();
        for s in 1..=steps {
            a.advance().unwrap();
            b.advance().unwrap();
            two.install(|| c.advance()).unwrap();
            if k < stages.len() {
                left += b.elastic_sums_left() as u32;
            } else {
                servo_left += b.elastic_sums_left() as u32;
            }
            if s % 37 == 0 {
                // Pending kick: the stress and the energy may be read.
                let sa = a.stress_contact_pa();
                assert!(sa == b.stress_contact_pa(), "stage {k}, step {s}");
                assert!(
                    sa == two.install(|| c.stress_contact_pa()),
                    "stage {k}, step {s}"
                );
            }
            if s % 53 == 0 {
                for e in [&mut a, &mut b] {
                    e.settle().unwrap();
                }
                two.install(|| c.settle()).unwrap();
                let ea = a.potential_energy_j();
                assert!(ea > 0.0 || k == 0, "stage {k}, step {s}: E = {ea}");
                assert_eq!(ea.to_bits(), b.potential_energy_j().to_bits());
                assert_eq!(ea.to_bits(), c.potential_energy_j().to_bits());
                let ca = a.checkpoint();
                assert!(ca == b.checkpoint(), "stage {k}, step {s}");
                assert!(ca == two.install(|| c.checkpoint()), "stage {k}, step {s}");
            }
        }
    }
    for e in [&mut a, &mut b] {
        e.settle().unwrap();
    }
    two.install(|| c.settle()).unwrap();
    assert!(a.checkpoint() == b.checkpoint() && a.checkpoint() == c.checkpoint());
    let strain_steps: u64 = stages.iter().map(|s| s.1).sum();
    // Every strain-controlled pass left them; none of the servo's did.
    assert_eq!(left as u64, strain_steps);
    assert_eq!(servo_left, 0);
}

/// A step that fails before its force pass (here the cell shrinks below four largest
/// diameters in one step) has moved the particles, so elastic sums that the last pass left and
/// no read formed cannot be formed any more: a read then finds them NaN, never numbers mixed
/// from two states. Sums a read had formed stay the last pass's, as summed ones do (the
/// energy, here; the stress is divided by the new volume, as it was before the change).
#[test]
fn elastic_sums_left_by_a_pass_are_nan_after_a_step_that_fails_before_its_own() {
    let mut held = Engine::new(&dense(300, 15), frictional(), params(0.0)).unwrap();
    held.set_elastic_sums_every_step(false);
    held.run(10).unwrap();
    let mut formed = held.clone();
    let stress = formed.stress_contact_pa();
    assert!(stress.trace() > 0.0, "a packing in contact: {stress}");
    let energy = formed.potential_energy_j();
    for e in [&mut held, &mut formed] {
        // One step shrinks the cell to a tenth.
        e.set_control(CellControl::isotropic_strain_rate(0.9 / e.dt_s()))
            .unwrap();
        assert!(e.advance().is_err());
    }
    assert!(held.stress_contact_pa().iter().all(|x| x.is_nan()));
    assert!(held.potential_energy_j().is_nan());
    // (The stress is the sum over the volume of the cell, which the failed step changed.)
    assert_eq!(formed.potential_energy_j().to_bits(), energy.to_bits());
    assert!(formed.stress_contact_pa().iter().all(|x| x.is_finite()));
}
