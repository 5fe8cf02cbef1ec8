//! `sample.parquet`: the generated packing's particles (`id`, `radius` in m, `mass` in kg), so
//! that the size distribution (the paper's Fig. 4) can be plotted against its target.
//!
//! Owns: that table. May not touch: sample generation.

use super::parquet_io::{field, write_run_table};
use super::{OutputError, Provenance};
use arrow_array::{ArrayRef, Float64Array, UInt32Array};
use arrow_schema::{DataType, Schema};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The schema: `id` (u32), `radius` (m), `mass` (kg).
pub fn sample_schema() -> Schema {
    Schema::new(vec![
        field("id", DataType::UInt32, false, Some("1")),
        field("radius", DataType::Float64, false, Some("m")),
        field("mass", DataType::Float64, false, Some("kg")),
    ])
}

/// Writes the particles: ids 0..N, radii (m) and masses (kg), which must have equal lengths and
/// be positive and finite.
pub fn write_sample(
    path: impl AsRef<Path>,
    radii_m: &[f64],
    masses_kg: &[f64],
    provenance: &Provenance,
) -> Result<PathBuf, OutputError> {
    let path = path.as_ref();
    if radii_m.len() != masses_kg.len() {
        return Err(OutputError::at(
            path,
            format!("{} radii but {} masses", radii_m.len(), masses_kg.len()),
        ));
    }
    if radii_m.len() > u32::MAX as usize {
        return Err(OutputError::at(path, "more particles than u32 ids"));
    }
    for (i, (&r, &m)) in radii_m.iter().zip(masses_kg).enumerate() {
        if !(r.is_finite() && r > 0.0 && m.is_finite() && m > 0.0) {
            return Err(OutputError::at(
                path,
                format!("particle {i} has radius {r} m and mass {m} kg (both must be positive)"),
            ));
        }
    }
    let cols: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from_iter_values(0..radii_m.len() as u32)),
        Arc::new(Float64Array::from(radii_m.to_vec())),
        Arc::new(Float64Array::from(masses_kg.to_vec())),
    ];
    write_run_table(path, sample_schema(), cols, provenance)
}
