//! Extended XYZ output for OVITO: one frame, with the cell, positions, radii and velocities.
//!
//! Format (OVITO manual, "XYZ file reader", extended XYZ): line 1 is the particle count, line 2
//! `Lattice="ax ay az bx by bz cx cy cz" Origin="0 0 0" Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3 pbc="T T T"`
//! (the three cell vectors, i.e. the columns of H, one after the other), then one line per
//! particle: `S x y z r vx vy vz` (m, m/s; zero velocities for a packing at rest).
//!
//! Owns: the XYZ format. May not touch: anything else.

use super::error::SampleError;
use super::Packing;
use std::fmt::Write as _;
use std::path::Path;

/// The extended-XYZ text of a packing (see the module docs).
pub fn format_xyz(packing: &Packing) -> String {
    let n = packing.positions.len();
    let h = &packing.cell;
    let mut s = String::with_capacity(96 * n + 256);
    let _ = writeln!(s, "{n}");
    let lattice: Vec<String> = (0..3)
        .flat_map(|c| (0..3).map(move |r| (r, c)))
        .map(|(r, c)| format!("{}", h[(r, c)]))
        .collect();
    let _ = writeln!(
        s,
        "Lattice=\"{}\" Origin=\"0 0 0\" Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3 pbc=\"T T T\"",
        lattice.join(" ")
    );
    for k in 0..n {
        let x = &packing.positions[k];
        let v = packing
            .velocities
            .as_ref()
            .and_then(|v| v.get(k).copied())
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "S {} {} {} {} {} {} {}",
            x[0], x[1], x[2], packing.radii[k], v[0], v[1], v[2]
        );
    }
    s
}

/// Write a packing as an extended XYZ file for OVITO.
pub fn write_xyz(packing: &Packing, path: &Path) -> Result<(), SampleError> {
    std::fs::write(path, format_xyz(packing))
        .map_err(|e| SampleError::io(&path.display().to_string(), &e))
}
