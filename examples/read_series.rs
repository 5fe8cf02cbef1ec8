//! Reads a run's series (`series.parquet`, one row per record) with the library and prints φ,
//! the mean stress p and the coordination number Z = 2 N_c / N of every record.
//!
//! `cargo run --example read_series -- RUN_DIR` (a run folder of `jam run`, e.g. one that
//! `cargo run --example run_experiment` printed).

use jam::output::series::read_series;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Some(run_dir) = std::env::args().nth(1).map(PathBuf::from) else {
        return Err("usage: read_series RUN_DIR (a folder holding series.parquet)".into());
    };
    let rows = read_series(run_dir.join("series.parquet"))?;
    println!(
        "{:>8} {:>10} {:>8} {:>12} {:>7}",
        "step", "stage", "phi", "p (Pa)", "Z"
    );
    for r in &rows {
        println!(
            "{:>8} {:>10} {:>8.5} {:>12.4e} {:>7.3}",
            r.step, r.stage_kind, r.phi, r.p, r.coord_cr
        );
    }
    println!("{} records", rows.len());
    Ok(())
}
