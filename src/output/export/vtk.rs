//! Legacy VTK files (ASCII, version 4.2, `UNSTRUCTURED_GRID`) for ParaView: the particles as
//! vertex cells at their centres with point data `radius`, `mass`, `velocity`, `spin`,
//! `force`, `contacts`, `rattler` (0/1), as present; the contact network as line cells, one per
//! contact from the centre of i to that of j's periodic image (so a chain across the boundary
//! stays straight), with cell data `force` (|f| = sqrt(f_n² + |f_t|²), N), `fn`, `ft` (N) and
//! `sliding` (0/1). The title line names the record, step and the cell matrix H by rows.
//!
//! Written by hand rather than with `vtkio`: the legacy format is a few lines of text, and the
//! crate's stable release (0.6.3) builds on `nom` 3.2.1, which rustc flags as code a future
//! Rust will reject, while 0.7 is only a release candidate.
//!
//! Owns: that format. May not touch: anything else.

use super::super::frame::Frame;
use super::super::OutputError;
use super::centres;
use crate::math::Vector;
use std::fmt::Write as _;

fn header(s: &mut String, what: &str, fr: &Frame) {
    let h = &fr.cell;
    let rows: Vec<String> = (0..9).map(|k| format!("{:e}", h[(k / 3, k % 3)])).collect();
    let _ = write!(
        s,
        "# vtk DataFile Version 4.2\njam {what}, record {} step {}, H = {}\nASCII\nDATASET UNSTRUCTURED_GRID\n",
        fr.record,
        fr.step,
        rows.join(" ")
    );
}

fn points(s: &mut String, p: impl ExactSizeIterator<Item = Vector>) {
    let _ = writeln!(s, "POINTS {} double", p.len());
    for x in p {
        let _ = writeln!(s, "{:e} {:e} {:e}", x[0], x[1], x[2]);
    }
}

fn scalars(s: &mut String, name: &str, kind: &str, v: impl Iterator<Item = String>) {
    let _ = writeln!(s, "SCALARS {name} {kind} 1\nLOOKUP_TABLE default");
    for x in v {
        s.push_str(&x);
        s.push('\n');
    }
}

fn vectors(s: &mut String, name: &str, v: &[Vector]) {
    let _ = writeln!(s, "VECTORS {name} double");
    for x in v {
        let _ = writeln!(s, "{:e} {:e} {:e}", x[0], x[1], x[2]);
    }
}

/// The particle file of one frame.
pub fn format_particles(fr: &Frame) -> Result<String, OutputError> {
    let pos = centres(fr)?;
    let n = fr.n;
    let mut s = String::with_capacity(160 * n + 512);
    header(&mut s, "particles", fr);
    points(&mut s, pos.iter().copied());
    let _ = writeln!(s, "CELLS {n} {}", 2 * n);
    for k in 0..n {
        let _ = writeln!(s, "1 {k}");
    }
    let _ = writeln!(s, "CELL_TYPES {n}");
    s.push_str(&"1\n".repeat(n));
    let _ = writeln!(s, "POINT_DATA {n}");
    for (name, v) in [("radius", &fr.radius), ("mass", &fr.mass)] {
        if let Some(v) = v {
            scalars(&mut s, name, "double", v.iter().map(|x| format!("{x:e}")));
        }
    }
    for (name, v) in [
        ("velocity", &fr.velocity),
        ("spin", &fr.spin),
        ("force", &fr.force),
    ] {
        if let Some(v) = v {
            vectors(&mut s, name, v);
        }
    }
    if let Some(z) = &fr.contacts {
        scalars(&mut s, "contacts", "int", z.iter().map(|x| x.to_string()));
    }
    if let Some(r) = &fr.rattler {
        scalars(
            &mut s,
            "rattler",
            "int",
            r.iter().map(|&x| u8::from(x).to_string()),
        );
    }
    Ok(s)
}

/// The contact-network file of one frame; `None` when the frame has no network.
pub fn format_contacts(fr: &Frame) -> Result<Option<String>, OutputError> {
    let Some(net) = &fr.network else {
        return Ok(None);
    };
    let pos = centres(fr)?;
    let m = net.len();
    let mut s = String::with_capacity(200 * m + 512);
    header(&mut s, "contacts", fr);
    let ends = net
        .iter()
        .flat_map(|c| [pos[c.i as usize], pos[c.i as usize] + c.branch]);
    points(&mut s, ends.collect::<Vec<_>>().into_iter());
    let _ = writeln!(s, "CELLS {m} {}", 3 * m);
    for k in 0..m {
        let _ = writeln!(s, "2 {} {}", 2 * k, 2 * k + 1);
    }
    let _ = writeln!(s, "CELL_TYPES {m}");
    s.push_str(&"3\n".repeat(m));
    let _ = writeln!(s, "CELL_DATA {m}");
    let total = net
        .iter()
        .map(|c| (c.fn_n * c.fn_n + c.ft_n.norm_squared()).sqrt());
    scalars(&mut s, "force", "double", total.map(|x| format!("{x:e}")));
    scalars(
        &mut s,
        "fn",
        "double",
        net.iter().map(|c| format!("{:e}", c.fn_n)),
    );
    scalars(
        &mut s,
        "ft",
        "double",
        net.iter().map(|c| format!("{:e}", c.ft_n.norm())),
    );
    scalars(
        &mut s,
        "sliding",
        "int",
        net.iter().map(|c| u8::from(c.sliding).to_string()),
    );
    Ok(Some(s))
}
