//! The paper's Table 3 regenerated from a results folder (`jam table DIR`): for each group
//! (GI, GII, GIII, GIV-1, GIV-2, GV) and each criterion column (C^r = 6, Z_m = Z_iso, W2μ = 0,
//! percolation k = 2.2, 1.5, 1.0, the energy approach, the stress–strain curve) the mean and
//! spread over the group's runs (seeds) of the transition the detector reports, with the
//! paper's value beside it; and, run by run, each detector's distance from the group's
//! reference (the stress reference; the q peak for GV), since agreement between detectors is
//! judged run by run.
//!
//! Owns: the Table 3 layout (Markdown and CSV) and the paper's values. May not touch: the
//! detectors (every value is read from the runs' `transitions.parquet`).

use super::layout::{MANIFEST, SERIES, TRANSITIONS};
use super::series::read_series;
use super::transitions::read_transitions;
use super::w2_correlation::{constant_volume_correlation, W2Correlation};
use super::OutputError;
use crate::criteria::detect::{Direction, Transition};
use crate::program::StageKind;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One column of Table 3: its heading and the detector id that fills it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table3Column {
    /// Heading, as in the paper.
    pub heading: &'static str,
    /// The detector of `transitions.parquet` (for the stress–strain column of GV, `q_peak`
    /// replaces `stress`; see [`reference_detector`]).
    pub detector: &'static str,
}

/// Table 3's columns in the paper's order (the "suitable k" column split into k = 1.5 and
/// k = 1.0).
pub const COLUMNS: [Table3Column; 8] = [
    // NOTE: the header says C^r, the text it summarises uses C* (§5.1, Fig. 9; §5.6 "the C* = 6
    // criterion"); C^r counts the rattlers and cannot reach 6 at φ_J. C^r is shown beside.
    Table3Column {
        heading: "C^r = 6",
        detector: "coord_star_6",
    },
    Table3Column {
        heading: "Z_m = Z_iso",
        detector: "coord_mech_iso",
    },
    Table3Column {
        heading: "W2μ = 0",
        detector: "w2_micro",
    },
    Table3Column {
        heading: "perc. k = 2.2",
        detector: "percolation_k2p2",
    },
    Table3Column {
        heading: "perc. k = 1.5",
        detector: "percolation_k1p5",
    },
    Table3Column {
        heading: "perc. k = 1.0",
        detector: "percolation_k1",
    },
    Table3Column {
        heading: "energy",
        detector: "energy_ratio",
    },
    Table3Column {
        heading: "stress–strain",
        detector: "stress",
    },
];

/// Detectors shown beside Table 3's columns in the run-by-run part: C^r = 6 itself (the
/// column compares C*), both rules of the micro second-order work (sign change and vanishing;
/// one of them is also the W2 column), the macro second-order work, the stress reference (for
/// GV, where the reference is the maximum of q, this is the liquefaction point), the first
/// held decrease of q (`q_peak`, beside GV's reference `q_max`), and the wrap form of k = 1.
pub const EXTRA_RUN_COLUMNS: [(&str, &str); 8] = [
    ("C^r = 6 (C^r)", "coord_cr_6"),
    ("W2μ sign", "w2_micro"),
    ("W2μ vanish", "w2_micro_vanish"),
    ("W2 macro", "w2_macro"),
    ("stress", "stress"),
    ("q max", "q_max"),
    ("q peak", "q_peak"),
    ("k = 1.0 wrap", "percolation_k1_wrap"),
];

/// The detector standing in for k = 2.2 when the full network does not percolate but it wraps
/// in one direction (the paper's "10.54 (fragile)" of GIII).
pub const FRAGILE_K2P2: &str = "percolation_k2p2_fragile";

/// A group of the paper's Table 2 and 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Group {
    /// Frictionless isotropic decompression (φ).
    GI,
    /// Frictional isotropic decompression (φ).
    GII,
    /// Shear jamming at constant volume (ε_a, %).
    GIII,
    /// Cyclic liquefaction, q_cyc = 10 kPa (cycles).
    GIV1,
    /// Cyclic liquefaction, q_cyc = 5 kPa (cycles).
    GIV2,
    /// Static liquefaction (ε_a, %).
    GV,
}

impl Group {
    /// All groups in the table's order.
    pub const ALL: [Group; 6] = [
        Group::GI,
        Group::GII,
        Group::GIII,
        Group::GIV1,
        Group::GIV2,
        Group::GV,
    ];

    /// The row label of Table 3.
    pub fn label(self) -> &'static str {
        match self {
            Group::GI => "GI",
            Group::GII => "GII",
            Group::GIII => "GIII",
            Group::GIV1 => "GIV-1",
            Group::GIV2 => "GIV-2",
            Group::GV => "GV",
        }
    }

    /// The unit of the row's values.
    pub fn unit(self) -> &'static str {
        match self {
            Group::GI | Group::GII => "φ",
            Group::GIII | Group::GV => "ε_a %",
            Group::GIV1 | Group::GIV2 => "cycles",
        }
    }

    /// The paper's values, one per [`COLUMNS`] entry (`None`: "–" in the paper).
    ///
    /// Source: *Identification of jamming transition…*, Table 3 ("Summary of jamming
    /// (unjamming) transition states identified based on different approaches"). GI's
    /// Z_m = Z_iso is "Same as C^r = 6"; GIII's k = 2.2 entry is "10.54 (fragile)"; the
    /// "suitable k" column gives k = 1.5 and k = 1.0.
    pub fn paper(self) -> [Option<f64>; 8] {
        match self {
            Group::GI => [Some(0.6531); 8],
            Group::GII => [
                None,
                Some(0.6213),
                Some(0.6213),
                None,
                Some(0.6213),
                Some(0.6213),
                Some(0.6223),
                Some(0.6213),
            ],
            Group::GIII => [
                None,
                Some(8.393),
                Some(5.783),
                Some(10.54),
                Some(8.495),
                Some(7.932),
                None,
                Some(5.783),
            ],
            Group::GIV1 => [
                None,
                Some(2.706),
                Some(2.71),
                None,
                Some(2.71),
                Some(2.71),
                None,
                Some(2.71),
            ],
            Group::GIV2 => [
                None,
                Some(7.135),
                Some(7.135),
                None,
                Some(7.135),
                Some(7.136),
                None,
                Some(7.135),
            ],
            Group::GV => [
                None,
                Some(1.718),
                Some(0.0285),
                None,
                Some(0.132),
                Some(0.4807),
                None,
                Some(1.718),
            ],
        }
    }

    /// Which stage kind the row is about.
    fn stage_kind(self) -> StageKind {
        match self {
            Group::GI | Group::GII => StageKind::Decompress,
            Group::GIII | Group::GV => StageKind::Triaxial,
            Group::GIV1 | Group::GIV2 => StageKind::Cyclic,
        }
    }
}

/// The detector of a group's reference (its stress–strain column): the stress reference ("nil
/// stress") for GI–GIV; for static liquefaction (GV) the largest q before the collapse
/// (`q_max`: q "increases at the initial state and then starts to decrease when ε_a exceeds
/// 1.718 %", §5.5), with the first held decrease of q (`q_peak`) shown beside it.
pub fn reference_detector(group: Group) -> &'static str {
    match group {
        Group::GV => "q_max",
        _ => "stress",
    }
}

/// The detector of the "W2μ = 0" column for a group: in the isotropic decompressions (GI,
/// GII) W2μ vanishes at unjamming instead of changing sign (paper §5.1: "the W2 = 0 condition
/// is realized almost at the same time as C* drops below 6"), so their cells use the vanishing
/// rule `w2_micro_vanish`; GIII–GV, where the paper reads a sign change ("suddenly drops below
/// zero", §5.4), use `w2_micro`.
pub fn w2_detector(group: Group) -> &'static str {
    match group {
        Group::GI | Group::GII => "w2_micro_vanish",
        _ => "w2_micro",
    }
}

/// The detector that fills a column for a group (the stress–strain column of GV is `q_max`;
/// the W2 column of GI, GII is `w2_micro_vanish`, see [`w2_detector`]; GIII's k = 2.2 entry is
/// the paper's "fragile" percolation, the network spanning z only, so its detector is
/// [`FRAGILE_K2P2`]).
pub fn column_detector(group: Group, column: usize) -> &'static str {
    match COLUMNS[column].detector {
        "stress" => reference_detector(group),
        "w2_micro" => w2_detector(group),
        "percolation_k2p2" if group == Group::GIII => FRAGILE_K2P2,
        d => d,
    }
}

/// The transitions of one run of one group, at the stage the group is about.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupRun {
    /// The group.
    pub group: Group,
    /// `<experiment>/<run id>`.
    pub run: String,
    /// The rows of the chosen stage (every detector, fired or not).
    pub transitions: Vec<Transition>,
}

impl GroupRun {
    /// The value a detector reports for this run (`None`: not fired).
    pub fn value(&self, detector: &str) -> Option<f64> {
        self.transitions
            .iter()
            .find(|t| t.detector == detector && t.fired)
            .and_then(|t| t.value)
    }
}

/// Picks, from a run's transition rows, those of the stage its group is about: the last
/// stage of the group's kind, preferring (GI, GII) the last decompression that starts jammed.
/// `None` when the run has no such stage.
pub fn group_stage(group: Group, transitions: &[Transition]) -> Option<Vec<Transition>> {
    let kind = group.stage_kind();
    let of_kind = |want_unjamming: bool| {
        transitions
            .iter()
            .filter(|t| t.stage_kind == kind)
            .filter(|t| !want_unjamming || t.direction == Direction::Unjamming)
            .map(|t| t.stage)
            .max()
    };
    let stage = if kind == StageKind::Decompress {
        of_kind(true).or_else(|| of_kind(false))
    } else {
        of_kind(false)
    }?;
    Some(
        transitions
            .iter()
            .filter(|t| t.stage == stage)
            .cloned()
            .collect(),
    )
}

/// Mean, spread and count of one cell over a group's runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellStats {
    /// Mean over the runs where the detector fired.
    pub mean: f64,
    /// Sample standard deviation over those runs (n − 1 in the denominator; 0 for one run).
    pub spread: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Runs where the detector fired.
    pub fired: usize,
}

/// Mean, sample standard deviation, range and count of `values` (`None` when empty).
pub fn cell_stats(values: &[f64]) -> Option<CellStats> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let spread = if values.len() > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Some(CellStats {
        mean,
        spread,
        min: values.iter().cloned().fold(f64::INFINITY, f64::min),
        max: values.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        fired: values.len(),
    })
}

/// One cell of the regenerated table.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// The detector that filled it.
    pub detector: String,
    /// Statistics over the runs where it fired (`None`: fired in no run).
    pub stats: Option<CellStats>,
    /// For the k = 2.2 column: the fragile detector's statistics, shown when the full one never
    /// fired (the paper's "(fragile)").
    pub fragile: Option<CellStats>,
    /// The paper's value.
    pub paper: Option<f64>,
}

/// One row of the regenerated table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The group.
    pub group: Group,
    /// Its runs (in folder order).
    pub runs: Vec<GroupRun>,
    /// One cell per [`COLUMNS`] entry.
    pub cells: Vec<Cell>,
}

/// Table 3 regenerated: the rows of the groups that have runs.
///
/// Groups are recognised by experiment folder name (`g1…` → GI, …, `g5…` → GV, as the files of
/// `experiments/paper/` are named); GIV's runs are split by their `q_cyc` (the larger amplitude
/// is GIV-1, as in the paper's Table 2). The stage of each run is the one its group is about:
/// GI, GII the last decompression that starts jammed; GIII, GV the triaxial stage; GIV the
/// cyclic stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Table3 {
    /// Rows in the paper's order.
    pub rows: Vec<Row>,
    /// For the runs of the constant-volume groups (GIII, GIV, GV), in the order read: the run,
    /// its group and the correlation of `w2_micro` with `V dq dε_q` over its stage (`None`:
    /// not at constant volume, or too few increments). Empty from [`Table3::from_runs`].
    pub w2_correlations: Vec<(String, Group, Option<W2Correlation>)>,
}

impl Table3 {
    /// Builds the table from the runs of each group.
    pub fn from_runs(runs: &[GroupRun]) -> Table3 {
        let mut rows = Vec::new();
        for group in Group::ALL {
            let mine: Vec<GroupRun> = runs.iter().filter(|r| r.group == group).cloned().collect();
            if mine.is_empty() {
                continue;
            }
            let paper = group.paper();
            let cells = (0..COLUMNS.len())
                .map(|c| {
                    let detector = column_detector(group, c);
                    let values: Vec<f64> = mine.iter().filter_map(|r| r.value(detector)).collect();
                    let fragile = if COLUMNS[c].detector == "percolation_k2p2" {
                        let v: Vec<f64> =
                            mine.iter().filter_map(|r| r.value(FRAGILE_K2P2)).collect();
                        cell_stats(&v)
                    } else {
                        None
                    };
                    Cell {
                        detector: detector.to_string(),
                        stats: cell_stats(&values),
                        fragile,
                        paper: paper[c],
                    }
                })
                .collect();
            rows.push(Row {
                group,
                runs: mine,
                cells,
            });
        }
        Table3 {
            rows,
            w2_correlations: Vec::new(),
        }
    }

    /// Reads every run under `dir` (a results folder of experiments, or one experiment
    /// folder) whose experiment names a group, and builds the table. Runs without a
    /// `transitions.parquet` (failed or unfinished) are left out; an unreadable one is an error.
    pub fn read(dir: &Path) -> Result<Table3, OutputError> {
        let mut runs = Vec::new();
        let mut correlations = Vec::new();
        let mut experiments: Vec<PathBuf> = Vec::new();
        if group_prefix(dir).is_some() {
            experiments.push(dir.to_path_buf());
        } else {
            for e in sorted_dirs(dir)? {
                if group_prefix(&e).is_some() {
                    experiments.push(e);
                }
            }
        }
        if experiments.is_empty() {
            return Err(OutputError::at(
                dir,
                "no experiment folder named after a group (g1… to g5…, as the files of \
                 experiments/paper/)",
            ));
        }
        for exp in experiments {
            let prefix = group_prefix(&exp).unwrap_or(0);
            let exp_name = exp
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let mut found: Vec<(String, PathBuf, Vec<Transition>)> = Vec::new();
            for run in sorted_dirs(&exp)? {
                let t = run.join(TRANSITIONS);
                if !t.is_file() || !run.join(MANIFEST).is_file() {
                    continue;
                }
                let id = run
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                found.push((id, run.clone(), read_transitions(&t)?));
            }
            let amplitudes: Vec<f64> = {
                let mut a: Vec<f64> = found.iter().filter_map(|(id, ..)| q_cyc_pa(id)).collect();
                a.sort_by(|x, y| y.total_cmp(x));
                a.dedup();
                a
            };
            for (id, run_dir, transitions) in found {
                let group = match prefix {
                    1 => Group::GI,
                    2 => Group::GII,
                    3 => Group::GIII,
                    4 => {
                        // The larger amplitude is GIV-1 (10 kPa), the next GIV-2 (5 kPa).
                        let rank = q_cyc_pa(&id)
                            .and_then(|q| amplitudes.iter().position(|a| *a == q))
                            .unwrap_or(0);
                        if rank == 0 {
                            Group::GIV1
                        } else {
                            Group::GIV2
                        }
                    }
                    _ => Group::GV,
                };
                if let Some(ts) = group_stage(group, &transitions) {
                    let series = run_dir.join(SERIES);
                    if !matches!(group, Group::GI | Group::GII) && series.is_file() {
                        let rows = read_series(&series)?;
                        let c = ts
                            .first()
                            .and_then(|t| constant_volume_correlation(&rows, t.stage));
                        correlations.push((format!("{exp_name}/{id}"), group, c));
                    }
                    runs.push(GroupRun {
                        group,
                        run: format!("{exp_name}/{id}"),
                        transitions: ts,
                    });
                }
            }
        }
        Ok(Table3 {
            w2_correlations: correlations,
            ..Table3::from_runs(&runs)
        })
    }

    /// The table as Markdown: for each group a row of the paper's values and a row of ours
    /// (mean ± sample standard deviation over the runs where the detector fired, and how many
    /// of the runs it fired in), then the run-by-run distances from the reference.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        s.push_str("| group | source |");
        for c in COLUMNS {
            let _ = write!(s, " {} |", c.heading);
        }
        s.push_str("\n|---|---|");
        for _ in COLUMNS {
            s.push_str("---|");
        }
        s.push('\n');
        for row in &self.rows {
            let label = format!("{} ({})", row.group.label(), row.group.unit());
            let _ = write!(s, "| {label} | paper |");
            for cell in &row.cells {
                let p = match (cell.paper, cell.detector.as_str()) {
                    (Some(v), FRAGILE_K2P2) if row.group == Group::GIII => {
                        format!("{} (fragile)", fmt_paper(v))
                    }
                    (Some(v), _) => fmt_paper(v),
                    (None, _) => "–".into(),
                };
                let _ = write!(s, " {p} |");
            }
            let _ = write!(s, "\n| {label} | jam, {} runs |", row.runs.len());
            for cell in &row.cells {
                let _ = write!(s, " {} |", fmt_cell(cell, row.runs.len()));
            }
            s.push('\n');
        }
        s.push_str(
            "\nValues: mean ± sample standard deviation over the runs where the detector fired, \
             (fired/runs); `–`: fired in no run. The C^r = 6 column compares C* (the text's \
             criterion, §5.1, §5.6; C^r is shown run by run). The k = 2.2 column is the \
             fragile detector (spanning one direction) for GIII. The stress–strain column is \
             the stress reference (GV: the largest q before the collapse, `q_max`; the first \
             held decrease of q, `q_peak`, is shown run by run). The W2μ = 0 column is `w2_micro_vanish` (W2μ \
             vanishes) for GI and GII, `w2_micro` (the sign rule: W2μ turns positive in GIII's \
             shear jamming, negative in GIV's and GV's unjamming) for GIII–GV.\n",
        );
        s.push_str(
            "\n### Run by run: each detector minus the reference\n\n| run | group | reference |",
        );
        for c in COLUMNS.iter().take(7) {
            let _ = write!(s, " {} |", c.heading);
        }
        for (heading, _) in EXTRA_RUN_COLUMNS {
            let _ = write!(s, " {heading} |");
        }
        s.push_str("\n|---|---|---|");
        for _ in 0..7 + EXTRA_RUN_COLUMNS.len() {
            s.push_str("---|");
        }
        s.push('\n');
        for row in &self.rows {
            let reference = reference_detector(row.group);
            for run in &row.runs {
                let r = run.value(reference);
                let _ = write!(
                    s,
                    "| {} | {} | {} |",
                    run.run,
                    row.group.label(),
                    r.map(fmt_value).unwrap_or_else(|| "–".into())
                );
                let detectors = (0..7)
                    .map(|c| column_detector(row.group, c))
                    .chain(EXTRA_RUN_COLUMNS.iter().map(|(_, d)| *d));
                for detector in detectors {
                    let d = if detector == reference {
                        None
                    } else {
                        run.value(detector)
                    };
                    let text = match (d, r) {
                        (Some(d), Some(r)) => fmt_difference(d - r),
                        (Some(d), None) => format!("{} (no ref.)", fmt_value(d)),
                        _ => "–".into(),
                    };
                    let _ = write!(s, " {text} |");
                }
                s.push('\n');
            }
        }
        self.correlations_markdown(&mut s);
        s
    }

    /// The section on the constant-volume stages: the correlation of W2μ with `V dq dε_q`.
    fn correlations_markdown(&self, s: &mut String) {
        if self.w2_correlations.is_empty() {
            return;
        }
        s.push_str(
            "\n### Constant-volume stages: W2μ against V dq dε_q\n\nAt constant volume Eq. 1 \
             is exactly `W2 = V dq dε_q`; Pearson's r of `w2_micro` with it over the stage's \
             increments checks that the micro and macro forms evolve alike.\n\n| run | group | \
             r | increments |\n|---|---|---|---|\n",
        );
        for (run, group, c) in &self.w2_correlations {
            let (r, n) = match c {
                Some(c) => (format!("{:.4}", c.r), c.increments.to_string()),
                None => ("– (not at constant volume)".into(), "–".into()),
            };
            let _ = writeln!(s, "| {run} | {} | {r} | {n} |", group.label());
        }
    }

    /// The table as CSV, one line per group and column: `group, unit, column, detector,
    /// paper, mean, spread, min, max, fired, runs` (empty fields where there is no value);
    /// the k = 2.2 column's fragile detector gets its own line.
    pub fn to_csv(&self) -> String {
        let mut s =
            String::from("group,unit,column,detector,paper,mean,spread,min,max,fired,runs\n");
        let opt = |v: Option<f64>| v.map(|x| format!("{x}")).unwrap_or_default();
        for row in &self.rows {
            for (c, cell) in row.cells.iter().enumerate() {
                let mut line = |detector: &str, stats: Option<CellStats>, paper: Option<f64>| {
                    let _ = writeln!(
                        s,
                        "{},{},\"{}\",{},{},{},{},{},{},{},{}",
                        row.group.label(),
                        row.group.unit(),
                        COLUMNS[c].heading,
                        detector,
                        opt(paper),
                        opt(stats.map(|x| x.mean)),
                        opt(stats.map(|x| x.spread)),
                        opt(stats.map(|x| x.min)),
                        opt(stats.map(|x| x.max)),
                        stats.map(|x| x.fired).unwrap_or(0),
                        row.runs.len()
                    );
                };
                line(&cell.detector, cell.stats, cell.paper);
                if COLUMNS[c].detector == "percolation_k2p2" && cell.detector != FRAGILE_K2P2 {
                    let paper = if row.group == Group::GIII {
                        cell.paper
                    } else {
                        None
                    };
                    line(FRAGILE_K2P2, cell.fragile, paper);
                }
            }
        }
        s
    }

    /// Writes `table3.md` and `table3.csv` into `dir`; returns their paths.
    pub fn write(&self, dir: &Path) -> Result<[PathBuf; 2], OutputError> {
        let md = super::atomic::write_atomic(dir.join("table3.md"), self.to_markdown().as_bytes())?;
        let csv = super::atomic::write_atomic(dir.join("table3.csv"), self.to_csv().as_bytes())?;
        Ok([md, csv])
    }
}

/// The group number of an experiment folder named `g1…` to `g5…`.
fn group_prefix(dir: &Path) -> Option<u8> {
    let name = dir.file_name()?.to_str()?;
    let mut chars = name.chars();
    if chars.next()? != 'g' {
        return None;
    }
    let d = chars.next()?.to_digit(10)?;
    let rest = chars.next();
    if (1..=5).contains(&d) && rest.is_none_or(|c| !c.is_ascii_digit()) {
        Some(d as u8)
    } else {
        None
    }
}

/// Sub-folders of `dir`, sorted by name.
fn sorted_dirs(dir: &Path) -> Result<Vec<PathBuf>, OutputError> {
    let entries = std::fs::read_dir(dir).map_err(|e| OutputError::at(dir, e))?;
    let mut out: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    out.sort();
    Ok(out)
}

/// The `q_cyc` of a run id (`q_cyc=10kPa,seed=2` → 1e4 Pa), if it names one.
pub fn q_cyc_pa(run_id: &str) -> Option<f64> {
    let part = run_id.split(',').find_map(|p| p.strip_prefix("q_cyc="))?;
    let (number, scale) = if let Some(n) = part.strip_suffix("MPa") {
        (n, 1e6)
    } else if let Some(n) = part.strip_suffix("kPa") {
        (n, 1e3)
    } else if let Some(n) = part.strip_suffix("Pa") {
        (n, 1.0)
    } else {
        (part, 1.0)
    };
    number.parse::<f64>().ok().map(|v| v * scale)
}

fn fmt_value(v: f64) -> String {
    format!("{v:.4}")
}

/// A signed difference to four decimals, without a negative zero.
fn fmt_difference(d: f64) -> String {
    let text = format!("{d:+.4}");
    if text == "-0.0000" {
        "+0.0000".into()
    } else {
        text
    }
}

fn fmt_paper(v: f64) -> String {
    format!("{v}")
}

fn fmt_cell(cell: &Cell, runs: usize) -> String {
    match (cell.stats, cell.fragile) {
        (Some(s), _) => format!("{:.4} ± {:.4} ({}/{runs})", s.mean, s.spread, s.fired),
        (None, Some(f)) => format!(
            "{:.4} ± {:.4} ({}/{runs}, fragile)",
            f.mean, f.spread, f.fired
        ),
        (None, None) => "–".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_known_values() {
        let s = cell_stats(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(s.mean, 2.5);
        // Sample variance of 1..4: (2.25 + 0.25 + 0.25 + 2.25) / 3 = 5/3.
        assert!((s.spread - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((s.min, s.max, s.fired), (1.0, 4.0, 4));
        assert_eq!(cell_stats(&[0.65]).unwrap().spread, 0.0);
        assert!(cell_stats(&[]).is_none());
    }

    #[test]
    fn differences_have_no_negative_zero() {
        assert_eq!(fmt_difference(-1e-6), "+0.0000");
        assert_eq!(fmt_difference(-0.00051), "-0.0005");
        assert_eq!(fmt_difference(0.25), "+0.2500");
    }

    #[test]
    fn q_cyc_from_run_ids() {
        assert_eq!(q_cyc_pa("q_cyc=10kPa,seed=2"), Some(1e4));
        assert_eq!(q_cyc_pa("seed=1,q_cyc=5kPa"), Some(5e3));
        assert_eq!(q_cyc_pa("q_cyc=500Pa"), Some(500.0));
        assert_eq!(q_cyc_pa("seed=1"), None);
    }

    #[test]
    fn group_prefixes() {
        assert_eq!(
            group_prefix(Path::new("r/g1_frictionless_isotropic")),
            Some(1)
        );
        assert_eq!(group_prefix(Path::new("g5")), Some(5));
        assert_eq!(group_prefix(Path::new("g12")), None);
        assert_eq!(group_prefix(Path::new("g6_x")), None);
        assert_eq!(group_prefix(Path::new("quickstart")), None);
    }

    #[test]
    fn paper_values_follow_table3() {
        // Spot checks against the paper's Table 3.
        assert_eq!(Group::GII.paper()[6], Some(0.6223)); // energy approach
        assert_eq!(Group::GIII.paper()[3], Some(10.54)); // k = 2.2, fragile
        assert_eq!(Group::GV.paper()[2], Some(0.0285)); // W2μ far too early
        assert_eq!(Group::GIV2.paper()[5], Some(7.136)); // k = 1.0
        assert_eq!(Group::GII.paper()[0], None);
        assert_eq!(reference_detector(Group::GV), "q_max");
        assert_eq!(column_detector(Group::GV, 7), "q_max");
        assert_eq!(column_detector(Group::GI, 0), "coord_star_6");
        assert_eq!(column_detector(Group::GIII, 3), FRAGILE_K2P2);
        assert_eq!(column_detector(Group::GV, 3), "percolation_k2p2");
        assert_eq!(column_detector(Group::GI, 7), "stress");
        assert_eq!(column_detector(Group::GI, 2), "w2_micro_vanish");
        assert_eq!(column_detector(Group::GII, 2), "w2_micro_vanish");
        assert_eq!(column_detector(Group::GIII, 2), "w2_micro");
        assert_eq!(column_detector(Group::GIV1, 2), "w2_micro");
        assert_eq!(column_detector(Group::GV, 2), "w2_micro");
    }
}
