//! A run's identity as columns of its own tables: `run_id`, and one column per swept key of
//! the id (`friction=0.25,seed=3` → `friction` = 0.25, `seed` = 3), so that the tables of a
//! sweep read as one (`pl.scan_parquet("results/exp/*/series.parquet")`) and can be grouped
//! by what was swept.
//!
//! A swept value is its SI number where it is one (`10kPa` → 10000), else its text; a key that
//! is already a column of the table is written as `sweep_<key>`.
//!
//! Owns: the identity columns. May not touch: the physics columns (it appends after them).

use crate::program::sweep::swept_values;
use arrow_array::{ArrayRef, Float64Array, StringArray};
use arrow_schema::{DataType, Field, Schema};
use std::sync::Arc;

/// One identity column's constant value.
#[derive(Clone, Debug, PartialEq)]
enum Value {
    Number(f64),
    Text(String),
}

/// The identity columns of one run's tables.
#[derive(Clone, Debug, PartialEq)]
pub struct RunIdentity {
    columns: Vec<(String, Value)>,
}

impl RunIdentity {
    /// The columns of run `run_id` for a table whose own columns are those of `schema`.
    pub fn of(run_id: &str, schema: &Schema) -> RunIdentity {
        let taken = |name: &str| schema.fields().iter().any(|f| f.name() == name);
        let mut columns = vec![("run_id".to_string(), Value::Text(run_id.to_string()))];
        for v in swept_values(run_id) {
            let mut name = v.key.clone();
            while taken(&name) || columns.iter().any(|(n, _)| *n == name) {
                name = format!("sweep_{name}");
            }
            let value = match v.si {
                Some(x) if x.is_finite() => Value::Number(x),
                _ => Value::Text(v.text.clone()),
            };
            columns.push((name, value));
        }
        RunIdentity { columns }
    }

    /// `schema` with the identity fields after its own.
    pub fn extend(&self, schema: &Schema) -> Schema {
        let mut fields: Vec<Field> = schema.fields().iter().map(|f| (**f).clone()).collect();
        fields.extend(self.columns.iter().map(|(name, v)| {
            let t = match v {
                Value::Number(_) => DataType::Float64,
                Value::Text(_) => DataType::Utf8,
            };
            Field::new(name, t, false)
        }));
        Schema::new_with_metadata(fields, schema.metadata().clone())
    }

    /// The identity columns of a row group of `rows` rows.
    pub fn arrays(&self, rows: usize) -> Vec<ArrayRef> {
        self.columns
            .iter()
            .map(|(_, v)| -> ArrayRef {
                match v {
                    Value::Number(x) => Arc::new(Float64Array::from(vec![*x; rows])),
                    Value::Text(t) => Arc::new(StringArray::from(vec![t.as_str(); rows])),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swept_keys_become_columns_in_si_and_never_shadow_a_column() {
        let own = Schema::new(vec![Field::new("p", DataType::Float64, false)]);
        let id = RunIdentity::of("p=10kPa,seed=3,psd=table", &own);
        let schema = id.extend(&own);
        let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
        assert_eq!(names, ["p", "run_id", "sweep_p", "seed", "psd"]);
        let cols = id.arrays(2);
        let num = |k: usize| {
            cols[k]
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap()
                .value(1)
        };
        assert_eq!(num(1), 1e4, "10 kPa in Pa");
        assert_eq!(num(2), 3.0);
        let text = cols[3].as_any().downcast_ref::<StringArray>().unwrap();
        assert_eq!(text.value(0), "table");
        let run = cols[0].as_any().downcast_ref::<StringArray>().unwrap();
        assert_eq!(run.value(1), "p=10kPa,seed=3,psd=table");
        assert_eq!(
            RunIdentity::of("base", &own).arrays(1).len(),
            1,
            "run_id only"
        );
    }
}
