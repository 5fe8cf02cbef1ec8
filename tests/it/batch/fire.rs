//! `minimize` and `find phi_J` through `jam run`: the stages run the engine's FIRE and
//! O'Hern's bisection, and `phi_j.csv` holds φ_J with its bracket.

use jam::batch::{execute_plan, plan, BatchOptions, Outcome};
use jam::program::Overrides;
use std::path::{Path, PathBuf};

fn find(dir: &Path, name: &str) -> Option<PathBuf> {
    for e in std::fs::read_dir(dir).ok()? {
        let p = e.ok()?.path();
        if p.is_dir() {
            if let Some(f) = find(&p, name) {
                return Some(f);
            }
        } else if p.file_name().is_some_and(|n| n == name) {
            return Some(p);
        }
    }
    None
}

/// φ_J of 128 bidisperse spheres to 1e-4, as the engine's own test finds it for this PSD
/// (O'Hern et al., PRE 68, 011306 (2003): below 0.648 by about 0.01 at N of order 100), the
/// bracket within the tolerance, and the run completes with the minimisation after it.
#[test]
fn find_phi_j_writes_its_table_and_the_run_completes() {
    let out = std::env::temp_dir().join(format!("jam-batch-fire-test-fire-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let planned = plan(
        &[PathBuf::from("tests/batch/find_phi_j.jam")],
        &Overrides::default(),
    )
    .expect("plan");
    let opts = BatchOptions::new(&out);
    let outcomes: Vec<Outcome> = execute_plan(&planned, &opts)
        .into_iter()
        .map(|(_, o)| o)
        .collect();
    assert_eq!(outcomes.len(), 1);
    assert!(matches!(outcomes[0], Outcome::Done(_)), "{:?}", outcomes[0]);
    let table = find(&out, "phi_j.csv").expect("phi_j.csv");
    let text = std::fs::read_to_string(table).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(jam::run::fire_stage::PHI_J_HEADER));
    let row: Vec<&str> = lines.next().expect("a row").split(',').collect();
    assert_eq!(row[0], "1");
    let (phi_j, phi_u): (f64, f64) = (row[1].parse().unwrap(), row[2].parse().unwrap());
    assert!(phi_j > phi_u && phi_j - phi_u < 1e-4, "{row:?}");
    assert!((0.60..=0.67).contains(&phi_j), "{row:?}");
    let p_dimless: f64 = row[5].parse().unwrap();
    assert!(p_dimless > 1e-6 && p_dimless < 1e-4, "{row:?}");
    let log = std::fs::read_to_string(find(&out, "log.txt").expect("log.txt")).unwrap();
    assert!(log.contains("find_phi_j): phi_J = "), "{log}");
    assert!(log.contains("(minimize) stopped on force balance"), "{log}");
    let _ = std::fs::remove_dir_all(&out);
}

/// The statements' settings compile to the stage's `FireSpec` as written, with the engine's
/// defaults where a setting is left out, and both stages are instants.
#[test]
fn minimize_and_find_phi_j_compile_to_their_settings() {
    use jam::engine::{fire, phi_j};
    use jam::program::{compile, StageKind};
    let text = "experiment \"e\"\n\
                sample { particles = 100; psd = mono(0.2 mm); phi0 = 0.5 }\n\
                material { kn = 1e8 N/m }\n\
                path { minimize; minimize ftol = 1e-7 max 5000 steps;\n\
                find phi_J p = 1e-5 tol = 1e-5 ftol = 1e-8 max 300 steps; find phi_J; }\n";
    let program = compile(text, Path::new("e.jam")).expect("compiles");
    let stages = &program.runs[0].stages;
    let spec = |k: usize| stages[k].fire.expect("fire settings");
    assert_eq!(stages[0].kind, StageKind::Minimize);
    assert_eq!(
        (spec(0).ftol, spec(0).max_steps, spec(0).p_target),
        (fire::DEFAULT_FTOL, fire::DEFAULT_MAX_STEPS, None)
    );
    assert_eq!((spec(1).ftol, spec(1).max_steps), (1e-7, 5000));
    assert_eq!(stages[2].kind, StageKind::FindPhiJ);
    assert_eq!(
        (
            spec(2).p_target,
            spec(2).phi_tol,
            spec(2).ftol,
            spec(2).max_steps
        ),
        (Some(1e-5), Some(1e-5), 1e-8, 300)
    );
    assert_eq!(
        (spec(3).p_target, spec(3).phi_tol),
        (Some(phi_j::DEFAULT_P_TARGET), Some(phi_j::DEFAULT_TOL))
    );
    assert!(stages.iter().all(|s| s.kind.is_instant()));
}
