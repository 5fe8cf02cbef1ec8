//! LAMMPS data files of one frame, through the sample module's writer
//! ([`crate::engine::sample::format_lammps_data`]: `atom_style sphere`, `units si`, the tilt
//! line `xy xz yz` when the cell is not orthogonal). The density column is each particle's
//! mass over its sphere's volume, `ρ = 3m / (4π r³)`, so that LAMMPS integrates the same masses
//! (after any density scaling); the velocities are the fluctuations about the affine field.
//!
//! Owns: the mapping of a frame onto that writer. May not touch: the format itself.

use super::super::frame::Frame;
use super::super::OutputError;
use super::centres;
use crate::engine::sample::{format_lammps_data, Packing};

/// The data file of one frame; needs the centres, the radii and the masses.
pub fn format_frame(fr: &Frame) -> Result<String, OutputError> {
    let pos = centres(fr)?;
    let missing = |what: &str| {
        OutputError::new(format!(
            "dump {} has no {what}; a LAMMPS data file needs radii and masses: add `radius` \
             and `mass` to the `dump` fields, or export the final state (`--record last`)",
            fr.record
        ))
    };
    let radii = fr.radius.as_ref().ok_or_else(|| missing("radii"))?;
    let masses = fr.mass.as_ref().ok_or_else(|| missing("masses"))?;
    let density = radii
        .iter()
        .zip(masses)
        .map(|(r, m)| 3.0 * m / (4.0 * std::f64::consts::PI * r * r * r))
        .collect();
    let packing = Packing {
        cell: fr.cell,
        positions: pos.to_vec(),
        radii: radii.clone(),
        density_kg_per_m3: density,
        velocities: fr.velocity.clone(),
    };
    format_lammps_data(&packing).map_err(|e| OutputError::new(e.to_string()))
}
