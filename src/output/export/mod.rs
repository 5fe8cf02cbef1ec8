//! `jam export`: frames written in the formats other codes read: extended XYZ (OVITO, ASE),
//! LAMMPS data (`read_data`) and dump files, legacy VTK (ParaView).
//!
//! One file per format: [`xyz`], [`lammps_data`], [`lammps_dump`], [`vtk`]. Every file is
//! written atomically. A format that holds one state (LAMMPS data, each VTK file) refuses
//! several frames or writes one file per frame (VTK).
//!
//! Owns: the export formats. May not touch: how the frames' values were computed.

pub mod lammps_data;
pub mod lammps_dump;
pub mod vtk;
pub mod xyz;

use super::atomic::write_atomic;
use super::frame::Frame;
use super::OutputError;
use std::path::{Path, PathBuf};

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Extended XYZ, every frame in one file.
    Xyz,
    /// LAMMPS data file (`atom_style sphere`, `units si`), one frame.
    LammpsData,
    /// LAMMPS dump (text), every frame in one file.
    LammpsDump,
    /// Legacy VTK, per frame a particle file and a contact-network file.
    Vtk,
}

impl Format {
    /// Every format's name on the command line.
    pub const NAMES: [&'static str; 4] = ["xyz", "lammps-data", "lammps-dump", "vtk"];

    /// The usual file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Xyz => "xyz",
            Format::LammpsData => "data",
            Format::LammpsDump => "dump",
            Format::Vtk => "vtk",
        }
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Format, String> {
        match s {
            "xyz" => Ok(Format::Xyz),
            "lammps-data" => Ok(Format::LammpsData),
            "lammps-dump" => Ok(Format::LammpsDump),
            "vtk" => Ok(Format::Vtk),
            other => Err(format!(
                "unknown export format `{other}`; formats: {}",
                Format::NAMES.join(", ")
            )),
        }
    }
}

/// The centres of a frame, or an error saying which fields to dump.
pub(crate) fn centres(fr: &Frame) -> Result<&[crate::math::Vector], OutputError> {
    fr.centres().ok_or_else(|| {
        OutputError::new(format!(
            "dump {} has no positions; add `position` or `wrapped` to the `dump` fields, or \
             export the final state (`--record last`)",
            fr.record
        ))
    })
}

/// Writes `frames` as `format` at `out`; returns the files written. VTK writes `out` and
/// `<stem>.contacts.vtk` beside it for one frame, `<stem>.<record>.vtk` and
/// `<stem>.<record>.contacts.vtk` for several.
pub fn write_export(
    frames: &[Frame],
    format: Format,
    out: &Path,
) -> Result<Vec<PathBuf>, OutputError> {
    if frames.is_empty() {
        return Err(OutputError::new("no frame to export"));
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| OutputError::at(dir, e))?;
    }
    match format {
        Format::Xyz => {
            let mut s = String::new();
            for fr in frames {
                s.push_str(&xyz::format_frame(fr)?);
            }
            Ok(vec![write_atomic(out, s.as_bytes())?])
        }
        Format::LammpsDump => {
            let mut s = String::new();
            for fr in frames {
                s.push_str(&lammps_dump::format_frame(fr)?);
            }
            Ok(vec![write_atomic(out, s.as_bytes())?])
        }
        Format::LammpsData => {
            if frames.len() > 1 {
                return Err(OutputError::new(format!(
                    "a LAMMPS data file holds one state, {} frames were asked for; export one \
                     with `--record N` or `--record last`, or use `--format lammps-dump`",
                    frames.len()
                )));
            }
            let text = lammps_data::format_frame(&frames[0])?;
            Ok(vec![write_atomic(out, text.as_bytes())?])
        }
        Format::Vtk => {
            let mut written = Vec::new();
            for fr in frames {
                let (points, lines) = vtk_paths(out, (frames.len() > 1).then_some(fr.record));
                written.push(write_atomic(
                    &points,
                    vtk::format_particles(fr)?.as_bytes(),
                )?);
                if let Some(text) = vtk::format_contacts(fr)? {
                    written.push(write_atomic(&lines, text.as_bytes())?);
                }
            }
            Ok(written)
        }
    }
}

/// The particle and contact file names of a VTK export at `out`, numbered by `record`.
fn vtk_paths(out: &Path, record: Option<u32>) -> (PathBuf, PathBuf) {
    let stem = out
        .file_stem()
        .map_or("export".into(), |s| s.to_string_lossy().into_owned());
    let dir = out.parent().unwrap_or(Path::new(""));
    let base = match record {
        Some(r) => format!("{stem}.{r}"),
        None => stem,
    };
    (
        dir.join(format!("{base}.vtk")),
        dir.join(format!("{base}.contacts.vtk")),
    )
}

#[cfg(test)]
mod tests;
