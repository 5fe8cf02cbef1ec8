//! Builds and runs an experiment from Rust: a `.jam` text of 250 frictionless spheres,
//! compressed isotropically through jamming to 1 MPa, then relaxed, run into a temporary
//! results folder as `jam run` would run it. Prints where the run's tables are.
//!
//! `cargo run --example run_experiment [RESULTS_DIR]` (under 15 s in a debug build)

use jam::batch::{execute_plan, plan, BatchOptions, Outcome};
use jam::program::Overrides;
use std::path::PathBuf;

const EXPERIMENT: &str = r#"experiment "from rust"
sample   { particles = 250; psd = bidisperse(0.2 mm, 0.28 mm, 0.5); density = 2650 kg/m^3; phi0 = 0.5; seed = 1 }
material { kn = 1e5 N/m; ks = 6.67e4 N/m; friction = 0; damping = local 0.1; timestep = auto 0.2; density_scale = 1e3 }
path {
    compress rate 10/s until p > 1 MPa;
    relax until energy_ratio < 1e-4 or steps = 1000;
}
record every 0.002 phi
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let results_dir = std::env::args().nth(1).map_or_else(
        || std::env::temp_dir().join(format!("jam-example-{}", std::process::id())),
        PathBuf::from,
    );
    std::fs::create_dir_all(&results_dir)?;
    // `plan` reads experiments from files, as `jam run` does: the text goes to one first.
    let file = results_dir.join("from_rust.jam");
    std::fs::write(&file, EXPERIMENT)?;
    // A text that does not compile comes back as rendered diagnostics, as `jam check` shows them.
    let planned = plan(&[file], &Overrides::default()).map_err(|e| e.message)?;
    let opts = BatchOptions {
        echo: true,
        ..BatchOptions::new(&results_dir)
    };
    for (run, outcome) in planned.iter().zip(execute_plan(&planned, &opts)) {
        let dir = results_dir.join(&run.experiment).join(&run.run.id);
        match outcome.1 {
            Outcome::Done(_) | Outcome::Cached => {
                println!(
                    "run {} done: its tables are in {}",
                    run.run.id,
                    dir.display()
                );
                let mut tables: Vec<PathBuf> = std::fs::read_dir(&dir)?
                    .map(|entry| entry.map(|e| e.path()))
                    .collect::<Result<_, _>>()?;
                tables.retain(|p| p.extension().is_some_and(|x| x == "parquet"));
                tables.sort();
                for table in tables {
                    println!("  {}", table.display());
                }
                println!(
                    "read it: cargo run --example read_series -- {}",
                    dir.display()
                );
            }
            other => return Err(format!("run {}: {other:?}", run.run.id).into()),
        }
    }
    Ok(())
}
