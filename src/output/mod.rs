//! Outputs of a run and of an experiment: Parquet tables that a scientist opens with polars or
//! pandas, and a TOML manifest.
//!
//! A run folder `results/<experiment>/<run_id>/` holds `series.parquet` ([`series`]),
//! `transitions.parquet` ([`transitions`]), `sample.parquet` ([`sample`]) and `run.toml`
//! ([`manifest`]); the experiment folder holds `summary.parquet`, `summary.csv` and
//! `summary_long.parquet` ([`summary`]). Every file is written under a temporary name and renamed
//! into place when complete ([`atomic`]), so a reader never sees a partial file.
//!
//! Owns: file formats, column names and units, provenance metadata. May not touch: physics
//! (every value arrives computed) or the engine.

#![deny(missing_docs)]

pub mod atomic;
pub mod checkpoint_file;
pub mod checksum;
pub mod diagram;
pub mod error;
pub mod export;
pub mod frame;
pub mod layout;
pub mod manifest;
pub mod parquet_io;
pub mod particles;
pub mod run_identity;
pub mod sample;
pub mod series;
pub mod summary;
pub mod table3;
pub mod transitions;
pub mod w2_correlation;

pub use error::OutputError;

/// The version of `jam` that wrote a file (the crate version).
pub const JAM_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The commit of the `jam` source this binary was built from (`-dirty` when the checkout had
/// changes; empty outside a git checkout). Part of every run's cache key.
pub const JAM_COMMIT: &str = match option_env!("JAM_GIT_COMMIT") {
    Some(c) => c,
    None => "",
};

/// Who wrote a table and from what: stored as Parquet key-value metadata (`jam.version`,
/// `jam.input_hash`, `jam.run_id`, and any extra `jam.*` pairs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Provenance {
    /// `jam` version ([`JAM_VERSION`] unless overridden).
    pub jam_version: String,
    /// Hash of the resolved input that defines the run (computed by the caller).
    pub input_hash: String,
    /// The run's stable id (for experiment-level tables: the experiment name).
    pub run_id: String,
    /// Further `(key, value)` pairs, stored as `jam.<key>`.
    pub extra: Vec<(String, String)>,
}

impl Provenance {
    /// Provenance of this build of `jam` for one run.
    pub fn new(input_hash: impl Into<String>, run_id: impl Into<String>) -> Provenance {
        Provenance {
            jam_version: JAM_VERSION.to_string(),
            input_hash: input_hash.into(),
            run_id: run_id.into(),
            extra: Vec::new(),
        }
    }

    /// The key-value pairs as written to the file.
    pub fn key_values(&self) -> Vec<(String, String)> {
        let mut kv = vec![
            ("jam.version".to_string(), self.jam_version.clone()),
            ("jam.input_hash".to_string(), self.input_hash.clone()),
            ("jam.run_id".to_string(), self.run_id.clone()),
        ];
        kv.extend(
            self.extra
                .iter()
                .map(|(k, v)| (format!("jam.{k}"), v.clone())),
        );
        kv
    }
}
