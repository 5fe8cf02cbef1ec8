//! A Parquet file read into named columns, by name, whatever the writer's physical types: the
//! figures need floats, booleans and strings, and tolerate any integer or float width, plain or
//! dictionary-encoded strings, and nulls. Nothing here knows what a column means.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{
    Float32Type, Float64Type, Int16Type, Int32Type, Int64Type, Int8Type, UInt16Type, UInt32Type,
    UInt64Type, UInt8Type,
};
use arrow_array::{Array, ArrayRef, RecordBatch};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use super::FigureError;

/// One column's values, row by row; `None` is a null.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Any integer or float column, widened to `f64`.
    Number(Vec<Option<f64>>),
    /// A boolean column.
    Bool(Vec<Option<bool>>),
    /// A string column (plain, large, view or dictionary-encoded).
    Text(Vec<Option<String>>),
    /// A column of a type the figures never read (kept so that its presence is known).
    Other(String),
}

/// A whole Parquet file, columns by name.
#[derive(Clone, Debug)]
pub struct Table {
    /// Where it was read from (for error messages).
    pub path: PathBuf,
    /// Number of rows.
    pub rows: usize,
    /// Columns by name, in name order.
    pub columns: BTreeMap<String, Column>,
}

impl Table {
    /// Reads every column of the Parquet file at `path`.
    pub fn read(path: &Path) -> Result<Table, FigureError> {
        let file = File::open(path).map_err(|source| FigureError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let parquet_error = |e: &dyn std::fmt::Display| FigureError::Parquet {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .map_err(|e| parquet_error(&e))?
            .build()
            .map_err(|e| parquet_error(&e))?;
        let mut table = Table {
            path: path.to_path_buf(),
            rows: 0,
            columns: BTreeMap::new(),
        };
        let mut first = true;
        for batch in reader {
            let batch: RecordBatch = batch.map_err(|e| parquet_error(&e))?;
            let schema = batch.schema();
            for (field, array) in schema.fields().iter().zip(batch.columns()) {
                let values = convert(array);
                if first {
                    table.columns.insert(field.name().clone(), values);
                } else if let Some(existing) = table.columns.get_mut(field.name()) {
                    append(existing, values);
                }
            }
            table.rows += batch.num_rows();
            first = false;
        }
        Ok(table)
    }

    /// Whether the table has a column of this name.
    pub fn has(&self, name: &str) -> bool {
        self.columns.contains_key(name)
    }

    /// A numeric column; `Ok(None)` when absent, an error when present with a non-numeric type.
    pub fn numbers(&self, name: &str) -> Result<Option<&[Option<f64>]>, FigureError> {
        match self.columns.get(name) {
            None => Ok(None),
            Some(Column::Number(v)) => Ok(Some(v)),
            Some(other) => Err(self.wrong_type(name, "a number", other)),
        }
    }

    /// A numeric column the caller cannot do without.
    pub fn required_numbers(&self, name: &str) -> Result<&[Option<f64>], FigureError> {
        self.numbers(name)?.ok_or_else(|| self.missing(name))
    }

    /// A boolean column; `Ok(None)` when absent.
    pub fn bools(&self, name: &str) -> Result<Option<&[Option<bool>]>, FigureError> {
        match self.columns.get(name) {
            None => Ok(None),
            Some(Column::Bool(v)) => Ok(Some(v)),
            Some(other) => Err(self.wrong_type(name, "a boolean", other)),
        }
    }

    /// A string column; `Ok(None)` when absent.
    pub fn texts(&self, name: &str) -> Result<Option<&[Option<String>]>, FigureError> {
        match self.columns.get(name) {
            None => Ok(None),
            Some(Column::Text(v)) => Ok(Some(v)),
            Some(other) => Err(self.wrong_type(name, "a string", other)),
        }
    }

    /// A string column the caller cannot do without.
    pub fn required_texts(&self, name: &str) -> Result<&[Option<String>], FigureError> {
        self.texts(name)?.ok_or_else(|| self.missing(name))
    }

    /// The error for a required column that is absent.
    pub fn missing(&self, name: &str) -> FigureError {
        FigureError::Column {
            path: self.path.clone(),
            column: name.to_string(),
            message: "missing".to_string(),
        }
    }

    fn wrong_type(&self, name: &str, wanted: &str, found: &Column) -> FigureError {
        let found = match found {
            Column::Number(_) => "a number".to_string(),
            Column::Bool(_) => "a boolean".to_string(),
            Column::Text(_) => "a string".to_string(),
            Column::Other(t) => t.clone(),
        };
        FigureError::Column {
            path: self.path.clone(),
            column: name.to_string(),
            message: format!("expected {wanted}, found {found}"),
        }
    }
}

fn append(existing: &mut Column, more: Column) {
    match (existing, more) {
        (Column::Number(a), Column::Number(b)) => a.extend(b),
        (Column::Bool(a), Column::Bool(b)) => a.extend(b),
        (Column::Text(a), Column::Text(b)) => a.extend(b),
        // NOTE: a schema cannot change between batches of one Parquet file; keep the first.
        _ => {}
    }
}

fn numbers_of<T>(array: &ArrayRef) -> Column
where
    T: arrow_array::ArrowPrimitiveType,
    T::Native: Into<Widened>,
{
    let a = array.as_primitive::<T>();
    Column::Number(
        (0..a.len())
            .map(|i| (!a.is_null(i)).then(|| a.value(i).into().0))
            .collect(),
    )
}

/// A widening of every Arrow native numeric type to `f64` (u64/i64 round above 2^53, which
/// no step count or index reaches).
struct Widened(f64);

macro_rules! widen {
    ($($t:ty),*) => {$(
        impl From<$t> for Widened {
            #[allow(clippy::cast_precision_loss, clippy::cast_lossless)]
            fn from(v: $t) -> Widened { Widened(v as f64) }
        }
    )*};
}
widen!(i8, i16, i32, i64, u8, u16, u32, u64, f32, f64);

fn texts_of(array: &dyn Array) -> Option<Vec<Option<String>>> {
    if let Some(a) = array.as_string_opt::<i32>() {
        return Some(
            (0..a.len())
                .map(|i| (!a.is_null(i)).then(|| a.value(i).to_string()))
                .collect(),
        );
    }
    if let Some(a) = array.as_string_opt::<i64>() {
        return Some(
            (0..a.len())
                .map(|i| (!a.is_null(i)).then(|| a.value(i).to_string()))
                .collect(),
        );
    }
    if let Some(a) = array.as_string_view_opt() {
        return Some(
            (0..a.len())
                .map(|i| (!a.is_null(i)).then(|| a.value(i).to_string()))
                .collect(),
        );
    }
    if let Some(d) = array.as_any_dictionary_opt() {
        let values = texts_of(d.values().as_ref())?;
        let keys = d.normalized_keys();
        return Some(
            (0..d.len())
                .map(|i| {
                    if d.is_null(i) {
                        None
                    } else {
                        values.get(keys[i]).cloned().flatten()
                    }
                })
                .collect(),
        );
    }
    None
}

fn convert(array: &ArrayRef) -> Column {
    match array.data_type() {
        DataType::Float64 => numbers_of::<Float64Type>(array),
        DataType::Float32 => numbers_of::<Float32Type>(array),
        DataType::Int8 => numbers_of::<Int8Type>(array),
        DataType::Int16 => numbers_of::<Int16Type>(array),
        DataType::Int32 => numbers_of::<Int32Type>(array),
        DataType::Int64 => numbers_of::<Int64Type>(array),
        DataType::UInt8 => numbers_of::<UInt8Type>(array),
        DataType::UInt16 => numbers_of::<UInt16Type>(array),
        DataType::UInt32 => numbers_of::<UInt32Type>(array),
        DataType::UInt64 => numbers_of::<UInt64Type>(array),
        DataType::Boolean => {
            let a = array.as_boolean();
            Column::Bool(
                (0..a.len())
                    .map(|i| (!a.is_null(i)).then(|| a.value(i)))
                    .collect(),
            )
        }
        other => match texts_of(array.as_ref()) {
            Some(t) => Column::Text(t),
            None => Column::Other(other.to_string()),
        },
    }
}
