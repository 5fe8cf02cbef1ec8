//! The one error type of the figures module: every failure says which file and what went wrong.

use std::path::PathBuf;

/// Why a figure, a run's figures or a whole `render` call could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The path given to `render` does not exist.
    #[error("{}: no such file or folder", .0.display())]
    NotFound(PathBuf),
    /// The path exists but holds no run folder (no `series.parquet` at depth 0, 1 or 2).
    #[error(
        "{}: no run found (a run folder holds series.parquet; give a run, an experiment or a results folder)",
        .0.display()
    )]
    NoRuns(PathBuf),
    /// A file could not be read, created or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The operating system's message.
        source: std::io::Error,
    },
    /// A Parquet file could not be decoded.
    #[error("{}: cannot read Parquet: {message}", path.display())]
    Parquet {
        /// The file concerned.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A column the figures cannot do without is missing or has the wrong type.
    #[error("{}: column `{column}`: {message}", path.display())]
    Column {
        /// The file concerned.
        path: PathBuf,
        /// The column's name.
        column: String,
        /// What is wrong with it.
        message: String,
    },
    /// The plotting backend failed while drawing a figure.
    #[error("{}: drawing failed: {message}", path.display())]
    Draw {
        /// The figure file being drawn.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// The embedded font could not be registered with the plotting library.
    #[error("embedded font: {0}")]
    Font(String),
    /// Some runs of a batch failed; the others were drawn.
    #[error("{}", runs_failed(.0))]
    Runs(Vec<(PathBuf, FigureError)>),
}

/// The message of [`FigureError::Runs`]: how many runs failed, then one line per run.
fn runs_failed(failures: &[(PathBuf, FigureError)]) -> String {
    let mut text = format!("{} run(s) failed:", failures.len());
    for (run, e) in failures {
        text.push_str(&format!("\n  {}: {e}", run.display()));
    }
    text
}
