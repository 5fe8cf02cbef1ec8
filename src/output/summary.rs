//! The experiment summary in the layout of the paper's Table 3: one row per run and stage, one
//! column per detector, holding the detector's value or `–` where it did not fire; the same data
//! in long form (every transition row with its run id); and a text table for the terminal.
//!
//! Files in `results/<experiment>/`: `summary.parquet` (wide, nulls where not fired),
//! `summary.csv` (wide, an empty field where not fired), `summary_long.parquet` (long).
//!
//! Owns: those layouts. May not touch: the detectors.

use super::atomic::write_atomic;
use super::layout::{SUMMARY_CSV, SUMMARY_LONG, SUMMARY_PARQUET, TRANSITIONS};
use super::parquet_io::{field, write_table};
use super::transitions::read_transitions;
use super::transitions::{transitions_columns, transitions_schema};
use super::{OutputError, Provenance};
use crate::criteria::detect::{Direction, Transition};
use crate::program::StageKind;
use arrow_array::{ArrayRef, Float64Array, StringArray, UInt32Array};
use arrow_schema::{DataType, Schema};
use std::path::Path;
use std::sync::Arc;

/// The placeholder for a detector that did not fire in a terminal table (as in the paper's
/// Table 3); CSV files leave the field empty, which CSV readers take for a null.
pub const NOT_FIRED: &str = "–";

/// The detector columns of the paper's Table 3, in its order, for the terminal table of
/// `jam run`, the detectors `jam table` compares (`table3::COLUMNS`): C* = 6 (under the
/// header's C^r), Z_m = Z_iso, W2μ, percolation k = 2.2, 1.5, 1.0 (and the fragile k = 2.2
/// entry of GIII), the energy approach, and the stress–strain reference (stress; the maximum
/// of q for static liquefaction).
pub const TABLE3_DETECTORS: [&str; 10] = [
    "coord_star_6",
    "coord_mech_iso",
    "w2_micro",
    "percolation_k2p2",
    "percolation_k2p2_fragile",
    "percolation_k1p5",
    "percolation_k1",
    "energy_ratio",
    "stress",
    "q_max",
];

/// The transition table of one run.
#[derive(Clone, Debug)]
pub struct RunTransitions {
    /// The run's id.
    pub run_id: String,
    /// Its transitions, as [`crate::criteria::detect::detect_run`] gave them.
    pub transitions: Vec<Transition>,
}

/// One row of the wide summary: a run's stage.
#[derive(Clone, Debug, PartialEq)]
pub struct SummaryRow {
    /// The run's id.
    pub run_id: String,
    /// Stage index.
    pub stage: u32,
    /// Stage kind.
    pub stage_kind: StageKind,
    /// Jamming or unjamming.
    pub direction: Direction,
    /// The coordinate the values are in (`phi`, `eps_a_stage` in %, `cycle`, `gamma_stage`).
    pub coordinate: String,
    /// One entry per [`Summary::detectors`]: the value where it fired, else `None`.
    pub values: Vec<Option<f64>>,
    /// One entry per detector: it fired more than once in the stage.
    pub ambiguous: Vec<bool>,
}

/// The wide summary of an experiment, with the long form kept beside it.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Detector ids, one per column, in order of first appearance.
    pub detectors: Vec<String>,
    /// One row per run and stage, runs in the order given, stages in order.
    pub rows: Vec<SummaryRow>,
    runs: Vec<RunTransitions>,
}

impl Summary {
    /// Gathers the transition tables of an experiment's runs.
    pub fn from_runs(runs: &[RunTransitions]) -> Summary {
        let mut detectors: Vec<String> = Vec::new();
        for r in runs {
            for t in &r.transitions {
                if !detectors.contains(&t.detector) {
                    detectors.push(t.detector.clone());
                }
            }
        }
        let mut rows: Vec<SummaryRow> = Vec::new();
        for r in runs {
            let mut stages: Vec<u32> = r.transitions.iter().map(|t| t.stage).collect();
            stages.sort_unstable();
            stages.dedup();
            for s in stages {
                let ts: Vec<&Transition> = r.transitions.iter().filter(|t| t.stage == s).collect();
                let first = ts[0];
                let find = |d: &String| ts.iter().find(|t| &t.detector == d);
                rows.push(SummaryRow {
                    run_id: r.run_id.clone(),
                    stage: s,
                    stage_kind: first.stage_kind,
                    direction: first.direction,
                    coordinate: first.coordinate.clone(),
                    values: detectors
                        .iter()
                        .map(|d| find(d).filter(|t| t.fired).and_then(|t| t.value))
                        .collect(),
                    ambiguous: detectors
                        .iter()
                        .map(|d| find(d).is_some_and(|t| t.ambiguous))
                        .collect(),
                });
            }
        }
        Summary {
            detectors,
            rows,
            runs: runs.to_vec(),
        }
    }

    /// The wide table as CSV: `run_id,stage,stage_kind,direction,coordinate,<detector>…`, each
    /// value in full precision (shortest round-trip decimal) or empty where not fired.
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        let mut header: Vec<String> = ["run_id", "stage", "stage_kind", "direction", "coordinate"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend(self.detectors.iter().cloned());
        push_csv_line(&mut out, &header);
        for r in &self.rows {
            let mut line = vec![
                r.run_id.clone(),
                r.stage.to_string(),
                r.stage_kind.name().to_string(),
                r.direction.name().to_string(),
                r.coordinate.clone(),
            ];
            line.extend(r.values.iter().map(|v| match v {
                Some(v) => format!("{v}"),
                None => String::new(),
            }));
            push_csv_line(&mut out, &line);
        }
        out
    }

    /// A text table for the terminal: the given detector columns (all when `None`), values to
    /// four significant digits, `–` where not fired, `*` after an ambiguous value.
    pub fn render(&self, columns: Option<&[&str]>) -> String {
        let chosen: Vec<usize> = match columns {
            Some(cs) => cs
                .iter()
                .filter_map(|c| self.detectors.iter().position(|d| d == c))
                .collect(),
            None => (0..self.detectors.len()).collect(),
        };
        let mut table: Vec<Vec<String>> = Vec::new();
        let mut header: Vec<String> = ["run", "stage", "kind", "direction", "coordinate"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend(chosen.iter().map(|&c| self.detectors[c].clone()));
        table.push(header);
        for r in &self.rows {
            let mut line = vec![
                r.run_id.clone(),
                r.stage.to_string(),
                r.stage_kind.name().to_string(),
                r.direction.name().to_string(),
                if r.coordinate == "eps_a_stage" {
                    "eps_a_stage (%)".to_string()
                } else {
                    r.coordinate.clone()
                },
            ];
            line.extend(chosen.iter().map(|&c| match r.values[c] {
                Some(v) => {
                    let mut s = significant(v, 4);
                    if r.ambiguous[c] {
                        s.push('*');
                    }
                    s
                }
                None => NOT_FIRED.to_string(),
            }));
            table.push(line);
        }
        let ncol = table[0].len();
        let width: Vec<usize> = (0..ncol)
            .map(|c| {
                table
                    .iter()
                    .map(|l| l[c].chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut out = String::new();
        for (n, line) in table.iter().enumerate() {
            let cells: Vec<String> = line
                .iter()
                .enumerate()
                .map(|(c, s)| {
                    let pad = " ".repeat(width[c] - s.chars().count());
                    if c < 5 || n == 0 {
                        format!("{s}{pad}")
                    } else {
                        format!("{pad}{s}")
                    }
                })
                .collect();
            out.push_str(cells.join("  ").trim_end());
            out.push('\n');
            if n == 0 {
                let rule: Vec<String> = width.iter().map(|&w| "-".repeat(w)).collect();
                out.push_str(&rule.join("  "));
                out.push('\n');
            }
        }
        out
    }

    /// The wide table's Arrow schema: run and stage columns, then one nullable f64 per detector.
    pub fn wide_schema(&self) -> Schema {
        let mut fields = vec![
            field("run_id", DataType::Utf8, false, None),
            field("stage", DataType::UInt32, false, Some("1")),
            field("stage_kind", DataType::Utf8, false, None),
            field("direction", DataType::Utf8, false, None),
            field("coordinate", DataType::Utf8, false, None),
        ];
        fields.extend(
            self.detectors
                .iter()
                .map(|d| field(d, DataType::Float64, true, Some("see coordinate"))),
        );
        Schema::new(fields)
    }

    /// Writes `summary.parquet`, `summary.csv` and `summary_long.parquet` into `dir`.
    pub fn write(&self, dir: impl AsRef<Path>, provenance: &Provenance) -> Result<(), OutputError> {
        let dir = dir.as_ref();
        let rows = &self.rows;
        let mut cols: Vec<ArrayRef> = vec![
            Arc::new(StringArray::from_iter_values(
                rows.iter().map(|r| &r.run_id),
            )),
            Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.stage))),
            Arc::new(StringArray::from_iter_values(
                rows.iter().map(|r| r.stage_kind.name()),
            )),
            Arc::new(StringArray::from_iter_values(
                rows.iter().map(|r| r.direction.name()),
            )),
            Arc::new(StringArray::from_iter_values(
                rows.iter().map(|r| &r.coordinate),
            )),
        ];
        for c in 0..self.detectors.len() {
            cols.push(Arc::new(
                rows.iter().map(|r| r.values[c]).collect::<Float64Array>(),
            ));
        }
        write_table(
            &dir.join(SUMMARY_PARQUET),
            self.wide_schema(),
            cols,
            provenance,
        )?;
        write_atomic(dir.join(SUMMARY_CSV), self.to_csv().as_bytes())?;
        let mut ids: Vec<&str> = Vec::new();
        let mut ts: Vec<&Transition> = Vec::new();
        for r in &self.runs {
            for t in &r.transitions {
                ids.push(&r.run_id);
                ts.push(t);
            }
        }
        write_table(
            &dir.join(SUMMARY_LONG),
            transitions_schema(true),
            transitions_columns(&ts, Some(&ids)),
            provenance,
        )?;
        Ok(())
    }
}

/// The stage of a run that a group of the paper's Table 3 is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Focus {
    /// GI, GII: the last decompression of the run.
    LastDecompression,
    /// GIII, GV: the (first) triaxial stage.
    Triaxial,
    /// GIV: the (first) cyclic stage.
    Cyclic,
}

impl Summary {
    /// The summary cut to one row per run: the stage `focus` names (runs without such a stage
    /// are left out). This is the row `jam table` puts into the paper's Table 3.
    pub fn focused(&self, focus: Focus) -> Summary {
        let mut rows: Vec<SummaryRow> = Vec::new();
        let mut run_ids: Vec<&str> = self.rows.iter().map(|r| r.run_id.as_str()).collect();
        run_ids.dedup();
        for id in run_ids {
            let of_run: Vec<&SummaryRow> = self.rows.iter().filter(|r| r.run_id == id).collect();
            let of_kind = |k: StageKind| of_run.iter().filter(move |r| r.stage_kind == k);
            let pick = match focus {
                Focus::LastDecompression => of_kind(StageKind::Decompress).next_back(),
                Focus::Triaxial => of_kind(StageKind::Triaxial).next(),
                Focus::Cyclic => of_kind(StageKind::Cyclic).next(),
            };
            rows.extend(pick.map(|r| (*r).clone()));
        }
        let runs = self
            .runs
            .iter()
            .filter_map(|r| {
                let row = rows.iter().find(|x| x.run_id == r.run_id)?;
                Some(RunTransitions {
                    run_id: r.run_id.clone(),
                    transitions: r
                        .transitions
                        .iter()
                        .filter(|t| t.stage == row.stage)
                        .cloned()
                        .collect(),
                })
            })
            .collect();
        Summary {
            detectors: self.detectors.clone(),
            rows,
            runs,
        }
    }
}

/// Reads the transition tables of every run folder of an experiment
/// (`<experiment_dir>/<run_id>/transitions.parquet`), runs sorted by id; folders without a
/// transition table (runs not finished) are skipped.
pub fn collect_runs(experiment_dir: impl AsRef<Path>) -> Result<Vec<RunTransitions>, OutputError> {
    let dir = experiment_dir.as_ref();
    let mut runs = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| OutputError::at(dir, e))? {
        let entry = entry.map_err(|e| OutputError::at(dir, e))?;
        let path = entry.path().join(TRANSITIONS);
        if entry.path().is_dir() && path.is_file() {
            runs.push(RunTransitions {
                run_id: entry.file_name().to_string_lossy().into_owned(),
                transitions: read_transitions(&path)?,
            });
        }
    }
    runs.sort_by(|a, b| a.run_id.cmp(&b.run_id));
    Ok(runs)
}

/// `v` to `digits` significant digits, without exponent for ordinary magnitudes.
fn significant(v: f64, digits: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..=6).contains(&mag) {
        return format!("{:.*e}", (digits - 1) as usize, v);
    }
    let decimals = (digits - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Appends one CSV line, quoting cells that hold a comma, a quote or a line break.
pub(super) fn push_csv_line(out: &mut String, cells: &[String]) {
    let quoted: Vec<String> = cells
        .iter()
        .map(|c| {
            if c.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        })
        .collect();
    out.push_str(&quoted.join(","));
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_terminal_table_shows_what_table_3_compares() {
        use crate::output::table3::{COLUMNS, FRAGILE_K2P2};
        for c in COLUMNS.iter() {
            assert!(TABLE3_DETECTORS.contains(&c.detector), "{}", c.detector);
        }
        for d in [FRAGILE_K2P2, "q_max"] {
            assert!(TABLE3_DETECTORS.contains(&d), "{d}");
        }
    }

    #[test]
    fn four_significant_digits_as_in_table_3() {
        assert_eq!(significant(0.65312, 4), "0.6531");
        assert_eq!(significant(8.3934, 4), "8.393");
        assert_eq!(significant(0.028512, 4), "0.02851");
        assert_eq!(significant(1234.5, 4), "1234");
    }

    #[test]
    fn csv_cells_with_commas_are_quoted() {
        let mut s = String::new();
        push_csv_line(&mut s, &["a,b".into(), "c\"d".into(), "e".into()]);
        assert_eq!(s, "\"a,b\",\"c\"\"d\",e\n");
    }
}
