//! Smoke of the side-by-side harness (`bench/lammps-compare.sh --smoke`, jam side only): the
//! protocol runs, its physics is sane and 1 and 2 threads give the same bits.

use jam::engine::sample::Psd;
use jam_bench::lammps_compare::{lammps_input, run_jam, setup, CompareConfig};

#[test]
fn smoke_protocol_is_sane_and_independent_of_the_thread_count() {
    let psd = Psd::from_table_csv(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/data/toyoura_psd.csv"
    )))
    .unwrap();
    let cfg = CompareConfig::smoke();
    let s = setup(&cfg, &psd).unwrap();
    let a = run_jam(&s, 1, None).unwrap();
    assert!(
        a.reached_target,
        "no jamming within {} steps",
        cfg.max_compress_steps
    );
    let b = run_jam(&s, 2, Some(a.compress.steps)).unwrap();
    assert_eq!(a.fingerprint, b.fingerprint, "1 and 2 threads differ");
    assert_eq!(a.compress.series, b.compress.series);
    assert_eq!(a.shear.series, b.shear.series);

    // Compression: V shrinks by (1 − ε̇Δt)³ per step exactly, so φ = φ0 (1 − ε̇Δt)^(−3S).
    let first = a.compress.series[0];
    let end = *a.compress.series.last().unwrap();
    let expected = first.phi * (1.0 - cfg.compress_strain_per_step).powi(-3 * end.step as i32);
    assert!(
        (end.phi / expected - 1.0).abs() < 1e-12,
        "{} vs {expected}",
        end.phi
    );
    let p_target = cfg.target_reduced_pressure * cfg.kn_n_per_m / s.d50_m;
    assert!(
        end.p_pa >= p_target && end.p_pa < 3.0 * p_target,
        "p = {}",
        end.p_pa
    );
    // The stop came after an unjammed record (the flow), not in the start's impact.
    let p_unjammed = cfg.unjammed_reduced_pressure * cfg.kn_n_per_m / s.d50_m;
    assert!(a.compress.series.iter().any(|x| x.p_pa < p_unjammed));

    // Constant-volume triaxial: φ stays put to round-off while zz is compressed, so the
    // deviator q = σ_zz − (σ_xx + σ_yy)/2 becomes positive (σ_zz the largest stress).
    for x in &a.shear.series {
        assert!(
            (x.phi / end.phi - 1.0).abs() < 1e-12,
            "phi drifted to {}",
            x.phi
        );
    }
    let last = a.shear.series.last().unwrap();
    assert!(
        last.q_pa > 0.0 && last.p_pa > 0.0,
        "p = {}, q = {}",
        last.p_pa,
        last.q_pa
    );

    // The LAMMPS input repeats jam's step counts and time step.
    let input = lammps_input(&s, a.compress.steps, "packing.data");
    assert!(input.contains(&format!("run {}\n", a.compress.steps)));
    assert!(input.contains(&format!("run {}\n", cfg.shear_steps)));
    assert!(input.contains(&format!("timestep {:e}\n", s.dt_s)));
}

/// A record of the harness computes LAMMPS's thermo observables (φ and the pair stress, its
/// dashpot part summed over the engine's contacts in the store's order) unless `full_record`
/// asks for a full `Engine::record_into` (the dashpot part then summed in the record's order).
/// Observing changes no trajectory (the same final bits), and the two dashpot stresses are the
/// same terms in another order: equal to round-off at every record, while the dashpot's part
/// of p is itself not negligible in the flow (the impact at the start, the collisional flow).
#[test]
fn a_light_record_observes_what_a_full_record_does() {
    let psd = Psd::from_table_csv(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/data/toyoura_psd.csv"
    )))
    .unwrap();
    let mut cfg = CompareConfig::smoke();
    cfg.shear_steps = 200;
    let light = setup(&cfg, &psd).unwrap();
    cfg.full_record = true;
    let full = setup(&cfg, &psd).unwrap();
    let steps = 1500;
    let a = run_jam(&light, 1, Some(steps)).unwrap();
    let b = run_jam(&full, 1, Some(steps)).unwrap();
    assert_eq!(
        a.fingerprint, b.fingerprint,
        "a record changed the trajectory"
    );
    let (sa, sb) = (
        [&a.compress.series[..], &a.shear.series[..]].concat(),
        [&b.compress.series[..], &b.shear.series[..]].concat(),
    );
    assert_eq!(sa.len(), sb.len());
    let mut largest_dashpot_share: f64 = 0.0;
    for (x, y) in sa.iter().zip(&sb) {
        assert_eq!((x.step, x.phi.to_bits()), (y.step, y.phi.to_bits()));
        let scale = x.p_pa.abs().max(x.q_pa.abs()).max(1e-300);
        for (u, v) in [
            (x.p_pa, y.p_pa),
            (x.q_pa, y.q_pa),
            (x.p_dashpot_pa, y.p_dashpot_pa),
        ] {
            assert!(
                (u - v).abs() <= 1e-12 * scale,
                "step {}: {u} vs {v}",
                x.step
            );
        }
        if x.p_pa > 0.0 {
            largest_dashpot_share = largest_dashpot_share.max(x.p_dashpot_pa.abs() / x.p_pa);
        }
    }
    assert!(
        largest_dashpot_share > 1e-3,
        "the dashpot's part never mattered ({largest_dashpot_share:e}): nothing was compared"
    );
}
