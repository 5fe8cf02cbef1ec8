//! The results folder layout: `results/<experiment>/<run_id>/{series,transitions,sample}.parquet`
//! and `run.toml`; `results/<experiment>/summary.{parquet,csv}` and `summary_long.parquet`.
//!
//! Owns: file and folder names. May not touch: file contents.

use super::OutputError;
use std::fs;
use std::path::{Path, PathBuf};

/// Time series of a run.
pub const SERIES: &str = "series.parquet";
/// What a failed or interrupted run had recorded (never `series.parquet`, which only a
/// completed run has).
pub const SERIES_PARTIAL: &str = "series.partial.parquet";
/// Transition table of a run.
pub const TRANSITIONS: &str = "transitions.parquet";
/// Particles of a run's sample.
pub const SAMPLE: &str = "sample.parquet";
/// Steps, times, stages and cells of a run's dumps (`dump every …`).
pub const FRAMES: &str = "frames.parquet";
/// Particle states of a run's dumps.
pub const PARTICLES: &str = "particles.parquet";
/// Contact networks of a run's dumps.
pub const CONTACTS: &str = "contacts.parquet";
/// The engine state at the end of a completed run (a checkpoint, what `jam export` reads
/// when the run has no dump).
pub const FINAL_STATE: &str = "final.ckpt";
/// Manifest of a run.
pub const MANIFEST: &str = "run.toml";
/// Wide experiment summary (Parquet).
pub const SUMMARY_PARQUET: &str = "summary.parquet";
/// Wide experiment summary (CSV).
pub const SUMMARY_CSV: &str = "summary.csv";
/// Long experiment summary.
pub const SUMMARY_LONG: &str = "summary_long.parquet";
/// Jamming diagram of a swept experiment (Parquet).
pub const DIAGRAM_PARQUET: &str = "diagram.parquet";
/// Jamming diagram of a swept experiment (CSV).
pub const DIAGRAM_CSV: &str = "diagram.csv";

/// A name that can be one path component: not empty, not `.`/`..`, no separators.
fn check_component(what: &str, name: &str) -> Result<(), OutputError> {
    if name.is_empty() || name == "." || name == ".." || name.contains(['/', '\\', '\0']) {
        return Err(OutputError::new(format!(
            "{what} `{name}` cannot be a folder name (empty, `.`, `..`, or containing a path \
             separator)"
        )));
    }
    Ok(())
}

/// The folder of one run and the paths of its files.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunFolder {
    /// `results/<experiment>/<run_id>`.
    pub dir: PathBuf,
}

impl RunFolder {
    /// Creates (if needed) `<results>/<experiment>/<run_id>/`.
    pub fn create(
        results: &Path,
        experiment: &str,
        run_id: &str,
    ) -> Result<RunFolder, OutputError> {
        check_component("experiment name", experiment)?;
        check_component("run id", run_id)?;
        let dir = results.join(experiment).join(run_id);
        fs::create_dir_all(&dir).map_err(|e| OutputError::at(&dir, e))?;
        Ok(RunFolder { dir })
    }

    /// `series.parquet`.
    pub fn series(&self) -> PathBuf {
        self.dir.join(SERIES)
    }

    /// `series.partial.parquet`.
    pub fn series_partial(&self) -> PathBuf {
        self.dir.join(SERIES_PARTIAL)
    }

    /// `transitions.parquet`.
    pub fn transitions(&self) -> PathBuf {
        self.dir.join(TRANSITIONS)
    }

    /// `sample.parquet`.
    pub fn sample(&self) -> PathBuf {
        self.dir.join(SAMPLE)
    }

    /// `run.toml`.
    pub fn manifest(&self) -> PathBuf {
        self.dir.join(MANIFEST)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_would_escape_the_results_folder_are_refused() {
        let root = std::env::temp_dir();
        for bad in ["", "..", "a/b", "."] {
            assert!(RunFolder::create(&root, bad, "r").is_err(), "{bad:?}");
            assert!(RunFolder::create(&root, "e", bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn run_files_sit_in_the_run_folder() {
        let root = std::env::temp_dir().join(format!("jam-layout-{}", std::process::id()));
        let f = RunFolder::create(&root, "g1", "g1-seed1").unwrap();
        assert!(f.dir.is_dir());
        assert_eq!(f.series(), root.join("g1/g1-seed1/series.parquet"));
        assert_eq!(f.manifest(), root.join("g1/g1-seed1/run.toml"));
        fs::remove_dir_all(&root).unwrap();
    }
}
