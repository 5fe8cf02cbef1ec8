//! The Parquet plumbing shared by every table: field definitions with units, writer properties
//! (zstd, bounded row groups, provenance in the Parquet and the Arrow schema metadata), and an
//! atomic Arrow writer.
//!
//! Owns: how tables are encoded. May not touch: what their columns mean.

use super::atomic::AtomicFile;
use super::run_identity::RunIdentity;
use super::{OutputError, Provenance};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// The field-metadata key that holds a column's unit (`Pa`, `s`, `J`, `1` for dimensionless).
pub const UNIT_KEY: &str = "unit";

/// Rows per row group unless the caller asks otherwise: small enough that a writer holds little
/// memory, large enough for good compression.
pub const DEFAULT_ROW_GROUP_ROWS: usize = 4096;

/// zstd level of every table.
pub const ZSTD_LEVEL: i32 = 3;

/// A field with an optional unit in its metadata.
pub fn field(name: &str, data_type: DataType, nullable: bool, unit: Option<&str>) -> Field {
    let f = Field::new(name, data_type, nullable);
    match unit {
        Some(u) => f.with_metadata(HashMap::from([(UNIT_KEY.to_string(), u.to_string())])),
        None => f,
    }
}

/// Writer properties: zstd, `row_group_rows` rows per group, provenance as key-value metadata.
pub fn properties(
    provenance: &Provenance,
    row_group_rows: usize,
) -> Result<WriterProperties, OutputError> {
    let kv = provenance
        .key_values()
        .into_iter()
        .map(|(k, v)| KeyValue::new(k, v))
        .collect();
    Ok(WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(ZSTD_LEVEL)?))
        .set_max_row_group_row_count(Some(row_group_rows.max(1)))
        .set_created_by(format!("jam {}", provenance.jam_version))
        .set_key_value_metadata(Some(kv))
        .build())
}

/// An Arrow → Parquet writer onto an atomic file: nothing appears at the destination until
/// [`TableWriter::finish`].
pub struct TableWriter {
    writer: ArrowWriter<AtomicFile>,
    schema: SchemaRef,
    identity: Option<RunIdentity>,
}

impl TableWriter {
    /// Opens a writer for `schema` at `path`.
    pub fn create(
        path: &Path,
        schema: Schema,
        provenance: &Provenance,
        row_group_rows: usize,
    ) -> Result<TableWriter, OutputError> {
        // Provenance also in the Arrow schema's metadata, where Arrow readers (pyarrow's
        // `schema.metadata`, polars) look for it; the Parquet key-value metadata keeps it too.
        let mut metadata = schema.metadata().clone();
        metadata.extend(provenance.key_values());
        let schema = Arc::new(schema.with_metadata(metadata));
        let file = AtomicFile::create(path)?;
        let writer = ArrowWriter::try_new(
            file,
            schema.clone(),
            Some(properties(provenance, row_group_rows)?),
        )
        .map_err(|e| OutputError::at(path, e))?;
        Ok(TableWriter {
            writer,
            schema,
            identity: None,
        })
    }

    /// A writer for one run's table: `schema`, then the run's identity columns
    /// ([`RunIdentity`] of `provenance.run_id`), which every row group gets without the caller
    /// passing them.
    pub fn create_for_run(
        path: &Path,
        schema: Schema,
        provenance: &Provenance,
        row_group_rows: usize,
    ) -> Result<TableWriter, OutputError> {
        let identity = RunIdentity::of(&provenance.run_id, &schema);
        let mut w =
            TableWriter::create(path, identity.extend(&schema), provenance, row_group_rows)?;
        w.identity = Some(identity);
        Ok(w)
    }

    /// The table's schema.
    pub fn schema(&self) -> &SchemaRef {
        &self.schema
    }

    /// Writes `columns` (in schema order) as one row group, flushed to the file now.
    pub fn write_row_group(&mut self, mut columns: Vec<ArrayRef>) -> Result<(), OutputError> {
        if let Some(id) = &self.identity {
            let rows = columns.first().map_or(0, |c| c.len());
            columns.extend(id.arrays(rows));
        }
        let batch = RecordBatch::try_new(self.schema.clone(), columns)?;
        self.writer.write(&batch)?;
        self.writer.flush()?;
        Ok(())
    }

    /// Writes the footer, fsyncs, and renames the file into place.
    pub fn finish(self) -> Result<std::path::PathBuf, OutputError> {
        let file = self.writer.into_inner()?;
        file.finish()
    }

    /// [`finish`](TableWriter::finish) under another name in the same folder.
    pub fn finish_as(self, dest: std::path::PathBuf) -> Result<std::path::PathBuf, OutputError> {
        let file = self.writer.into_inner()?;
        file.finish_as(dest)
    }
}

/// Writes a whole (small) table in one go.
pub fn write_table(
    path: &Path,
    schema: Schema,
    columns: Vec<ArrayRef>,
    provenance: &Provenance,
) -> Result<std::path::PathBuf, OutputError> {
    let w = TableWriter::create(path, schema, provenance, DEFAULT_ROW_GROUP_ROWS)?;
    write_all(w, columns)
}

/// [`write_table`] for one run's table, with its identity columns
/// ([`TableWriter::create_for_run`]).
pub fn write_run_table(
    path: &Path,
    schema: Schema,
    columns: Vec<ArrayRef>,
    provenance: &Provenance,
) -> Result<std::path::PathBuf, OutputError> {
    let w = TableWriter::create_for_run(path, schema, provenance, DEFAULT_ROW_GROUP_ROWS)?;
    write_all(w, columns)
}

fn write_all(
    mut w: TableWriter,
    columns: Vec<ArrayRef>,
) -> Result<std::path::PathBuf, OutputError> {
    let rows = columns.first().map_or(0, |c| c.len());
    // NOTE: an empty table still gets its schema and footer; a non-empty one is cut into
    // bounded row groups.
    if rows > 0 {
        let mut start = 0;
        while start < rows {
            let len = DEFAULT_ROW_GROUP_ROWS.min(rows - start);
            w.write_row_group(columns.iter().map(|c| c.slice(start, len)).collect())?;
            start += len;
        }
    }
    w.finish()
}
