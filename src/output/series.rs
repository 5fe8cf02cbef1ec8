//! `series.parquet`: one row per record, every column of the criteria spec under its contract
//! name, the unit of each numeric column in its field metadata (`unit`), zstd, written in
//! bounded row groups during the run (memory does not grow with run length), provenance in the
//! key-value metadata, and renamed into place only when the run finishes.
//!
//! The percolation columns are expanded per configured k, in the order of the configuration:
//! `perc_k1_x`, `perc_k1_y`, `perc_k1_z`, `perc_k1_wrap_x`, … `perc_k1p5_x`, ….
//!
//! Owns: the series schema and its writer. May not touch: the values (computed by
//! [`crate::criteria`]).

use super::parquet_io::{field, TableWriter, DEFAULT_ROW_GROUP_ROWS};
use super::{OutputError, Provenance};
use crate::criteria::detect::percolation::k_label;
use crate::criteria::series::{Percolation, SeriesRow};
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How a column reads its value from a row.
#[derive(Clone, Copy)]
enum Get {
    U64(fn(&SeriesRow) -> u64),
    U32(fn(&SeriesRow) -> u32),
    Str(fn(&SeriesRow) -> &str),
    F64(fn(&SeriesRow) -> f64),
    OptF64(fn(&SeriesRow) -> Option<f64>),
}

/// A fixed (non-percolation) column: name, unit, getter.
type Column = (&'static str, Option<&'static str>, Get);

/// The columns before the percolation block, in the spec's order.
const HEAD: &[Column] = &[
    ("step", Some("1"), Get::U64(|r| r.step)),
    ("time", Some("s"), Get::F64(|r| r.time)),
    ("stage", Some("1"), Get::U32(|r| r.stage)),
    ("stage_kind", None, Get::Str(|r| &r.stage_kind)),
    ("phi", Some("1"), Get::F64(|r| r.phi)),
    ("p", Some("Pa"), Get::F64(|r| r.p)),
    ("q", Some("Pa"), Get::F64(|r| r.q)),
    ("sigma_xx", Some("Pa"), Get::F64(|r| r.sigma_xx)),
    ("sigma_yy", Some("Pa"), Get::F64(|r| r.sigma_yy)),
    ("sigma_zz", Some("Pa"), Get::F64(|r| r.sigma_zz)),
    ("sigma_xy", Some("Pa"), Get::F64(|r| r.sigma_xy)),
    ("sigma_yz", Some("Pa"), Get::F64(|r| r.sigma_yz)),
    ("sigma_xz", Some("Pa"), Get::F64(|r| r.sigma_xz)),
    ("q_target", Some("Pa"), Get::OptF64(|r| r.q_target)),
    ("p_target", Some("Pa"), Get::OptF64(|r| r.p_target)),
    ("eps_v", Some("1"), Get::F64(|r| r.eps_v)),
    ("eps_a", Some("1"), Get::F64(|r| r.eps_a)),
    ("eps_q", Some("1"), Get::F64(|r| r.eps_q)),
    ("gamma", Some("1"), Get::F64(|r| r.gamma)),
    ("eps_v_stage", Some("1"), Get::F64(|r| r.eps_v_stage)),
    ("eps_a_stage", Some("1"), Get::F64(|r| r.eps_a_stage)),
    ("eps_q_stage", Some("1"), Get::F64(|r| r.eps_q_stage)),
    ("gamma_stage", Some("1"), Get::F64(|r| r.gamma_stage)),
    ("cycle", Some("1"), Get::OptF64(|r| r.cycle)),
    ("coord_cr", Some("1"), Get::F64(|r| r.coord_cr)),
    ("coord_star", Some("1"), Get::F64(|r| r.coord_star)),
    ("coord_mech", Some("1"), Get::OptF64(|r| r.coord_mech)),
    (
        "coord_mech_thornton",
        Some("1"),
        Get::OptF64(|r| r.coord_mech_thornton),
    ),
    (
        "sliding_fraction",
        Some("1"),
        Get::F64(|r| r.sliding_fraction),
    ),
    ("coord_iso", Some("1"), Get::F64(|r| r.coord_iso)),
    ("n_rattlers", Some("1"), Get::U64(|r| r.n_rattlers)),
    (
        "nonrattler_fraction",
        Some("1"),
        Get::F64(|r| r.nonrattler_fraction),
    ),
    ("e_kin", Some("J"), Get::F64(|r| r.e_kin)),
    ("e_pot", Some("J"), Get::F64(|r| r.e_pot)),
    ("energy_ratio", Some("1"), Get::OptF64(|r| r.energy_ratio)),
];

/// The columns after the percolation block.
const TAIL: &[Column] = &[
    ("w2_micro", Some("J"), Get::OptF64(|r| r.w2_micro)),
    ("w2_micro_norm", Some("1"), Get::OptF64(|r| r.w2_micro_norm)),
    ("w2_macro", Some("J"), Get::OptF64(|r| r.w2_macro)),
    ("w2_macro_norm", Some("1"), Get::OptF64(|r| r.w2_macro_norm)),
    (
        "inertial_number",
        Some("1"),
        Get::OptF64(|r| r.inertial_number),
    ),
    (
        "unbalanced_force",
        Some("1"),
        Get::OptF64(|r| r.unbalanced_force),
    ),
    ("order_q6", Some("1"), Get::OptF64(|r| r.order_q6)),
    ("overlap_max", Some("1"), Get::OptF64(|r| r.overlap_max)),
];

const AXES: [&str; 3] = ["x", "y", "z"];

/// Key-value metadata key (after the `jam.` prefix) holding the configured k values, so that a
/// reader can rebuild the percolation networks exactly.
pub const PERCOLATION_K_KEY: &str = "percolation_k";

fn format_ks(ks: &[f64]) -> String {
    ks.iter()
        .map(|k| format!("{k}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// The percolation column names for one k: indices x, y, z, then wrap flags x, y, z.
pub fn percolation_columns(k: f64) -> [String; 6] {
    let l = k_label(k);
    [
        format!("perc_k{l}_x"),
        format!("perc_k{l}_y"),
        format!("perc_k{l}_z"),
        format!("perc_k{l}_wrap_x"),
        format!("perc_k{l}_wrap_y"),
        format!("perc_k{l}_wrap_z"),
    ]
}

fn data_type(g: Get) -> (DataType, bool) {
    match g {
        Get::U64(_) => (DataType::UInt64, false),
        Get::U32(_) => (DataType::UInt32, false),
        Get::Str(_) => (DataType::Utf8, false),
        Get::F64(_) => (DataType::Float64, false),
        Get::OptF64(_) => (DataType::Float64, true),
    }
}

/// The Arrow schema of `series.parquet` for the configured percolation k values.
pub fn series_schema(percolation_k: &[f64]) -> Schema {
    let fixed = |cols: &[Column]| -> Vec<Field> {
        cols.iter()
            .map(|(name, unit, g)| {
                let (t, nullable) = data_type(*g);
                field(name, t, nullable, *unit)
            })
            .collect()
    };
    let mut fields = fixed(HEAD);
    for &k in percolation_k {
        let names = percolation_columns(k);
        for name in &names[..3] {
            fields.push(field(name, DataType::Float64, false, Some("1")));
        }
        for name in &names[3..] {
            fields.push(field(name, DataType::Boolean, false, None));
        }
    }
    fields.extend(fixed(TAIL));
    Schema::new(fields)
}

/// The column names of `series.parquet`, in order.
pub fn series_column_names(percolation_k: &[f64]) -> Vec<String> {
    series_schema(percolation_k)
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect()
}

fn column(rows: &[SeriesRow], g: Get) -> ArrayRef {
    match g {
        Get::U64(f) => Arc::new(UInt64Array::from_iter_values(rows.iter().map(f))),
        Get::U32(f) => Arc::new(UInt32Array::from_iter_values(rows.iter().map(f))),
        Get::Str(f) => Arc::new(StringArray::from_iter_values(rows.iter().map(f))),
        Get::F64(f) => Arc::new(Float64Array::from_iter_values(rows.iter().map(f))),
        Get::OptF64(f) => Arc::new(rows.iter().map(f).collect::<Float64Array>()),
    }
}

/// Streams SeriesRows into `series.parquet`: rows are buffered up to the row-group size, then
/// written and flushed as one row group; [`finish`](SeriesWriter::finish) writes the footer and
/// renames the file into place. Dropped without `finish` (a failed run), it leaves no file.
pub struct SeriesWriter {
    writer: TableWriter,
    percolation_k: Vec<f64>,
    buffer: Vec<SeriesRow>,
    row_group_rows: usize,
    rows_written: u64,
}

impl SeriesWriter {
    /// Opens `path` for the configured percolation k values, with the default row group of
    /// [`DEFAULT_ROW_GROUP_ROWS`] rows.
    pub fn create(
        path: impl AsRef<Path>,
        percolation_k: &[f64],
        provenance: &Provenance,
    ) -> Result<SeriesWriter, OutputError> {
        SeriesWriter::with_row_group_rows(path, percolation_k, provenance, DEFAULT_ROW_GROUP_ROWS)
    }

    /// Opens `path` with `row_group_rows` rows per row group (at least 1).
    pub fn with_row_group_rows(
        path: impl AsRef<Path>,
        percolation_k: &[f64],
        provenance: &Provenance,
        row_group_rows: usize,
    ) -> Result<SeriesWriter, OutputError> {
        let row_group_rows = row_group_rows.max(1);
        let mut provenance = provenance.clone();
        provenance
            .extra
            .push((PERCOLATION_K_KEY.to_string(), format_ks(percolation_k)));
        let writer = TableWriter::create(
            path.as_ref(),
            series_schema(percolation_k),
            &provenance,
            row_group_rows,
        )?;
        Ok(SeriesWriter {
            writer,
            percolation_k: percolation_k.to_vec(),
            buffer: Vec::with_capacity(row_group_rows),
            row_group_rows,
            rows_written: 0,
        })
    }

    /// Appends one record's row. Its percolation networks must be those configured, in order.
    pub fn push(&mut self, row: &SeriesRow) -> Result<(), OutputError> {
        let ks: Vec<f64> = row.percolation.iter().map(|p| p.k).collect();
        if ks != self.percolation_k {
            return Err(OutputError::new(format!(
                "series row at step {} has percolation k = {:?}, the table was opened for {:?}",
                row.step, ks, self.percolation_k
            )));
        }
        self.buffer.push(row.clone());
        if self.buffer.len() >= self.row_group_rows {
            self.flush_row_group()?;
        }
        Ok(())
    }

    /// Rows pushed so far.
    pub fn rows(&self) -> u64 {
        self.rows_written + self.buffer.len() as u64
    }

    /// Rows buffered in memory, not yet written (never more than one row group).
    pub fn buffered_rows(&self) -> usize {
        self.buffer.len()
    }

    fn flush_row_group(&mut self) -> Result<(), OutputError> {
        if self.buffer.is_empty() {
            return Ok(());
        }
        let rows = &self.buffer;
        let mut cols: Vec<ArrayRef> = HEAD.iter().map(|c| column(rows, c.2)).collect();
        for n in 0..self.percolation_k.len() {
            for axis in 0..AXES.len() {
                cols.push(Arc::new(Float64Array::from_iter_values(
                    rows.iter().map(|r| r.percolation[n].index[axis]),
                )));
            }
            for axis in 0..AXES.len() {
                cols.push(Arc::new(
                    rows.iter()
                        .map(|r| Some(r.percolation[n].wraps[axis]))
                        .collect::<BooleanArray>(),
                ));
            }
        }
        cols.extend(TAIL.iter().map(|c| column(rows, c.2)));
        self.writer.write_row_group(cols)?;
        self.rows_written += self.buffer.len() as u64;
        self.buffer.clear();
        Ok(())
    }

    /// Writes the last row group and the footer, and renames the file into place.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        self.flush_row_group()?;
        self.writer.finish()
    }

    /// Writes what was recorded as `dest` instead (a failed run's
    /// [`series.partial.parquet`](super::layout::SERIES_PARTIAL)).
    pub fn finish_as(mut self, dest: PathBuf) -> Result<PathBuf, OutputError> {
        self.flush_row_group()?;
        self.writer.finish_as(dest)
    }
}

fn typed<'a, T: 'static>(
    b: &'a RecordBatch,
    name: &str,
    path: &Path,
) -> Result<&'a T, OutputError> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| {
            OutputError::at(
                path,
                format!("column `{name}` missing or of the wrong type"),
            )
        })
}

/// Reads a `series.parquet` back into rows (to re-run the detectors on a finished run, with
/// other thresholds). The percolation k values come from the file's `jam.percolation_k`
/// metadata.
pub fn read_series(path: impl AsRef<Path>) -> Result<Vec<SeriesRow>, OutputError> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| OutputError::at(path, e))?;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| OutputError::at(path, e))?;
    let key = format!("jam.{PERCOLATION_K_KEY}");
    let ks_text = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|kv| kv.key == key))
        .and_then(|kv| kv.value.clone())
        .ok_or_else(|| OutputError::at(path, format!("no `{key}` metadata: not a jam series")))?;
    let ks: Vec<f64> = if ks_text.is_empty() {
        Vec::new()
    } else {
        ks_text
            .split(',')
            .map(|k| k.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| OutputError::at(path, format!("`{key}` = `{ks_text}`: {e}")))?
    };
    let reader = builder.build().map_err(|e| OutputError::at(path, e))?;
    let mut out = Vec::new();
    for batch in reader {
        let b = batch.map_err(|e| OutputError::at(path, e))?;
        let f = |name: &str| typed::<Float64Array>(&b, name, path);
        let u64s = |name: &str| typed::<UInt64Array>(&b, name, path);
        let (step, n_rattlers) = (u64s("step")?, u64s("n_rattlers")?);
        let stage = typed::<UInt32Array>(&b, "stage", path)?;
        let kind = typed::<StringArray>(&b, "stage_kind", path)?;
        let names = |cols: &[Column]| -> Vec<&'static str> { cols.iter().map(|c| c.0).collect() };
        let mut floats = std::collections::HashMap::new();
        for name in names(HEAD).into_iter().chain(names(TAIL)) {
            if let Ok(a) = f(name) {
                floats.insert(name, a);
            }
        }
        let mut perc = Vec::new();
        for &k in &ks {
            let c = percolation_columns(k);
            let idx = [f(&c[0])?, f(&c[1])?, f(&c[2])?];
            let b3 = |n: usize| typed::<BooleanArray>(&b, &c[n], path);
            perc.push((k, idx, [b3(3)?, b3(4)?, b3(5)?]));
        }
        let get = |name: &str| -> Result<&Float64Array, OutputError> {
            floats.get(name).copied().ok_or_else(|| {
                OutputError::at(
                    path,
                    format!("column `{name}` missing or of the wrong type"),
                )
            })
        };
        for i in 0..b.num_rows() {
            let v = |name: &str| -> Result<f64, OutputError> { Ok(get(name)?.value(i)) };
            let o = |name: &str| -> Result<Option<f64>, OutputError> {
                let a = get(name)?;
                Ok((!a.is_null(i)).then(|| a.value(i)))
            };
            out.push(SeriesRow {
                step: step.value(i),
                time: v("time")?,
                stage: stage.value(i),
                stage_kind: kind.value(i).to_string(),
                phi: v("phi")?,
                p: v("p")?,
                q: v("q")?,
                sigma_xx: v("sigma_xx")?,
                sigma_yy: v("sigma_yy")?,
                sigma_zz: v("sigma_zz")?,
                sigma_xy: v("sigma_xy")?,
                sigma_yz: v("sigma_yz")?,
                sigma_xz: v("sigma_xz")?,
                q_target: o("q_target")?,
                p_target: o("p_target")?,
                eps_v: v("eps_v")?,
                eps_a: v("eps_a")?,
                eps_q: v("eps_q")?,
                gamma: v("gamma")?,
                eps_v_stage: v("eps_v_stage")?,
                eps_a_stage: v("eps_a_stage")?,
                eps_q_stage: v("eps_q_stage")?,
                gamma_stage: v("gamma_stage")?,
                cycle: o("cycle")?,
                coord_cr: v("coord_cr")?,
                coord_star: v("coord_star")?,
                coord_mech: o("coord_mech")?,
                coord_mech_thornton: o("coord_mech_thornton")?,
                sliding_fraction: v("sliding_fraction")?,
                coord_iso: v("coord_iso")?,
                n_rattlers: n_rattlers.value(i),
                nonrattler_fraction: v("nonrattler_fraction")?,
                e_kin: v("e_kin")?,
                e_pot: v("e_pot")?,
                energy_ratio: o("energy_ratio")?,
                percolation: perc
                    .iter()
                    .map(|(k, idx, w)| Percolation {
                        k: *k,
                        index: [idx[0].value(i), idx[1].value(i), idx[2].value(i)],
                        wraps: [w[0].value(i), w[1].value(i), w[2].value(i)],
                    })
                    .collect(),
                w2_micro: o("w2_micro")?,
                w2_micro_norm: o("w2_micro_norm")?,
                w2_macro: o("w2_macro")?,
                w2_macro_norm: o("w2_macro_norm")?,
                inertial_number: o("inertial_number")?,
                unbalanced_force: o("unbalanced_force")?,
                order_q6: o("order_q6")?,
                // Absent from series written before the column: null.
                overlap_max: floats
                    .get("overlap_max")
                    .and_then(|a| (!a.is_null(i)).then(|| a.value(i))),
            });
        }
    }
    Ok(out)
}

/// The unit of a series column as its schema records it (`"Pa"`, `"s"`, `"J"`, `"1"` for a
/// number), `None` for text or an unknown name. A stage-relative column (`eps_a_stage`,
/// `time_stage`) has the unit of its base column.
pub fn column_unit(name: &str) -> Option<&'static str> {
    let find = |n: &str| {
        HEAD.iter()
            .chain(TAIL)
            .find(|(c, _, _)| *c == n)
            .and_then(|(_, u, _)| *u)
    };
    find(name).or_else(|| find(name.strip_suffix("_stage")?))
}
