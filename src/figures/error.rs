//! The one error type of the figures module: every failure says which file and what went wrong.

use std::fmt;
use std::path::PathBuf;

/// Why a figure, a run's figures or a whole `render` call could not be made.
#[derive(Debug)]
pub enum FigureError {
    /// The path given to `render` does not exist.
    NotFound(PathBuf),
    /// The path exists but holds no run folder (no `series.parquet` at depth 0, 1 or 2).
    NoRuns(PathBuf),
    /// A file could not be read, created or written.
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The operating system's message.
        source: std::io::Error,
    },
    /// A Parquet file could not be decoded.
    Parquet {
        /// The file concerned.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A column the figures cannot do without is missing or has the wrong type.
    Column {
        /// The file concerned.
        path: PathBuf,
        /// The column's name.
        column: String,
        /// What is wrong with it.
        message: String,
    },
    /// The plotting backend failed while drawing a figure.
    Draw {
        /// The figure file being drawn.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// The embedded font could not be registered with the plotting library.
    Font(String),
    /// Some runs of a batch failed; the others were drawn.
    Runs(Vec<(PathBuf, FigureError)>),
}

impl fmt::Display for FigureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FigureError::NotFound(p) => write!(f, "{}: no such file or folder", p.display()),
            FigureError::NoRuns(p) => write!(
                f,
                "{}: no run found (a run folder holds series.parquet; give a run, an experiment or a results folder)",
                p.display()
            ),
            FigureError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            FigureError::Parquet { path, message } => {
                write!(f, "{}: cannot read Parquet: {message}", path.display())
            }
            FigureError::Column {
                path,
                column,
                message,
            } => write!(f, "{}: column `{column}`: {message}", path.display()),
            FigureError::Draw { path, message } => {
                write!(f, "{}: drawing failed: {message}", path.display())
            }
            FigureError::Font(m) => write!(f, "embedded font: {m}"),
            FigureError::Runs(failures) => {
                write!(f, "{} run(s) failed:", failures.len())?;
                for (run, e) in failures {
                    write!(f, "\n  {}: {e}", run.display())?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for FigureError {}
