//! LAMMPS text dumps (`dump custom`, as OVITO and ASE read them): per frame `ITEM: TIMESTEP`,
//! `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS` (`pp pp pp`; `xy xz yz pp pp pp` with the
//! bounding box and tilts of a triclinic cell, LAMMPS manual "Howto triclinic") and
//! `ITEM: ATOMS id type x y z …`. Columns, as present: `x y z` (the wrapped centres, or the
//! unwrapped ones when only those were dumped), `xu yu zu` (unwrapped, when both were),
//! `radius`, `mass`, `vx vy vz`, `omegax omegay omegaz`, `fx fy fz`, `contacts`, `rattler`
//! (0/1). Ids are from 1, type 1. SI units (LAMMPS `units si`).
//!
//! Owns: that format. May not touch: anything else.

use super::super::frame::Frame;
use super::super::OutputError;
use super::centres;
use crate::math::{Matrix, Vector};
use std::fmt::Write as _;

/// The `ITEM: BOX BOUNDS` block of a cell in LAMMPS's restricted triclinic form (H upper
/// triangular, positive diagonal).
pub fn box_bounds(h: &Matrix) -> Result<String, OutputError> {
    if h[(1, 0)] != 0.0 || h[(2, 0)] != 0.0 || h[(2, 1)] != 0.0 {
        return Err(OutputError::new(
            "LAMMPS needs the cell matrix H upper triangular (a along x, b in the xy plane)",
        ));
    }
    let (lx, ly, lz) = (h[(0, 0)], h[(1, 1)], h[(2, 2)]);
    let (xy, xz, yz) = (h[(0, 1)], h[(0, 2)], h[(1, 2)]);
    if xy == 0.0 && xz == 0.0 && yz == 0.0 {
        return Ok(format!(
            "ITEM: BOX BOUNDS pp pp pp\n0 {lx:e}\n0 {ly:e}\n0 {lz:e}\n"
        ));
    }
    let lo = |v: [f64; 4]| v.into_iter().fold(0.0f64, f64::min);
    let hi = |v: [f64; 4]| v.into_iter().fold(0.0f64, f64::max);
    let tilts = [0.0, xy, xz, xy + xz];
    Ok(format!(
        "ITEM: BOX BOUNDS xy xz yz pp pp pp\n{:e} {:e} {xy:e}\n{:e} {:e} {xz:e}\n0 {lz:e} {yz:e}\n",
        lo(tilts),
        lx + hi(tilts),
        lo([0.0, yz, 0.0, 0.0]),
        ly + hi([0.0, yz, 0.0, 0.0]),
    ))
}

/// The text of one frame.
pub fn format_frame(fr: &Frame) -> Result<String, OutputError> {
    let pos = centres(fr)?;
    let unwrapped = fr.wrapped.as_ref().and(fr.position.as_ref());
    let vectors: [(&str, Option<&Vec<Vector>>); 4] = [
        ("xu yu zu", unwrapped),
        ("vx vy vz", fr.velocity.as_ref()),
        ("omegax omegay omegaz", fr.spin.as_ref()),
        ("fx fy fz", fr.force.as_ref()),
    ];
    let mut s = String::with_capacity(200 * fr.n + 512);
    let _ = write!(
        s,
        "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\n{}ITEM: ATOMS id type x y z",
        fr.step,
        fr.n,
        box_bounds(&fr.cell)?
    );
    let (radius, mass) = (fr.radius.as_ref(), fr.mass.as_ref());
    let mut header = |present: bool, name: &str| {
        if present {
            s.push(' ');
            s.push_str(name);
        }
    };
    header(radius.is_some(), "radius");
    header(mass.is_some(), "mass");
    for (name, v) in &vectors {
        header(v.is_some(), name);
    }
    header(fr.contacts.is_some(), "contacts");
    header(fr.rattler.is_some(), "rattler");
    s.push('\n');
    for k in 0..fr.n {
        let x = pos[k];
        let _ = write!(s, "{} 1 {:e} {:e} {:e}", k + 1, x[0], x[1], x[2]);
        for v in [radius, mass].into_iter().flatten() {
            let _ = write!(s, " {:e}", v[k]);
        }
        for v in vectors.iter().filter_map(|v| v.1) {
            let _ = write!(s, " {:e} {:e} {:e}", v[k][0], v[k][1], v[k][2]);
        }
        if let Some(z) = &fr.contacts {
            let _ = write!(s, " {}", z[k]);
        }
        if let Some(r) = &fr.rattler {
            let _ = write!(s, " {}", u8::from(r[k]));
        }
        s.push('\n');
    }
    Ok(s)
}
