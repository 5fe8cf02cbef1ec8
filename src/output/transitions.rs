//! `transitions.parquet`: one row per (stage, detector) of a run — fired, ambiguous, direction,
//! the coordinate's name, and where (value, step, time). The experiment's long-form summary
//! (`summary_long.parquet`) is the same table with a leading `run_id` column.
//!
//! Owns: the transition schema, its writer and reader. May not touch: the detectors.

use super::parquet_io::{field, write_run_table};
use super::{OutputError, Provenance};
use crate::criteria::detect::{Direction, Transition};
use crate::program::StageKind;
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The transition table's schema; `with_run_id` puts a `run_id` column first (long form).
pub fn transitions_schema(with_run_id: bool) -> Schema {
    let mut fields = Vec::new();
    if with_run_id {
        fields.push(field("run_id", DataType::Utf8, false, None));
    }
    fields.extend([
        field("stage", DataType::UInt32, false, Some("1")),
        field("stage_kind", DataType::Utf8, false, None),
        field("detector", DataType::Utf8, false, None),
        field("fired", DataType::Boolean, false, None),
        field("ambiguous", DataType::Boolean, false, None),
        field("direction", DataType::Utf8, false, None),
        field("coordinate", DataType::Utf8, false, None),
        // NOTE: the unit of `value` is that of the row's coordinate (φ, %, cycles, γ).
        field("value", DataType::Float64, true, Some("see coordinate")),
        field("step", DataType::UInt64, true, Some("1")),
        field("time", DataType::Float64, true, Some("s")),
    ]);
    Schema::new(fields)
}

/// The columns of `transitions`, with `run_ids` (one per transition) first when given.
pub fn transitions_columns(transitions: &[&Transition], run_ids: Option<&[&str]>) -> Vec<ArrayRef> {
    let t = transitions;
    let mut cols: Vec<ArrayRef> = Vec::new();
    if let Some(ids) = run_ids {
        cols.push(Arc::new(StringArray::from_iter_values(ids.iter())));
    }
    cols.push(Arc::new(UInt32Array::from_iter_values(
        t.iter().map(|t| t.stage),
    )));
    cols.push(Arc::new(StringArray::from_iter_values(
        t.iter().map(|t| t.stage_kind.name()),
    )));
    cols.push(Arc::new(StringArray::from_iter_values(
        t.iter().map(|t| t.detector.as_str()),
    )));
    cols.push(Arc::new(
        t.iter().map(|t| Some(t.fired)).collect::<BooleanArray>(),
    ));
    cols.push(Arc::new(
        t.iter()
            .map(|t| Some(t.ambiguous))
            .collect::<BooleanArray>(),
    ));
    cols.push(Arc::new(StringArray::from_iter_values(
        t.iter().map(|t| t.direction.name()),
    )));
    cols.push(Arc::new(StringArray::from_iter_values(
        t.iter().map(|t| t.coordinate.as_str()),
    )));
    cols.push(Arc::new(
        t.iter().map(|t| t.value).collect::<Float64Array>(),
    ));
    cols.push(Arc::new(t.iter().map(|t| t.step).collect::<UInt64Array>()));
    cols.push(Arc::new(t.iter().map(|t| t.time).collect::<Float64Array>()));
    cols
}

/// Writes a run's `transitions.parquet`.
pub fn write_transitions(
    path: impl AsRef<Path>,
    transitions: &[Transition],
    provenance: &Provenance,
) -> Result<PathBuf, OutputError> {
    let refs: Vec<&Transition> = transitions.iter().collect();
    write_run_table(
        path.as_ref(),
        transitions_schema(false),
        transitions_columns(&refs, None),
        provenance,
    )
}

fn col<'a, T: 'static>(
    batch: &'a RecordBatch,
    name: &str,
    path: &Path,
) -> Result<&'a T, OutputError> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| {
            OutputError::at(
                path,
                format!("column `{name}` missing or of the wrong type"),
            )
        })
}

/// Reads a `transitions.parquet` back (for `jam table` and the summary of finished runs).
pub fn read_transitions(path: impl AsRef<Path>) -> Result<Vec<Transition>, OutputError> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| OutputError::at(path, e))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(|e| OutputError::at(path, e))?
        .build()
        .map_err(|e| OutputError::at(path, e))?;
    let mut out = Vec::new();
    for batch in reader {
        let b = batch.map_err(|e| OutputError::at(path, e))?;
        let stage = col::<UInt32Array>(&b, "stage", path)?;
        let kind = col::<StringArray>(&b, "stage_kind", path)?;
        let detector = col::<StringArray>(&b, "detector", path)?;
        let fired = col::<BooleanArray>(&b, "fired", path)?;
        let ambiguous = col::<BooleanArray>(&b, "ambiguous", path)?;
        let direction = col::<StringArray>(&b, "direction", path)?;
        let coordinate = col::<StringArray>(&b, "coordinate", path)?;
        let value = col::<Float64Array>(&b, "value", path)?;
        let step = col::<UInt64Array>(&b, "step", path)?;
        let time = col::<Float64Array>(&b, "time", path)?;
        for i in 0..b.num_rows() {
            let opt_f = |a: &Float64Array| (!a.is_null(i)).then(|| a.value(i));
            out.push(Transition {
                stage: stage.value(i),
                stage_kind: StageKind::from_name(kind.value(i))
                    .map_err(|e| OutputError::at(path, e))?,
                detector: detector.value(i).to_string(),
                fired: fired.value(i),
                ambiguous: ambiguous.value(i),
                direction: match direction.value(i) {
                    "jamming" => Direction::Jamming,
                    "unjamming" => Direction::Unjamming,
                    other => {
                        return Err(OutputError::at(
                            path,
                            format!("unknown direction `{other}`"),
                        ))
                    }
                },
                coordinate: coordinate.value(i).to_string(),
                value: opt_f(value),
                step: (!step.is_null(i)).then(|| step.value(i)),
                time: opt_f(time),
            });
        }
    }
    Ok(out)
}
