//! `jam figures`: the pictures of a run, as PNG and SVG, drawn from the run's
//! `series.parquet` and `transitions.parquet` (columns named as in `criteria.md`).
//!
//! Owns: reading those two tables for plotting and drawing them. May not touch: physics (every
//! plotted number is a column value, only rescaled to display units: Pa → kPa, strain → %), or
//! any folder but the figures folder. Which figures are drawn is in `docs/figures.md`.

#![deny(missing_docs)]

pub mod canvas;
pub mod coordinate;
pub mod diagram;
mod error;
pub mod font;
pub mod overlay;
pub mod plots;
pub mod run;
pub mod size_distribution;
pub mod stress_path;
pub mod table;

use std::path::{Path, PathBuf};

pub use error::FigureError;

/// How the figures are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Draw p on a log axis in `p_phi` (`jam figures --log-p`), so that the jamming region is not
    /// squeezed; records with p ≤ 0 are left out, with a note.
    pub log_p: bool,
}

/// What a render produced: the files written and notes on what was skipped.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// Every PNG and SVG written, in order.
    pub files: Vec<PathBuf>,
    /// Human-readable notes: skipped figures, missing optional columns or files.
    pub notes: Vec<String>,
}

/// Draws the figures of every run under `path` and returns the files written; notes on skipped
/// figures go to standard error.
///
/// `path` is a run folder (it holds `series.parquet`), an experiment folder (its run
/// sub-folders) or a results folder (experiment sub-folders holding runs). Figures go to
/// `<run>/figures/`, or, with `out_dir`, to `out_dir/<path of the run relative to path>/`.
/// A run that fails does not stop the others; the error then lists every failed run.
pub fn render(path: &Path, out_dir: Option<&Path>) -> Result<Vec<PathBuf>, FigureError> {
    render_with(path, out_dir, &RenderOptions::default())
}

/// As [`render`], drawn with `options`.
///
/// Per run, into `<run>/figures/` (or `--out`), named as in `docs/figures.md`:
/// - `p_phi`: p (kPa) against φ, one branch per stage, linear or log p (paper Figs 5, 10);
/// - `energy_ratio_phi`: E_kin/E_pot against φ, log y (Figs 7, 12);
/// - `e_pot_phi`: the potential energy against φ (Figs 8, 13);
/// - `coordination_<x>`: C^r, C*, Z_m, Z_iso against each natural coordinate x (Figs 9, 14, 17,
///   21, 25);
/// - `w2_micro_<x>`: normalised micro second-order work with its zero line (Figs 9, 14, 17, 18,
///   21, 24);
/// - `percolation_<x>`: percolation indices per k and direction (Figs 6, 11, 16, 20, 23);
/// - `q_eps_a` (Figs 15, 18, 22, 24, 25), `q_cycle` (Fig. 19): q and p of triaxial/cyclic stages;
/// - `q_p`: the stress path q against p of triaxial/cyclic stages;
/// - `size_distribution`: the sample's grading against the target (Fig. 4).
///
/// An experiment folder of several runs also gets overlays of its runs in `<experiment>/figures/`
/// ([`overlay`]).
///
/// Fired transitions are drawn as labelled dashed vertical lines on the figures whose
/// coordinate matches theirs.
pub fn render_with(
    path: &Path,
    out_dir: Option<&Path>,
    options: &RenderOptions,
) -> Result<Vec<PathBuf>, FigureError> {
    let (report, failures) = render_report_with(path, out_dir, options)?;
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    if failures.is_empty() {
        Ok(report.files)
    } else {
        Err(FigureError::Runs(failures))
    }
}

/// As [`render`], but returns the notes instead of printing them, and the failed runs with
/// their errors instead of failing. `Err` only when `path` is missing or holds no run.
#[allow(clippy::type_complexity)]
pub fn render_report(
    path: &Path,
    out_dir: Option<&Path>,
) -> Result<(Report, Vec<(PathBuf, FigureError)>), FigureError> {
    render_report_with(path, out_dir, &RenderOptions::default())
}

/// As [`render_report`], drawn with `options`.
#[allow(clippy::type_complexity)]
pub fn render_report_with(
    path: &Path,
    out_dir: Option<&Path>,
    options: &RenderOptions,
) -> Result<(Report, Vec<(PathBuf, FigureError)>), FigureError> {
    font::ensure_registered()?;
    let runs = find_runs(path)?;
    let mut report = Report::default();
    let mut failures = Vec::new();
    for run_dir in runs.clone() {
        let target = match out_dir {
            None => run_dir.join("figures"),
            Some(out) => out.join(run_dir.strip_prefix(path).unwrap_or(Path::new(""))),
        };
        match render_run_with(&run_dir, &target, options, &mut report.notes) {
            Ok(files) => report.files.extend(files),
            Err(e) => failures.push((run_dir, e)),
        }
    }
    for (experiment, members) in experiments(path, &runs) {
        let target = match out_dir {
            None => experiment.join("figures"),
            Some(out) => out
                .join(experiment.strip_prefix(path).unwrap_or(Path::new("")))
                .join("figures"),
        };
        report
            .files
            .extend(render_overlays(&members, &target, &mut report.notes)?);
    }
    Ok((report, failures))
}

/// The folders under `path` (itself included) that hold two runs or more, with their runs.
fn experiments(path: &Path, runs: &[PathBuf]) -> Vec<(PathBuf, Vec<PathBuf>)> {
    let mut groups: std::collections::BTreeMap<PathBuf, Vec<PathBuf>> = Default::default();
    for run in runs {
        if let Some(parent) = run.parent().filter(|p| p.starts_with(path)) {
            groups
                .entry(parent.to_path_buf())
                .or_default()
                .push(run.clone());
        }
    }
    groups.into_iter().filter(|(_, r)| r.len() > 1).collect()
}

/// Writes the overlays of an experiment's runs (those that read; the others were reported
/// already) into `target`, labelled by run id (the run folder's name).
fn render_overlays(
    runs: &[PathBuf],
    target: &Path,
    notes: &mut Vec<String>,
) -> Result<Vec<PathBuf>, FigureError> {
    let mut read = Vec::new();
    for dir in runs {
        let mut scratch = Vec::new();
        if let Ok(run) = run::Run::read(dir, &mut scratch) {
            let id = dir
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            read.push((id, run));
        }
    }
    let figures = overlay::overlays(&read)?;
    if figures.is_empty() {
        notes.push(format!(
            "{}: no overlay: fewer than two runs with data",
            target.display()
        ));
        return Ok(Vec::new());
    }
    write_figures(&figures, target)
}

/// Draws one run folder's figures into `target` (created if needed).
pub fn render_run(
    run_dir: &Path,
    target: &Path,
    notes: &mut Vec<String>,
) -> Result<Vec<PathBuf>, FigureError> {
    render_run_with(run_dir, target, &RenderOptions::default(), notes)
}

/// As [`render_run`], drawn with `options`.
pub fn render_run_with(
    run_dir: &Path,
    target: &Path,
    options: &RenderOptions,
    notes: &mut Vec<String>,
) -> Result<Vec<PathBuf>, FigureError> {
    let run = run::Run::read(run_dir, notes)?;
    let figures = plots::figures_with(&run, options, notes)?;
    write_figures(&figures, target)
}

/// The run folders under `path` (itself, its children or its grandchildren that hold
/// `series.parquet`), sorted by path so the order never depends on the file system.
pub fn find_runs(path: &Path) -> Result<Vec<PathBuf>, FigureError> {
    if !path.exists() {
        return Err(FigureError::NotFound(path.to_path_buf()));
    }
    let is_run = |p: &Path| p.join("series.parquet").is_file();
    if is_run(path) {
        return Ok(vec![path.to_path_buf()]);
    }
    if path.is_file() {
        // A file was given: its folder is the run if it is a run's table.
        if let Some(parent) = path.parent().filter(|p| is_run(p)) {
            return Ok(vec![parent.to_path_buf()]);
        }
        return Err(FigureError::NoRuns(path.to_path_buf()));
    }
    let mut runs = Vec::new();
    for child in subfolders(path)? {
        if is_run(&child) {
            runs.push(child);
        } else {
            runs.extend(subfolders(&child)?.into_iter().filter(|g| is_run(g)));
        }
    }
    runs.sort();
    if runs.is_empty() {
        return Err(FigureError::NoRuns(path.to_path_buf()));
    }
    Ok(runs)
}

fn subfolders(dir: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let io = |source| FigureError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let p = entry.map_err(io)?.path();
        // NOTE: a run's own figures folder never holds runs; skip it to keep reruns idempotent.
        if p.is_dir() && p.file_name().is_some_and(|n| n != "figures") {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Writes `figures` into `target` (created if needed); returns the files written.
fn write_figures(figures: &[canvas::Figure], target: &Path) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(target).map_err(|source| FigureError::Io {
        path: target.to_path_buf(),
        source,
    })?;
    let mut files = Vec::new();
    for f in figures {
        files.extend(f.write(target)?);
    }
    Ok(files)
}
