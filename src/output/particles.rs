//! The particle tables of a `dump`: `frames.parquet` (one row per dump: step, time, stage and
//! the cell matrix), `particles.parquet` (one row per particle per dump) and `contacts.parquet`
//! (one row per contact per dump). Each dump is one row group of each table; the three files
//! appear, complete, when the run ends (written atomically).
//!
//! Columns (units in each field's metadata): `frames`: `record, step, time` (s), `stage`,
//! `particles, contacts`, and `cell_ab` = H[a, b] (m) for a, b in x, y, z (the cell vectors are
//! the columns of H: the first is `(cell_xx, cell_yx, cell_zx)`). `particles`: `record, step,
//! id`, then the dumped fields: `x, y, z` (unwrapped, m), `xw, yw, zw` (wrapped, m), `radius`
//! (m), `mass` (kg), `vx, vy, vz` (m/s), `wx, wy, wz` (rad/s), `fx, fy, fz` (N), `contacts`,
//! `rattler`. `contacts`: `record, i, j, branch_x, branch_y, branch_z` (m), `fn` (N),
//! `ft_x, ft_y, ft_z` (N), `sliding`.
//!
//! Owns: these three tables, written and read back. May not touch: what the values mean.

use super::frame::{ContactRow, Frame};
use super::layout::{CONTACTS, FRAMES, PARTICLES};
use super::parquet_io::{field, TableWriter, DEFAULT_ROW_GROUP_ROWS};
use super::{OutputError, Provenance};
use crate::math::{Matrix, Vector};
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::metadata::ParquetMetaData;
use parquet::file::statistics::Statistics;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

const AXES: [&str; 3] = ["x", "y", "z"];

/// A row-group bound no dump reaches: each dump, written and flushed at once, is one row group
/// of `particles` and `contacts`, so that reading one dump reads only its row group.
const ONE_GROUP: usize = u32::MAX as usize;

fn f64s(v: impl IntoIterator<Item = f64>) -> ArrayRef {
    Arc::new(Float64Array::from_iter_values(v))
}

fn u32s(v: impl IntoIterator<Item = u32>) -> ArrayRef {
    Arc::new(UInt32Array::from_iter_values(v))
}

/// Three columns `<names[a]>` of the components of `v`.
fn vector_columns(v: &[Vector]) -> [ArrayRef; 3] {
    [0, 1, 2].map(|a| f64s(v.iter().map(|x| x[a])))
}

fn vector_fields(names: [&str; 3], unit: &str) -> Vec<Field> {
    names
        .iter()
        .map(|n| field(n, DataType::Float64, false, Some(unit)))
        .collect()
}

fn frames_schema() -> Schema {
    let mut f = vec![
        field("record", DataType::UInt32, false, Some("1")),
        field("step", DataType::UInt64, false, Some("1")),
        field("time", DataType::Float64, false, Some("s")),
        field("stage", DataType::UInt32, false, Some("1")),
        field("particles", DataType::UInt32, false, Some("1")),
        field("contacts", DataType::UInt32, false, Some("1")),
    ];
    for a in AXES {
        for b in AXES {
            f.push(field(
                &format!("cell_{a}{b}"),
                DataType::Float64,
                false,
                Some("m"),
            ));
        }
    }
    Schema::new(f)
}

/// The particle columns of a frame: (fields, arrays), `record, step, id` first.
fn particle_columns(fr: &Frame) -> (Vec<Field>, Vec<ArrayRef>) {
    let n = fr.n;
    let mut fields = vec![
        field("record", DataType::UInt32, false, Some("1")),
        field("step", DataType::UInt64, false, Some("1")),
        field("id", DataType::UInt32, false, Some("1")),
    ];
    let mut cols: Vec<ArrayRef> = vec![
        u32s(std::iter::repeat_n(fr.record, n)),
        Arc::new(UInt64Array::from_iter_values(std::iter::repeat_n(
            fr.step, n,
        ))),
        u32s(0..n as u32),
    ];
    let mut vector = |v: &Option<Vec<Vector>>, names: [&str; 3], unit: &str| {
        if let Some(v) = v {
            fields.extend(vector_fields(names, unit));
            cols.extend(vector_columns(v));
        }
    };
    vector(&fr.position, ["x", "y", "z"], "m");
    vector(&fr.wrapped, ["xw", "yw", "zw"], "m");
    let mut scalar = |v: &Option<Vec<f64>>, name: &str, unit: &str| {
        if let Some(v) = v {
            fields.push(field(name, DataType::Float64, false, Some(unit)));
            cols.push(f64s(v.iter().copied()));
        }
    };
    scalar(&fr.radius, "radius", "m");
    scalar(&fr.mass, "mass", "kg");
    let mut vector = |v: &Option<Vec<Vector>>, names: [&str; 3], unit: &str| {
        if let Some(v) = v {
            fields.extend(vector_fields(names, unit));
            cols.extend(vector_columns(v));
        }
    };
    vector(&fr.velocity, ["vx", "vy", "vz"], "m/s");
    vector(&fr.spin, ["wx", "wy", "wz"], "rad/s");
    vector(&fr.force, ["fx", "fy", "fz"], "N");
    if let Some(z) = &fr.contacts {
        fields.push(field("contacts", DataType::UInt32, false, Some("1")));
        cols.push(u32s(z.iter().copied()));
    }
    if let Some(r) = &fr.rattler {
        fields.push(field("rattler", DataType::Boolean, false, None));
        cols.push(Arc::new(BooleanArray::from(r.clone())));
    }
    (fields, cols)
}

fn contacts_schema() -> Schema {
    let mut f = vec![
        field("record", DataType::UInt32, false, Some("1")),
        field("i", DataType::UInt32, false, Some("1")),
        field("j", DataType::UInt32, false, Some("1")),
    ];
    f.extend(vector_fields(["branch_x", "branch_y", "branch_z"], "m"));
    f.push(field("fn", DataType::Float64, false, Some("N")));
    f.extend(vector_fields(["ft_x", "ft_y", "ft_z"], "N"));
    f.push(field("sliding", DataType::Boolean, false, None));
    Schema::new(f)
}

fn contact_columns(record: u32, c: &[ContactRow]) -> Vec<ArrayRef> {
    let branch: Vec<Vector> = c.iter().map(|r| r.branch).collect();
    let ft: Vec<Vector> = c.iter().map(|r| r.ft_n).collect();
    let mut cols = vec![
        u32s(std::iter::repeat_n(record, c.len())),
        u32s(c.iter().map(|r| r.i)),
        u32s(c.iter().map(|r| r.j)),
    ];
    cols.extend(vector_columns(&branch));
    cols.push(f64s(c.iter().map(|r| r.fn_n)));
    cols.extend(vector_columns(&ft));
    cols.push(Arc::new(BooleanArray::from_iter(
        c.iter().map(|r| Some(r.sliding)),
    )));
    cols
}

/// Writes the three tables of a run's dumps, one row group per frame of each.
pub struct ParticleTablesWriter {
    dir: PathBuf,
    provenance: Provenance,
    frames: TableWriter,
    particles: Option<TableWriter>,
    contacts: Option<TableWriter>,
}

impl ParticleTablesWriter {
    /// Starts the tables in the run folder `dir` (nothing appears there until
    /// [`finish`](ParticleTablesWriter::finish)).
    pub fn create(dir: &Path, provenance: &Provenance) -> Result<Self, OutputError> {
        let frames = TableWriter::create(
            &dir.join(FRAMES),
            frames_schema(),
            provenance,
            DEFAULT_ROW_GROUP_ROWS,
        )?;
        Ok(ParticleTablesWriter {
            dir: dir.to_path_buf(),
            provenance: provenance.clone(),
            frames,
            particles: None,
            contacts: None,
        })
    }

    /// Appends one frame. Every frame of a run must hold the same fields.
    pub fn push(&mut self, fr: &Frame) -> Result<(), OutputError> {
        let h = &fr.cell;
        let n_contacts = fr.network.as_ref().map_or(0, Vec::len) as u32;
        let mut cols: Vec<ArrayRef> = vec![
            u32s([fr.record]),
            Arc::new(UInt64Array::from_iter_values([fr.step])),
            f64s([fr.time_s]),
            u32s([fr.stage]),
            u32s([fr.n as u32]),
            u32s([n_contacts]),
        ];
        for a in 0..3 {
            for b in 0..3 {
                cols.push(f64s([h[(a, b)]]));
            }
        }
        self.frames.write_row_group(cols)?;
        let (fields, cols) = particle_columns(fr);
        if self.particles.is_none() {
            let path = self.dir.join(PARTICLES);
            let w = TableWriter::create(&path, Schema::new(fields), &self.provenance, ONE_GROUP)?;
            self.particles = Some(w);
        }
        if let Some(w) = self.particles.as_mut() {
            w.write_row_group(cols)?;
        }
        if let Some(net) = &fr.network {
            if self.contacts.is_none() {
                let path = self.dir.join(CONTACTS);
                let w = TableWriter::create(&path, contacts_schema(), &self.provenance, ONE_GROUP)?;
                self.contacts = Some(w);
            }
            if let Some(w) = self.contacts.as_mut() {
                w.write_row_group(contact_columns(fr.record, net))?;
            }
        }
        Ok(())
    }

    /// Writes the footers and renames the tables into place.
    pub fn finish(self) -> Result<(), OutputError> {
        self.frames.finish()?;
        if let Some(w) = self.particles {
            w.finish()?;
        }
        if let Some(w) = self.contacts {
            w.finish()?;
        }
        Ok(())
    }
}

/// Every batch of a Parquet file.
fn batches(path: &Path) -> Result<Vec<RecordBatch>, OutputError> {
    batches_of_dumps(path, None)
}

/// The batches of a Parquet file whose first column is `record`; with `records`, only of the
/// row groups whose `record` statistics can hold one of them (every row group when a group has
/// no statistics).
fn batches_of_dumps(path: &Path, records: Option<&[u32]>) -> Result<Vec<RecordBatch>, OutputError> {
    let file = std::fs::File::open(path).map_err(|e| OutputError::at(path, e))?;
    let mut builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| OutputError::at(path, e))?;
    if let Some(groups) = records.and_then(|r| groups_holding(builder.metadata(), r)) {
        builder = builder.with_row_groups(groups);
    }
    let reader = builder.build().map_err(|e| OutputError::at(path, e))?;
    reader
        .map(|b| b.map_err(|e| OutputError::at(path, e)))
        .collect()
}

/// The row groups whose first column's (`record`, u32) min and max bracket one of `records`;
/// `None` when a group has no such statistics.
fn groups_holding(meta: &ParquetMetaData, records: &[u32]) -> Option<Vec<usize>> {
    let mut groups = Vec::new();
    for (g, rg) in meta.row_groups().iter().enumerate() {
        let Some(Statistics::Int32(s)) = rg.column(0).statistics() else {
            return None;
        };
        // A u32 column is stored as INT32: the statistics hold its bits.
        let (lo, hi) = (*s.min_opt()? as u32, *s.max_opt()? as u32);
        if records.iter().any(|r| (lo..=hi).contains(r)) {
            groups.push(g);
        }
    }
    Some(groups)
}

/// A column of a batch by name, as the type this module wrote it with.
fn column<'a>(path: &Path, b: &'a RecordBatch, name: &str) -> Result<&'a dyn Array, OutputError> {
    b.column_by_name(name)
        .map(|c| c.as_ref())
        .ok_or_else(|| OutputError::at(path, format!("no column `{name}`: not a table jam wrote")))
}

fn f64_col(path: &Path, b: &RecordBatch, name: &str) -> Result<Vec<f64>, OutputError> {
    let c = column(path, b, name)?;
    c.as_primitive_opt::<Float64Type>()
        .map(|a| a.values().to_vec())
        .ok_or_else(|| OutputError::at(path, format!("column `{name}` is not of f64")))
}

fn u32_col(path: &Path, b: &RecordBatch, name: &str) -> Result<Vec<u32>, OutputError> {
    let c = column(path, b, name)?;
    c.as_primitive_opt::<UInt32Type>()
        .map(|a| a.values().to_vec())
        .ok_or_else(|| OutputError::at(path, format!("column `{name}` is not of u32")))
}

fn bool_col(path: &Path, b: &RecordBatch, name: &str) -> Result<Vec<bool>, OutputError> {
    let c = column(path, b, name)?;
    c.as_boolean_opt()
        .map(|a| a.iter().map(|x| x.unwrap_or(false)).collect())
        .ok_or_else(|| OutputError::at(path, format!("column `{name}` is not boolean")))
}

fn vec_col(
    path: &Path,
    b: &RecordBatch,
    names: [&str; 3],
) -> Result<Option<Vec<Vector>>, OutputError> {
    if b.column_by_name(names[0]).is_none() {
        return Ok(None);
    }
    let [x, y, z] = [0, 1, 2].map(|a| f64_col(path, b, names[a]));
    let (x, y, z) = (x?, y?, z?);
    Ok(Some(
        (0..x.len())
            .map(|k| Vector::new(x[k], y[k], z[k]))
            .collect(),
    ))
}

/// The dump records in `dir`'s `frames.parquet`, in order, as `(record, step)`.
pub fn frame_index(dir: &Path) -> Result<Vec<(u32, u64)>, OutputError> {
    let path = dir.join(FRAMES);
    let mut out = Vec::new();
    for b in batches(&path)? {
        let r = u32_col(&path, &b, "record")?;
        let c = column(&path, &b, "step")?;
        let s = c
            .as_primitive_opt::<UInt64Type>()
            .ok_or_else(|| OutputError::at(&path, "column `step` is not of u64"))?;
        out.extend(r.into_iter().zip(s.values().iter().copied()));
    }
    Ok(out)
}

/// Reads the frames of `records` (dump indices, see [`frame_index`]) from the tables in `dir`.
pub fn read_frames(dir: &Path, records: &[u32]) -> Result<Vec<Frame>, OutputError> {
    let fpath = dir.join(FRAMES);
    let mut frames: Vec<Frame> = Vec::new();
    for b in batches(&fpath)? {
        let rec = u32_col(&fpath, &b, "record")?;
        let time = f64_col(&fpath, &b, "time")?;
        let stage = u32_col(&fpath, &b, "stage")?;
        let n = u32_col(&fpath, &b, "particles")?;
        let step = column(&fpath, &b, "step")?
            .as_primitive_opt::<UInt64Type>()
            .map(|a| a.values().to_vec())
            .ok_or_else(|| OutputError::at(&fpath, "column `step` is not of u64"))?;
        let mut h = Vec::new();
        for a in AXES {
            for c in AXES {
                h.push(f64_col(&fpath, &b, &format!("cell_{a}{c}"))?);
            }
        }
        for k in 0..rec.len() {
            if records.contains(&rec[k]) {
                let cell = Matrix::from_fn(|r, c| h[3 * r + c][k]);
                frames.push(Frame::empty(
                    rec[k],
                    step[k],
                    time[k],
                    stage[k],
                    cell,
                    n[k] as usize,
                ));
            }
        }
    }
    let ppath = dir.join(PARTICLES);
    if ppath.is_file() {
        for b in batches_of_dumps(&ppath, Some(records))? {
            read_particle_batch(&ppath, &b, &mut frames)?;
        }
    }
    let cpath = dir.join(CONTACTS);
    if cpath.is_file() {
        for f in &mut frames {
            f.network = Some(Vec::new());
        }
        for b in batches_of_dumps(&cpath, Some(records))? {
            read_contact_batch(&cpath, &b, &mut frames)?;
        }
    }
    Ok(frames)
}

/// One record's rows in a batch sorted by record: (record, start, end), rows `[start, end)`.
type RecordRun = (u32, usize, usize);

/// The [`RecordRun`]s of a batch sorted by record.
fn record_runs(rec: &[u32]) -> Vec<RecordRun> {
    let mut runs = Vec::new();
    let mut start = 0;
    for k in 1..=rec.len() {
        if k == rec.len() || rec[k] != rec[start] {
            runs.push((rec[start], start, k));
            start = k;
        }
    }
    runs
}

fn read_particle_batch(
    path: &Path,
    b: &RecordBatch,
    frames: &mut [Frame],
) -> Result<(), OutputError> {
    let Some(runs) = wanted_runs(path, b, frames)? else {
        return Ok(());
    };
    let position = vec_col(path, b, ["x", "y", "z"])?;
    let wrapped = vec_col(path, b, ["xw", "yw", "zw"])?;
    let velocity = vec_col(path, b, ["vx", "vy", "vz"])?;
    let spin = vec_col(path, b, ["wx", "wy", "wz"])?;
    let force = vec_col(path, b, ["fx", "fy", "fz"])?;
    let radius = optional(path, b, "radius", f64_col)?;
    let mass = optional(path, b, "mass", f64_col)?;
    let contacts = optional(path, b, "contacts", u32_col)?;
    let rattler = optional(path, b, "rattler", bool_col)?;
    for (r, s, e) in runs {
        let Some(fr) = frames.iter_mut().find(|f| f.record == r) else {
            continue;
        };
        extend(&mut fr.position, &position, s..e);
        extend(&mut fr.wrapped, &wrapped, s..e);
        extend(&mut fr.velocity, &velocity, s..e);
        extend(&mut fr.spin, &spin, s..e);
        extend(&mut fr.force, &force, s..e);
        extend(&mut fr.radius, &radius, s..e);
        extend(&mut fr.mass, &mass, s..e);
        extend(&mut fr.contacts, &contacts, s..e);
        extend(&mut fr.rattler, &rattler, s..e);
    }
    Ok(())
}

/// The record runs of a batch (see [`record_runs`]), or `None` when none of them is one of
/// the `frames` asked for (the batch is skipped without reading its other columns).
fn wanted_runs(
    path: &Path,
    b: &RecordBatch,
    frames: &[Frame],
) -> Result<Option<Vec<RecordRun>>, OutputError> {
    let rec = u32_col(path, b, "record")?;
    let runs = record_runs(&rec);
    let wanted = runs.iter().any(|r| frames.iter().any(|f| f.record == r.0));
    Ok(wanted.then_some(runs))
}

/// The column `name` read by `read`, or `None` when the batch does not have it (a dump
/// without that field).
fn optional<T>(
    path: &Path,
    b: &RecordBatch,
    name: &str,
    read: fn(&Path, &RecordBatch, &str) -> Result<Vec<T>, OutputError>,
) -> Result<Option<Vec<T>>, OutputError> {
    b.column_by_name(name)
        .map(|_| read(path, b, name))
        .transpose()
}

/// Appends rows `rows` of `column` to `into` (a frame may span several batches).
fn extend<T: Clone>(into: &mut Option<Vec<T>>, column: &Option<Vec<T>>, rows: Range<usize>) {
    if let Some(c) = column {
        into.get_or_insert_with(Vec::new)
            .extend_from_slice(&c[rows]);
    }
}

fn read_contact_batch(
    path: &Path,
    b: &RecordBatch,
    frames: &mut [Frame],
) -> Result<(), OutputError> {
    let Some(runs) = wanted_runs(path, b, frames)? else {
        return Ok(());
    };
    let i = u32_col(path, b, "i")?;
    let j = u32_col(path, b, "j")?;
    let branch = vec_col(path, b, ["branch_x", "branch_y", "branch_z"])?.unwrap_or_default();
    let ft = vec_col(path, b, ["ft_x", "ft_y", "ft_z"])?.unwrap_or_default();
    let fnn = f64_col(path, b, "fn")?;
    let sliding = bool_col(path, b, "sliding")?;
    for (r, s, e) in runs {
        let Some(fr) = frames.iter_mut().find(|f| f.record == r) else {
            continue;
        };
        let rows = (s..e).map(|k| ContactRow {
            i: i[k],
            j: j[k],
            branch: branch[k],
            fn_n: fnn[k],
            ft_n: ft[k],
            sliding: sliding[k],
        });
        fr.network.get_or_insert_with(Vec::new).extend(rows);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(record: u32, with_network: bool) -> Frame {
        let cell = Matrix::new(1.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        let mut fr = Frame::empty(record, 100 * record as u64, 0.5 * record as f64, 0, cell, 3);
        let v = |k: f64| {
            vec![
                Vector::new(0.1 * k, 0.2, 0.3),
                Vector::new(0.5, 0.5, k),
                Vector::new(0.9, 0.1, 0.2),
            ]
        };
        fr.position = Some(v(1.0 + record as f64));
        fr.radius = Some(vec![0.1, 0.12, 0.1]);
        fr.force = Some(v(-2.0));
        fr.contacts = Some(vec![1, 1, 0]);
        fr.rattler = Some(vec![true, true, true]);
        fr.network = with_network.then(|| {
            vec![ContactRow {
                i: 0,
                j: 1,
                branch: Vector::new(0.4, 0.3, 0.2),
                fn_n: 2.0,
                ft_n: Vector::new(0.0, 0.1, -0.15),
                sliding: false,
            }]
        });
        fr
    }

    #[test]
    fn frames_read_back_as_written_with_only_the_dumped_fields() {
        let dir = std::env::temp_dir().join(format!("jam-particles-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut w = ParticleTablesWriter::create(&dir, &Provenance::new("h", "r")).unwrap();
        let mut empty = frame(1, true);
        empty.network = Some(Vec::new());
        let written = [frame(0, true), empty, frame(2, true)];
        for f in &written {
            w.push(f).unwrap();
        }
        w.finish().unwrap();
        assert_eq!(frame_index(&dir).unwrap(), [(0, 0), (1, 100), (2, 200)]);
        let back = read_frames(&dir, &[0, 1, 2]).unwrap();
        assert_eq!(back, written);
        assert!(back[0].wrapped.is_none() && back[0].velocity.is_none());
        // One row group per dump (none for an empty network), found by its statistics.
        for (table, n, want) in [(PARTICLES, 3, [2]), (CONTACTS, 2, [1])] {
            let f = std::fs::File::open(dir.join(table)).unwrap();
            let b = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
            assert_eq!(b.metadata().num_row_groups(), n, "{table}");
            assert_eq!(
                groups_holding(b.metadata(), &[2]),
                Some(want.to_vec()),
                "{table}"
            );
        }
        let one = read_frames(&dir, &[2]).unwrap();
        assert_eq!(one, [written[2].clone()]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
