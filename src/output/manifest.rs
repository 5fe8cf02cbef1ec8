//! `run.toml`: what a run was — resolved parameters (as the caller resolved them), seed, jam
//! version, input hash, git commit when known, and how it ended.
//!
//! Owns: the manifest format. May not touch: resolving parameters (the caller passes them).

use super::atomic::write_atomic;
use super::checksum::FileRecord;
use super::{OutputError, JAM_VERSION};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How a run stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Started, not finished (a manifest written at the start).
    Running,
    /// Every stage ran to its stop condition.
    Completed,
    /// A stage hit its `max` bound; the run stopped there.
    Stopped,
    /// An error ended the run.
    Failed,
}

/// The contents of `run.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The run's stable id.
    pub run_id: String,
    /// The experiment it belongs to.
    pub experiment: String,
    /// The random seed of the sample.
    pub seed: u64,
    /// `jam` version that ran it.
    pub jam_version: String,
    /// Hash of the resolved input.
    pub input_hash: String,
    /// Commit of the `jam` source, when the build knew it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub git_commit: Option<String>,
    /// How the run ended.
    pub status: RunStatus,
    /// What happened, for a stopped or failed run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// The files the run wrote, with their sizes and checksums: a completed run is up to
    /// date only while every one of them is as listed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<FileRecord>,
    /// The resolved parameters (sample, material, path, record, detect), in SI units.
    pub parameters: toml::Value,
}

impl Manifest {
    /// A manifest of this build (`jam_version` = the crate version, git commit the build script
    /// read from the checkout, `-dirty` when tracked files differed; none outside a checkout).
    pub fn new(
        run_id: impl Into<String>,
        experiment: impl Into<String>,
        seed: u64,
        input_hash: impl Into<String>,
        parameters: toml::Value,
        status: RunStatus,
    ) -> Manifest {
        Manifest {
            run_id: run_id.into(),
            experiment: experiment.into(),
            seed,
            jam_version: JAM_VERSION.to_string(),
            input_hash: input_hash.into(),
            git_commit: option_env!("JAM_GIT_COMMIT").map(str::to_string),
            status,
            message: None,
            files: Vec::new(),
            parameters,
        }
    }

    /// The TOML text.
    pub fn to_toml(&self) -> Result<String, OutputError> {
        toml::to_string(self).map_err(|e| OutputError::new(format!("run.toml: {e}")))
    }

    /// Writes `run.toml` atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<PathBuf, OutputError> {
        write_atomic(path, self.to_toml()?.as_bytes())
    }

    /// Reads a `run.toml`.
    pub fn read(path: impl AsRef<Path>) -> Result<Manifest, OutputError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| OutputError::at(path, e))?;
        toml::from_str(&text).map_err(|e| OutputError::at(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_toml_with_nested_parameters() {
        let params: toml::Value = toml::from_str(
            "[material]\nkn_n_per_m = 1e8\nfriction = 0.25\n[detect]\npersist = 3\n",
        )
        .unwrap();
        let mut m = Manifest::new("r1", "g1", 7, "abc123", params, RunStatus::Completed);
        m.message = Some("done".into());
        let text = m.to_toml().unwrap();
        assert!(text.contains("seed = 7"), "{text}");
        assert!(
            text.contains(&format!("jam_version = \"{JAM_VERSION}\"")),
            "{text}"
        );
        let back: Manifest = toml::from_str(&text).unwrap();
        assert_eq!(back, m);
        assert_eq!(
            back.parameters["material"]["friction"].as_float(),
            Some(0.25)
        );
    }

    /// Built from a git checkout (as in CI and a user's clone), the manifest names the commit
    /// HEAD points to.
    #[test]
    fn records_the_commit_of_the_checkout_it_was_built_from() {
        let head = std::process::Command::new("git")
            .args(["rev-parse", "HEAD"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .ok()
            .filter(|o| o.status.success());
        let Some(head) = head else {
            eprintln!("not a git checkout: nothing to compare");
            return;
        };
        let head = String::from_utf8_lossy(&head.stdout).trim().to_string();
        let m = Manifest::new(
            "r",
            "e",
            1,
            "h",
            toml::Value::Integer(0),
            RunStatus::Completed,
        );
        let commit = m.git_commit.expect("a checkout build records its commit");
        assert_eq!(commit.trim_end_matches("-dirty"), head);
    }
}
