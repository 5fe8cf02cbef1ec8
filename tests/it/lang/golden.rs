//! Every example of the language spec compiles, and its program matches a reviewed golden
//! file in `tests/lang/golden/` (regenerate with `JAM_UPDATE_GOLDEN=1`, then review the diff).
//! Beside the golden comparison, the SI values a physicist checks by hand are asserted here.

use jam::program::*;
use std::path::Path;

fn compiled(path: &str) -> Program {
    compile_file(Path::new(path)).unwrap_or_else(|ds| {
        panic!(
            "{path}:\n{}",
            ds.iter().map(|d| d.render()).collect::<String>()
        )
    })
}

fn golden(name: &str, program: &Program) {
    let json = serde_json::to_string_pretty(program).expect("serialise") + "\n";
    let path = format!("tests/lang/golden/{name}.json");
    if std::env::var_os("JAM_UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, &json).expect("write golden");
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert!(
        json == want,
        "{name}: compiled program differs from {path}:\n{json}"
    );
}

const PAPER: [&str; 5] = [
    "g1_frictionless_isotropic",
    "g2_frictional_isotropic",
    "g3_shear_jamming",
    "g4_cyclic_liquefaction",
    "g5_static_liquefaction",
];

const SPEC: [&str; 7] = [
    "blocks_example",
    "psd_mono",
    "psd_uniform",
    "psd_bidisperse",
    "psd_lognormal",
    "sample_from_lammps",
    "sweep_example",
];

#[test]
fn paper_experiments_match_their_golden_programs() {
    for name in PAPER {
        golden(name, &compiled(&format!("experiments/paper/{name}.jam")));
    }
}

#[test]
fn spec_examples_match_their_golden_programs() {
    for name in SPEC {
        golden(name, &compiled(&format!("tests/lang/spec/{name}.jam")));
    }
    golden("quickstart", &compiled("experiments/quickstart.jam"));
}

#[test]
fn group_one_in_si_units() {
    let p = compiled("experiments/paper/g1_frictionless_isotropic.jam");
    assert_eq!(p.runs.len(), 1);
    let run = &p.runs[0];
    assert_eq!(run.id, "base");
    let SampleSpec::Generate {
        particles,
        psd,
        density_kg_per_m3,
        phi0,
        seed,
    } = &run.sample
    else {
        panic!("generated sample expected")
    };
    assert_eq!(
        (*particles, *density_kg_per_m3, *phi0, *seed),
        (20186, 2650.0, 0.5, 1)
    );
    let Psd::Table { rows, .. } = psd else {
        panic!("table psd")
    };
    // experiments/data/toyoura_psd.csv: 8 sieves from 0.100 mm (0 %) to 0.355 mm (100 %).
    assert_eq!(rows.len(), 8);
    assert_eq!(
        rows[0],
        PsdRow {
            diameter_m: 0.0001,
            percent_passing: 0.0
        }
    );
    assert_eq!(
        rows[7],
        PsdRow {
            diameter_m: 0.000355,
            percent_passing: 100.0
        }
    );
    let m = &run.material;
    assert_eq!((m.kn_n_per_m, m.ks_n_per_m, m.friction), (1e8, 6.67e7, 0.0));
    assert_eq!(
        m.damping,
        Damping {
            local: 0.1,
            viscous: 0.0,
            background: 0.0
        }
    );
    let kinds: Vec<StageKind> = run.stages.iter().map(|s| s.kind).collect();
    use StageKind::*;
    assert_eq!(kinds, [Compress, Relax, Compress, Decompress]);
    // 0.025 m/s boundary velocity, compression positive; decompression negative.
    assert_eq!(
        run.stages[0].control,
        CellControl::isotropic(AxisControl::Velocity {
            velocity_m_per_s: 0.025
        })
    );
    assert_eq!(
        run.stages[3].control,
        CellControl::isotropic(AxisControl::Velocity {
            velocity_m_per_s: -0.025
        })
    );
    let reach = |i: usize| run.stages[i].stop.as_ref().unwrap().any.clone();
    assert_eq!(
        reach(0),
        [StopAtom::Reach {
            quantity: "phi".into(),
            value: 0.63
        }]
    );
    assert_eq!(
        reach(3),
        [StopAtom::Reach {
            quantity: "phi".into(),
            value: 0.63
        }]
    );
    // Max bound: 3 × |ln(φ_target/φ_start)| of volumetric strain: 3 ln(0.63/0.5) = 0.69333.
    let m0 = run.stages[0].max_bound.as_ref().unwrap();
    assert_eq!(m0.quantity, "eps_v_stage");
    assert!((m0.value - 3.0 * (0.63f64 / 0.5).ln()).abs() < 1e-15);
    // Stage 3 starts where stage 1 ended (relax keeps φ): 3 ln(0.66/0.63) = 0.13956.
    assert!(
        (run.stages[2].max_bound.as_ref().unwrap().value - 3.0 * (0.66f64 / 0.63).ln()).abs()
            < 1e-15
    );
    assert_eq!(run.record, RecordRule::Phi { dphi: 0.0001 });
    assert_eq!(run.detect, DetectSpec::default());
}

#[test]
fn group_three_depends_on_group_two_save() {
    let p = compiled("experiments/paper/g3_shear_jamming.jam");
    let run = &p.runs[0];
    let dep = run.depends_on.as_ref().expect("dependency");
    assert_eq!(dep.save_label, "phi_0.6164");
    assert_eq!(dep.run_id, "base");
    assert!(dep.file.ends_with("g2_frictional_isotropic.jam"));
    let st = &run.stages[0];
    assert_eq!(st.kind, StageKind::Triaxial);
    // Constant-volume triaxial compression at 0.85/s: z strain rate +0.85, x and y share the
    // rate that keeps the volume (−0.425 each).
    assert_eq!(
        st.control.axes[2],
        AxisControl::StrainRate { rate_per_s: 0.85 }
    );
    assert_eq!(st.control.axes[0], AxisControl::ConstantVolume);
    assert_eq!(
        st.stop.as_ref().unwrap().any,
        [StopAtom::Reach {
            quantity: "eps_a_stage".into(),
            value: 0.15
        }]
    );
    // 0.01 % strain = 1e-4.
    assert_eq!(run.record, RecordRule::Strain { dstrain: 1e-4 });
}

#[test]
fn group_four_sweep_and_cyclic_stage() {
    let p = compiled("experiments/paper/g4_cyclic_liquefaction.jam");
    let ids: Vec<&str> = p.runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["q_cyc=10kPa", "q_cyc=5kPa"]);
    for (run, q) in p.runs.iter().zip([10_000.0, 5_000.0]) {
        let cyc = run
            .stages
            .iter()
            .find(|s| s.kind == StageKind::Cyclic)
            .unwrap();
        // omega = 10pi rad/s: a 0.2 s period.
        assert_eq!(
            cyc.control.axes[2],
            AxisControl::CyclicDeviator {
                amplitude_pa: q,
                omega_rad_per_s: 10.0 * std::f64::consts::PI,
                gain: 0.02,
                max_rate_per_s: 1.0,
            }
        );
        assert_eq!(
            cyc.stop.as_ref().unwrap().any,
            [
                StopAtom::Unjammed,
                StopAtom::Compare {
                    quantity: "eps_a_stage".into(),
                    op: Compare::Greater,
                    value: 0.05,
                    abs: true
                },
                StopAtom::Reach {
                    quantity: "cycle".into(),
                    value: 50.0
                },
            ]
        );
        assert_eq!(
            run.stages[0].material_change,
            Some(MaterialChange::Friction { value: 0.1 })
        );
        let cons = &run.stages[1];
        assert_eq!(cons.p_target_pa, Some(1e5));
        assert_eq!(
            cons.control,
            CellControl::isotropic(AxisControl::StressServo {
                target_pa: 1e5,
                max_rate_per_s: 1.0
            })
        );
    }
    assert_eq!(p.runs[0].record, RecordRule::Cycles { dcycles: 0.001 });
}

#[test]
fn group_five_two_stop_atoms() {
    let p = compiled("experiments/paper/g5_static_liquefaction.jam");
    let tri = p.runs[0].stages.last().unwrap();
    assert_eq!(
        tri.stop.as_ref().unwrap().any,
        [
            StopAtom::Reach {
                quantity: "eps_a_stage".into(),
                value: 0.1
            },
            StopAtom::Compare {
                quantity: "p".into(),
                op: Compare::Less,
                value: 1000.0,
                abs: false
            },
        ]
    );
    // 0.002 % strain = 2e-5.
    assert_eq!(p.runs[0].record, RecordRule::Strain { dstrain: 2e-5 });
}

#[test]
fn sweep_example_is_the_product_in_written_order() {
    let p = compiled("tests/lang/spec/sweep_example.jam");
    // friction (4) × seed 1..4 (4) × q_cyc (2) = 32 runs; first key slowest.
    assert_eq!(p.runs.len(), 32);
    assert_eq!(p.runs[0].id, "friction=0,seed=1,q_cyc=5kPa");
    assert_eq!(p.runs[1].id, "friction=0,seed=1,q_cyc=10kPa");
    assert_eq!(p.runs[2].id, "friction=0,seed=2,q_cyc=5kPa");
    assert_eq!(p.runs[31].id, "friction=0.5,seed=4,q_cyc=10kPa");
    let ids: std::collections::BTreeSet<&str> = p.runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids.len(), 32, "ids are unique");
    let r = &p.runs[13]; // friction index 1, seed 3, q_cyc 10 kPa
    assert_eq!(r.id, "friction=0.1,seed=3,q_cyc=10kPa");
    assert_eq!(r.material.friction, 0.1);
    assert!(matches!(r.sample, SampleSpec::Generate { seed: 3, .. }));
    let cyc = r
        .stages
        .iter()
        .find(|s| s.kind == StageKind::Cyclic)
        .unwrap();
    assert!(
        matches!(cyc.control.axes[2], AxisControl::CyclicDeviator { amplitude_pa, .. } if amplitude_pa == 10_000.0)
    );
}

#[test]
fn psd_forms_in_si() {
    let psd = |n: &str| match compiled(&format!("tests/lang/spec/psd_{n}.jam")).runs[0]
        .sample
        .clone()
    {
        SampleSpec::Generate { psd, .. } => psd,
        other => panic!("{other:?}"),
    };
    assert_eq!(psd("mono"), Psd::Mono { d_m: 0.0002 });
    assert_eq!(
        psd("uniform"),
        Psd::Uniform {
            dmin_m: 0.0001,
            dmax_m: 0.0003
        }
    );
    assert_eq!(
        psd("bidisperse"),
        Psd::Bidisperse {
            d_small_m: 0.001,
            d_large_m: 0.0014,
            number_fraction_small: 0.5
        }
    );
    assert_eq!(
        psd("lognormal"),
        Psd::Lognormal {
            median_m: 0.0002,
            sigma: 0.25
        }
    );
}

#[test]
fn overrides_set_and_sweep() {
    let path = Path::new("experiments/paper/g4_cyclic_liquefaction.jam");
    let src = std::fs::read_to_string(path).unwrap();
    let o = Overrides {
        set: vec![
            ("q_cyc".into(), "7 kPa".into()),
            ("friction".into(), "0.3".into()),
        ],
        sweep: vec![("seed".into(), "1..3".into())],
    };
    let p = compile_with_overrides(&src, path, &o).unwrap();
    // --set q_cyc removes the file's q_cyc axis; --sweep seed adds one.
    let ids: Vec<&str> = p.runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["seed=1", "seed=2", "seed=3"]);
    for r in &p.runs {
        assert_eq!(r.material.friction, 0.3);
        let cyc = r
            .stages
            .iter()
            .find(|s| s.kind == StageKind::Cyclic)
            .unwrap();
        assert!(
            matches!(cyc.control.axes[2], AxisControl::CyclicDeviator { amplitude_pa, .. } if amplitude_pa == 7000.0)
        );
    }
    let bad = Overrides {
        set: vec![("frcition".into(), "0.3".into())],
        sweep: vec![],
    };
    let e = compile_with_overrides(&src, path, &bad).unwrap_err();
    assert!(
        e[0].message.contains("frcition") && e[0].hint.as_deref().unwrap().contains("friction"),
        "{}",
        e[0].render()
    );
    let bad = Overrides {
        set: vec![("friction".into(), "0.3 kPa".into())],
        sweep: vec![],
    };
    let e = compile_with_overrides(&src, path, &bad).unwrap_err();
    assert!(
        e[0].file.starts_with("--set friction=") && e[0].message.contains("friction"),
        "{}",
        e[0].render()
    );
}

#[test]
fn a_swept_producer_sweeps_the_consumer() {
    let dir = std::env::temp_dir().join(format!("jam_lang-golden_lang_dep_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("prod.jam"),
        "experiment \"p\"\nsample { particles = 100; psd = mono(1 mm); phi0 = 0.5 }\nmaterial { kn = 1e8 N/m }\npath { compress rate 1/s to phi = 0.6; save \"s\"; }\nsweep { seed = 1..2 }\n",
    ).unwrap();
    let consumer = "experiment \"c\"\nsample from \"prod.jam\" save \"s\"\nmaterial { kn = 1e8 N/m; friction = 0.25 }\npath { decompress rate 1/s to phi = 0.55; }\nsweep { friction = [0.1, 0.2] }\n";
    let p =
        compile(consumer, &dir.join("cons.jam")).unwrap_or_else(|d| panic!("{}", d[0].render()));
    let ids: Vec<&str> = p.runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "seed=1,friction=0.1",
            "seed=1,friction=0.2",
            "seed=2,friction=0.1",
            "seed=2,friction=0.2"
        ]
    );
    assert_eq!(p.runs[2].depends_on.as_ref().unwrap().run_id, "seed=2");
    // The saved state's φ (0.6) is known, so decompressing *up* to 0.65 is caught.
    let bad = consumer.replace("0.55", "0.65");
    let e = compile(&bad, &dir.join("cons.jam")).unwrap_err();
    assert!(
        e[0].message.contains("never be reached") && e[0].message.contains("0.6"),
        "{}",
        e[0].render()
    );
    // A cycle of dependencies is an error, not a stack overflow.
    std::fs::write(dir.join("a.jam"), "experiment \"a\"\nsample from \"a.jam\" save \"s\"\nmaterial { kn = 1e8 N/m }\npath { save \"s\"; }\n").unwrap();
    let e = compile_file(&dir.join("a.jam")).unwrap_err();
    assert!(
        e.iter()
            .any(|d| d.message.contains("does not compile") || d.message.contains("cycle")),
        "{}",
        e[0].render()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_reference_page_examples_compile() {
    // docs/language.md is the user's reference: its path example (every statement) and its
    // sweep examples must stay valid.
    let doc = std::fs::read_to_string("docs/language.md").unwrap();
    let blocks: Vec<&str> = doc.split("```").skip(1).step_by(2).collect();
    let path = blocks
        .iter()
        .find(|b| b.trim_start().starts_with("path {"))
        .expect("path example");
    let src = format!(
        "experiment \"doc\"\nlet mu_prep = 0.1\nsample {{ particles = 100; psd = mono(0.2 mm); phi0 = 0.5 }}\nmaterial {{ kn = 1e8 N/m }}\n{path}"
    );
    let p =
        compile(&src, Path::new("docs/doc.jam")).unwrap_or_else(|d| panic!("{}", d[0].render()));
    assert_eq!(p.runs[0].stages.len(), 13);
    for (start, runs) in [("sweep {", 32), ("sweep zip", 3)] {
        let sweep = blocks
            .iter()
            .find(|b| b.trim_start().starts_with(start))
            .expect("sweep example");
        let src = format!(
            "experiment \"doc\"\nlet q_cyc = 1 kPa\nsample {{ particles = 100; psd = mono(0.2 mm); phi0 = 0.5 }}\nmaterial {{ kn = 1e8 N/m }}\npath {{ relax; }}\n{sweep}"
        );
        let p = compile(&src, Path::new("docs/doc.jam"))
            .unwrap_or_else(|d| panic!("{}", d[0].render()));
        assert_eq!(p.runs.len(), runs, "{start}");
    }
}

#[test]
fn a_cyclic_stage_takes_its_servo_gain_and_rate_cap() {
    let src = r#"experiment "e"
sample { particles = 100; psd = mono(0.2 mm); phi0 = 0.5 }
material { kn = 1e8 N/m; friction = 0.25 }
path { cyclic q = 10 kPa omega = 10pi max rate 0.2/s gain 0.2 mean p held until cycles = 5; }
"#;
    let p = compile(src, Path::new("servo.jam")).expect("compiles");
    // The laterals hold the mean stress.
    assert_eq!(
        p.runs[0].stages[0].control.axes[2],
        AxisControl::CyclicDeviator {
            amplitude_pa: 10_000.0,
            omega_rad_per_s: 10.0 * std::f64::consts::PI,
            gain: 0.2,
            max_rate_per_s: 0.2,
        }
    );
    assert!(matches!(
        p.runs[0].stages[0].control.axes[0],
        AxisControl::HoldMeanStress { .. }
    ));
}
