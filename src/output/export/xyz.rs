//! Extended XYZ (OVITO's and ASE's reader): per frame the particle count, a comment line with
//! `Lattice="ax ay az bx by bz cx cy cz"` (the columns of H), `Origin="0 0 0"`, `pbc="T T T"`,
//! `Properties=species:S:1:pos:R:3:…` listing the columns present, `Time` (s) and `Step`; then
//! one line per particle, species `S`. Columns, as present: `pos` (the wrapped centres, or the
//! unwrapped ones when only those were dumped, m), `unwrapped` (m, when both were),
//! `radius` (m), `mass` (kg), `velo` (m/s), `omega` (rad/s), `force` (N), `contacts`
//! (integer), `rattler` (logical T/F). Numbers are Rust's shortest round-trip exponent form.
//!
//! Owns: that format. May not touch: anything else.

use super::super::frame::Frame;
use super::super::OutputError;
use super::centres;
use crate::math::Vector;
use std::fmt::Write as _;

/// The text of one frame.
pub fn format_frame(fr: &Frame) -> Result<String, OutputError> {
    let pos = centres(fr)?;
    let h = &fr.cell;
    let lattice: Vec<String> = (0..3)
        .flat_map(|c| (0..3).map(move |r| format!("{:e}", h[(r, c)])))
        .collect();
    let unwrapped = fr.wrapped.as_ref().and(fr.position.as_ref());
    let vectors: [(&str, Option<&Vec<Vector>>); 4] = [
        ("unwrapped", unwrapped),
        ("velo", fr.velocity.as_ref()),
        ("omega", fr.spin.as_ref()),
        ("force", fr.force.as_ref()),
    ];
    let mut props = String::from("species:S:1:pos:R:3");
    if fr.radius.is_some() {
        props.push_str(":radius:R:1");
    }
    if fr.mass.is_some() {
        props.push_str(":mass:R:1");
    }
    for (name, v) in &vectors {
        if v.is_some() {
            let _ = write!(props, ":{name}:R:3");
        }
    }
    if fr.contacts.is_some() {
        props.push_str(":contacts:I:1");
    }
    if fr.rattler.is_some() {
        props.push_str(":rattler:L:1");
    }
    let mut s = String::with_capacity(200 * fr.n + 512);
    let _ = writeln!(s, "{}", fr.n);
    let _ = writeln!(
        s,
        "Lattice=\"{}\" Origin=\"0 0 0\" Properties={props} pbc=\"T T T\" Time={:e} Step={}",
        lattice.join(" "),
        fr.time_s,
        fr.step
    );
    for k in 0..fr.n {
        let x = pos[k];
        let _ = write!(s, "S {:e} {:e} {:e}", x[0], x[1], x[2]);
        if let Some(r) = &fr.radius {
            let _ = write!(s, " {:e}", r[k]);
        }
        if let Some(m) = &fr.mass {
            let _ = write!(s, " {:e}", m[k]);
        }
        for (_, v) in &vectors {
            if let Some(v) = v {
                let _ = write!(s, " {:e} {:e} {:e}", v[k][0], v[k][1], v[k][2]);
            }
        }
        if let Some(z) = &fr.contacts {
            let _ = write!(s, " {}", z[k]);
        }
        if let Some(r) = &fr.rattler {
            s.push_str(if r[k] { " T" } else { " F" });
        }
        s.push('\n');
    }
    Ok(s)
}
