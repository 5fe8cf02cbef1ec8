//! One run's data as the figures need it: its time series split into stages, and the fired
//! rows of its transition table. Reads `series.parquet` and `transitions.parquet`; a missing
//! transition table is a note, not an error.

use std::path::{Path, PathBuf};

use super::coordinate::Coordinate;
use super::table::Table;
use super::FigureError;

/// A path stage: its index, kind and the series rows that belong to it (in file order).
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// `stage` column value (0-based).
    pub index: u32,
    /// `stage_kind` column value.
    pub kind: String,
    /// Its natural coordinate; `None` for a kind the spec does not know.
    pub coordinate: Option<Coordinate>,
    /// Row numbers in the series table.
    pub rows: Vec<usize>,
}

impl Stage {
    /// Legend text: `stage 2: decompress`, numbered from 1 as `jam check` numbers the path's
    /// stages (the `stage` column counts from 0).
    pub fn label(&self) -> String {
        format!("stage {}: {}", self.index + 1, self.kind)
    }
}

/// A fired row of the transition table.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// Stage index.
    pub stage: u32,
    /// Detector id (`stress`, `w2_micro`, `percolation_k1`, …).
    pub detector: String,
    /// More than one held crossing in the stage; the first is reported.
    pub ambiguous: bool,
    /// The coordinate `value` is given in.
    pub coordinate: Coordinate,
    /// Where it fired, in the coordinate's axis units (φ, ε_a in %, γ, cycles).
    pub value: f64,
}

/// A run folder read for plotting.
#[derive(Clone, Debug)]
pub struct Run {
    /// The run folder.
    pub dir: PathBuf,
    /// `series.parquet`.
    pub series: Table,
    /// Stages in order of first appearance.
    pub stages: Vec<Stage>,
    /// Fired transitions with a usable coordinate and value.
    pub transitions: Vec<Transition>,
}

impl Run {
    /// Reads the run folder `dir`; notes about what could not be used go to `notes`.
    pub fn read(dir: &Path, notes: &mut Vec<String>) -> Result<Run, FigureError> {
        let series = Table::read(&dir.join("series.parquet"))?;
        let stages = stages_of(&series, notes)?;
        let transitions_path = dir.join("transitions.parquet");
        let transitions = if transitions_path.is_file() {
            let table = Table::read(&transitions_path)?;
            fired_transitions(&table, notes)?
        } else {
            notes.push(format!(
                "{}: missing, figures drawn without transition lines",
                transitions_path.display()
            ));
            Vec::new()
        };
        Ok(Run {
            dir: dir.to_path_buf(),
            series,
            stages,
            transitions,
        })
    }

    /// The stages whose natural coordinate is `c`.
    pub fn stages_in(&self, c: Coordinate) -> Vec<&Stage> {
        self.stages
            .iter()
            .filter(|s| s.coordinate == Some(c))
            .collect()
    }
}

/// Splits the series rows by the `stage` column; kinds from `stage_kind`.
fn stages_of(series: &Table, notes: &mut Vec<String>) -> Result<Vec<Stage>, FigureError> {
    let index = series.required_numbers("stage")?;
    let kind = series.required_texts("stage_kind")?;
    let mut stages: Vec<Stage> = Vec::new();
    for (row, (i, k)) in index.iter().zip(kind).enumerate() {
        let Some(i) = i.filter(|i| *i >= 0.0 && i.fract() == 0.0 && *i <= f64::from(u32::MAX))
        else {
            return Err(FigureError::Column {
                path: series.path.clone(),
                column: "stage".to_string(),
                message: format!("row {row}: not a stage index ({i:?})"),
            });
        };
        let i = i as u32;
        match stages.iter_mut().find(|s| s.index == i) {
            Some(s) => s.rows.push(row),
            None => {
                let kind = k.clone().unwrap_or_default();
                let coordinate = Coordinate::of_stage_kind(&kind);
                if coordinate.is_none() {
                    notes.push(format!(
                        "{}: stage {i} has unknown kind `{kind}`; drawn only against φ",
                        series.path.display()
                    ));
                }
                stages.push(Stage {
                    index: i,
                    kind,
                    coordinate,
                    rows: vec![row],
                });
            }
        }
    }
    Ok(stages)
}

/// The fired rows of a transition table, with a known coordinate and a value.
fn fired_transitions(
    table: &Table,
    notes: &mut Vec<String>,
) -> Result<Vec<Transition>, FigureError> {
    let stage = table.required_numbers("stage")?;
    let detector = table.required_texts("detector")?;
    let fired = table
        .bools("fired")?
        .ok_or_else(|| table.missing("fired"))?;
    let coordinate = table.required_texts("coordinate")?;
    let value = table.required_numbers("value")?;
    let ambiguous = table.bools("ambiguous")?;
    let mut out = Vec::new();
    for row in 0..table.rows {
        if fired[row] != Some(true) {
            continue;
        }
        let name = detector[row].clone().unwrap_or_default();
        let coord = coordinate[row].as_deref().unwrap_or("");
        let (Some(c), Some(v), Some(s)) = (
            Coordinate::from_transition_name(coord),
            value[row].filter(|v| v.is_finite()),
            stage[row],
        ) else {
            notes.push(format!(
                "{}: row {row} ({name}) fired but has no usable coordinate/value; not drawn",
                table.path.display()
            ));
            continue;
        };
        out.push(Transition {
            stage: s as u32,
            detector: name,
            ambiguous: ambiguous.and_then(|a| a[row]).unwrap_or(false),
            coordinate: c,
            value: v,
        });
    }
    Ok(out)
}
