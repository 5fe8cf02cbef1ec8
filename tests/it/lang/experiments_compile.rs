//! Every `.jam` file shipped under `experiments/` compiles without a diagnostic, and the two
//! jamming-diagram sweeps plan the run matrix their comments describe: one consumer run per
//! producer run and amplitude (or friction), each depending on its own producer's save.

use jam::batch::plan;
use jam::program::{compile_file, Overrides};
use std::path::{Path, PathBuf};

/// Every `.jam` file below `dir`, into `out` (unsorted).
pub(crate) fn jam_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            jam_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "jam") {
            out.push(p);
        }
    }
}

#[test]
fn every_shipped_experiment_compiles() {
    let mut files = Vec::new();
    jam_files(Path::new("experiments"), &mut files);
    files.sort();
    assert!(files.len() >= 20, "{files:?}");
    for f in &files {
        if let Err(ds) = compile_file(f) {
            panic!(
                "{}:\n{}",
                f.display(),
                ds.iter().map(|d| d.render()).collect::<String>()
            );
        }
    }
}

/// `(producer runs, consumer runs)` of a consumer file's plan, checking that every consumer
/// names a producer run whose id starts its own.
fn producer_and_consumer_runs(file: &str, producer: &str, consumer: &str) -> (usize, usize) {
    let runs = plan(&[PathBuf::from(file)], &Overrides::default()).expect("plan");
    let produced: Vec<&str> = runs
        .iter()
        .filter(|r| r.experiment == producer)
        .map(|r| r.run.id.as_str())
        .collect();
    let consumers: Vec<_> = runs.iter().filter(|r| r.experiment == consumer).collect();
    for c in &consumers {
        let dep = c
            .run
            .depends_on
            .as_ref()
            .expect("a consumer depends on its save");
        assert!(produced.contains(&dep.run_id.as_str()), "{}", c.run.id);
        assert!(c.run.id.starts_with(&dep.run_id), "{}", c.run.id);
        assert_eq!(c.level, 1, "{}", c.run.id);
    }
    (produced.len(), consumers.len())
}

#[test]
fn the_diagram_sweeps_plan_their_run_matrix() {
    // Three preparation frictions × four seeds; five amplitudes each.
    assert_eq!(
        producer_and_consumer_runs(
            "experiments/sweeps/liquefaction_resistance.jam",
            "liquefaction_prep",
            "liquefaction_resistance"
        ),
        (12, 60)
    );
    // Five solid fractions × four seeds; three frictions each.
    assert_eq!(
        producer_and_consumer_runs(
            "experiments/sweeps/shear_jamming.jam",
            "shear_jamming_prep",
            "shear_jamming"
        ),
        (20, 60)
    );
}
