//! LAMMPS data files of `atom_style sphere` (units si): read one as a [`Packing`], write a
//! packing as one that LAMMPS `read_data` accepts and that this reader reads back bit for bit.
//!
//! Owns: the LAMMPS data format. May not touch: anything else.

use super::error::SampleError;
use super::overlap::deepest_overlap;
use super::Packing;
use crate::engine::stability::RUNAWAY_OVERLAP_RATIO;
use crate::math::{Matrix, Vector};
use std::fmt::Write as _;
use std::path::Path;

/// Read a LAMMPS data file of `atom_style sphere` (units si) as a [`Packing`].
pub fn read_lammps_data(path: &Path) -> Result<Packing, SampleError> {
    let name = path.display().to_string();
    let text = crate::lang::input_file::read_text(
        path,
        crate::lang::input_file::MAX_DATA_BYTES,
        "a LAMMPS data file",
    )
    .map_err(|message| SampleError::Io {
        path: name.clone(),
        message,
    })?;
    parse_lammps_data(&text, &name)
}

/// Parse the text of a LAMMPS data file (see [`read_lammps_data`]); `source` names it in
/// errors.
///
/// Mapping (LAMMPS manual, "Howto triclinic" and `read_data`):
/// - The box `xlo xhi / ylo yhi / zlo zhi` and the optional tilt line `xy xz yz` give the cell
///   vectors `a = (xhi−xlo, 0, 0)`, `b = (xy, yhi−ylo, 0)`, `c = (xz, yz, zhi−zlo)`, the columns
///   of `H = [[lx, xy, xz], [0, ly, yz], [0, 0, lz]]`. Positions are taken relative to the box
///   origin `(xlo, ylo, zlo)` and wrapped into the cell; image flags are accepted and
///   dropped (a [`Packing`] holds wrapped positions only).
/// - `Atoms # sphere` lines are `id type diameter density x y z [ix iy iz]`; the radius is
///   `diameter / 2`, the density is kept per particle, the type is dropped. Particles are
///   ordered by atom id. A diameter ≤ 0 (a LAMMPS point particle) is an error.
/// - `Velocities` lines are `id vx vy vz wx wy wz`; the translational velocities are kept,
///   the angular velocities are dropped ([`Packing`] has no spins: the sample starts without
///   rotation).
/// - The first line is a title (skipped, as LAMMPS does), `#` starts a comment, blank lines
///   are ignored, sections may come in any order, and sections other than `Atoms` and
///   `Velocities` (`Masses`, `Pair Coeffs`, ...) are skipped.
/// - Units must be SI (m, kg/m³, m/s). A title line of `write_data` (`... units = lj ...`)
///   that names other units is an error; a file without that note is taken to be SI, so say
///   `units si` in LAMMPS before `write_data`.
///
/// Writing uses Rust's shortest round-trip formatting of f64 (`{}`), the origin at 0, type 1
/// for every atom, zero image flags and zero angular velocities.
pub fn parse_lammps_data(text: &str, source: &str) -> Result<Packing, SampleError> {
    let err = |line: usize, m: String| SampleError::parse(source, line, m);
    let mut n_atoms: Option<(usize, usize)> = None; // (count, line)
    let mut bounds: [Option<(f64, f64)>; 3] = [None; 3];
    let mut tilt = (0.0, 0.0, 0.0);
    let mut section: Option<String> = None;
    let mut section_line = 0;
    // (id, line, diameter, density, position)
    let mut atoms: Vec<(u64, usize, f64, f64, Vector)> = Vec::new();
    let mut velocities: Vec<(u64, usize, Vector)> = Vec::new();
    let mut seen_sections: Vec<String> = Vec::new();

    // `write_data` titles say `units = si`; refuse a file that says otherwise.
    if let Some(title) = text.lines().next() {
        if let Some(p) = title.find("units = ") {
            let units = title[p + 8..].split_whitespace().next().unwrap_or("");
            let units = units.trim_end_matches(',');
            if units != "si" {
                return Err(err(
                    1,
                    format!("the file was written with `units {units}`, expected `units si` (m, kg/m^3, m/s): write it again after `units si` or convert it"),
                ));
            }
        }
    }

    for (k, raw) in text.lines().enumerate().skip(1) {
        let line_no = k + 1;
        let (body, comment) = match raw.find('#') {
            Some(p) => (&raw[..p], raw[p + 1..].trim()),
            None => (raw, ""),
        };
        let body = body.trim();
        if body.is_empty() {
            continue;
        }
        let tokens: Vec<&str> = body.split_whitespace().collect();
        let starts_with_number = tokens[0].parse::<f64>().is_ok();
        if !starts_with_number {
            // A section keyword.
            let name = tokens.join(" ");
            if seen_sections.contains(&name) {
                return Err(err(line_no, format!("section `{name}` appears twice")));
            }
            if name == "Atoms" && !comment.is_empty() && comment != "sphere" {
                return Err(err(
                    line_no,
                    format!(
                        "the Atoms section is of atom_style `{comment}`, expected `sphere` (id type diameter density x y z)"
                    ),
                ));
            }
            seen_sections.push(name.clone());
            section = Some(name);
            section_line = line_no;
            continue;
        }
        let num = |t: &str, what: &str| -> Result<f64, SampleError> {
            t.parse::<f64>().map_err(|_| {
                err(
                    line_no,
                    format!("expected a number for {what}, found `{t}`"),
                )
            })
        };
        let int = |t: &str, what: &str| -> Result<i64, SampleError> {
            t.parse::<i64>().map_err(|_| {
                err(
                    line_no,
                    format!("expected an integer for {what}, found `{t}`"),
                )
            })
        };
        match section.as_deref() {
            None => {
                // Header: numbers followed by a keyword.
                let n_num = tokens
                    .iter()
                    .take_while(|t| t.parse::<f64>().is_ok())
                    .count();
                let keyword = tokens[n_num..].join(" ");
                match keyword.as_str() {
                    "atoms" => {
                        let n = int(tokens[0], "the number of atoms")?;
                        if n < 0 {
                            return Err(err(line_no, format!("negative atom count {n}")));
                        }
                        n_atoms = Some((n as usize, line_no));
                    }
                    "xlo xhi" | "ylo yhi" | "zlo zhi" => {
                        if n_num != 2 {
                            return Err(err(
                                line_no,
                                format!("expected two numbers before `{keyword}`, found {n_num}"),
                            ));
                        }
                        let lo = num(tokens[0], "the lower bound")?;
                        let hi = num(tokens[1], "the upper bound")?;
                        if !(hi - lo > 0.0 && lo.is_finite() && hi.is_finite()) {
                            return Err(err(
                                line_no,
                                format!("expected lo < hi in `{keyword}`, found {lo} {hi}"),
                            ));
                        }
                        let axis = match keyword.as_bytes()[0] {
                            b'x' => 0,
                            b'y' => 1,
                            _ => 2,
                        };
                        bounds[axis] = Some((lo, hi));
                    }
                    "xy xz yz" => {
                        if n_num != 3 {
                            return Err(err(
                                line_no,
                                format!(
                                    "expected three tilt factors before `xy xz yz`, found {n_num}"
                                ),
                            ));
                        }
                        tilt = (
                            num(tokens[0], "xy")?,
                            num(tokens[1], "xz")?,
                            num(tokens[2], "yz")?,
                        );
                    }
                    "" => {
                        return Err(err(
                            line_no,
                            "expected a header keyword after the numbers (e.g. `atoms`, `xlo xhi`)"
                                .into(),
                        ))
                    }
                    _ => {} // atom types, bonds, ellipsoids, ...: irrelevant to spheres
                }
            }
            Some("Atoms") => {
                if tokens.len() != 7 && tokens.len() != 10 {
                    return Err(err(
                        line_no,
                        format!(
                            "expected `id type diameter density x y z [ix iy iz]` (7 or 10 columns), found {} columns",
                            tokens.len()
                        ),
                    ));
                }
                let id = int(tokens[0], "the atom id")?;
                int(tokens[1], "the atom type")?;
                let d = num(tokens[2], "the diameter")?;
                let rho = num(tokens[3], "the density")?;
                if !(d.is_finite() && d > 0.0) {
                    return Err(err(
                        line_no,
                        format!("expected a positive diameter, found {d} (a LAMMPS point particle is not a sphere)"),
                    ));
                }
                if !(rho.is_finite() && rho > 0.0) {
                    return Err(err(
                        line_no,
                        format!("expected a positive density, found {rho}"),
                    ));
                }
                let x = Vector::new(
                    num(tokens[4], "x")?,
                    num(tokens[5], "y")?,
                    num(tokens[6], "z")?,
                );
                if tokens.len() == 10 {
                    for t in &tokens[7..] {
                        int(t, "an image flag")?;
                    }
                }
                if id < 1 {
                    return Err(err(line_no, format!("expected an atom id ≥ 1, found {id}")));
                }
                atoms.push((id as u64, line_no, d, rho, x));
            }
            Some("Velocities") => {
                if tokens.len() != 7 {
                    return Err(err(
                        line_no,
                        format!(
                            "expected `id vx vy vz wx wy wz` (7 columns for atom_style sphere), found {} columns",
                            tokens.len()
                        ),
                    ));
                }
                let id = int(tokens[0], "the atom id")?;
                let v = Vector::new(
                    num(tokens[1], "vx")?,
                    num(tokens[2], "vy")?,
                    num(tokens[3], "vz")?,
                );
                for t in &tokens[4..] {
                    num(t, "an angular velocity")?;
                }
                velocities.push((id.max(0) as u64, line_no, v));
            }
            Some(_) => {} // Masses, Pair Coeffs, ...: skipped
        }
    }

    let last_line = text.lines().count().max(1);
    let (n, n_line) =
        n_atoms.ok_or_else(|| err(1, "expected a header line `N atoms`, found none".into()))?;
    let names = ["xlo xhi", "ylo yhi", "zlo zhi"];
    let mut lo = Vector::zeros();
    let mut len = Vector::zeros();
    for k in 0..3 {
        let (l, h) = bounds[k].ok_or_else(|| {
            err(
                1,
                format!("expected a header line `lo hi {}`, found none", names[k]),
            )
        })?;
        lo[k] = l;
        len[k] = h - l;
    }
    if !seen_sections.iter().any(|s| s == "Atoms") {
        return Err(err(
            last_line,
            "expected an `Atoms # sphere` section, found none".into(),
        ));
    }
    if atoms.len() != n {
        return Err(err(
            section_line.max(n_line),
            format!(
                "the header says {n} atoms (line {n_line}), the Atoms section has {}",
                atoms.len()
            ),
        ));
    }
    atoms.sort_by_key(|a| a.0);
    for w in atoms.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(err(
                w[1].1,
                format!(
                    "atom id {} appears twice (first at line {})",
                    w[1].0, w[0].1
                ),
            ));
        }
    }
    let cell = Matrix::new(
        len[0], tilt.0, tilt.1, 0.0, len[1], tilt.2, 0.0, 0.0, len[2],
    );
    let h_inv = cell
        .try_inverse()
        .ok_or_else(|| err(n_line, "the box has zero volume".into()))?;
    let positions = atoms
        .iter()
        .map(|a| wrap_into_cell(&cell, &h_inv, a.4 - lo))
        .collect();
    let vel = if velocities.is_empty() {
        None
    } else {
        if velocities.len() != n {
            return Err(err(
                velocities[velocities.len() - 1].1,
                format!(
                    "the Velocities section has {} lines for {n} atoms",
                    velocities.len()
                ),
            ));
        }
        velocities.sort_by_key(|v| v.0);
        let mut out = Vec::with_capacity(n);
        for (a, v) in atoms.iter().zip(&velocities) {
            if a.0 != v.0 {
                return Err(err(
                    v.1,
                    format!("expected a velocity for every atom id; atom {} has none (or an id appears twice)", a.0),
                ));
            }
            out.push(v.2);
        }
        Some(out)
    };
    let packing = Packing {
        cell,
        positions,
        radii: atoms.iter().map(|a| 0.5 * a.2).collect(),
        density_kg_per_m3: atoms.iter().map(|a| a.3).collect(),
        velocities: vel,
    };
    check_no_deep_overlap(&packing, &atoms, source)?;
    Ok(packing)
}

/// Refuses a file with two atoms closer than the engine's runaway bound allows
/// ([`RUNAWAY_OVERLAP_RATIO`] of the smaller radius) or coincident: an error of the input,
/// named by the two atom ids, before any step could report it as an instability.
fn check_no_deep_overlap(
    packing: &Packing,
    atoms: &[(u64, usize, f64, f64, Vector)],
    source: &str,
) -> Result<(), SampleError> {
    let Some((i, j, ratio)) = deepest_overlap(packing) else {
        return Ok(());
    };
    if ratio <= RUNAWAY_OVERLAP_RATIO {
        return Ok(());
    }
    let (a, b) = (&atoms[i], &atoms[j]);
    let (ri, rj) = (packing.radii[i], packing.radii[j]);
    // δ = r_i + r_j − |l|: the centres coincide where δ / min(r) reaches (r_i + r_j) / min(r).
    let coincident = ratio >= (ri + rj) / ri.min(rj) * (1.0 - 1e-9);
    let how = if coincident {
        "have the same centre".to_string()
    } else {
        format!("overlap by {:.1} % of the smaller radius", 100.0 * ratio)
    };
    Err(SampleError::parse(
        source,
        a.1.max(b.1),
        format!(
            "atoms {} (line {}) and {} (line {}) {how}, beyond the {} % any contact law \
             models; move them apart or remove one (the file is not a packing the engine \
             can start from)",
            a.0,
            a.1,
            b.0,
            b.1,
            100.0 * RUNAWAY_OVERLAP_RATIO
        ),
    ))
}

/// Wrap `x` (relative to the cell origin) into the cell by whole cell vectors. A point already
/// inside (fractional coordinates within [0, 1] up to 1e-12) is returned unchanged, bit for bit.
fn wrap_into_cell(cell: &Matrix, h_inv: &Matrix, x: Vector) -> Vector {
    let s = h_inv * x;
    if s.iter().all(|&c| (-1e-12..=1.0 + 1e-12).contains(&c)) {
        return x;
    }
    let shift = s.map(|c| c.floor());
    let y = x - cell * shift;
    let s2 = h_inv * y;
    // Round-off can leave a coordinate just at 1: fold it back once.
    let fix = s2.map(|c| if c >= 1.0 { 1.0 } else { 0.0 });
    y - cell * fix
}

/// Format a packing as a LAMMPS data file (`atom_style sphere`, `units si`). The cell must be
/// upper triangular with a positive diagonal (LAMMPS's restricted triclinic form); other cells
/// are an error rather than a silent rotation.
pub fn format_lammps_data(packing: &Packing) -> Result<String, SampleError> {
    let h = &packing.cell;
    if h[(1, 0)] != 0.0 || h[(2, 0)] != 0.0 || h[(2, 1)] != 0.0 {
        return Err(SampleError::Unrepresentable(format!(
            "LAMMPS needs the first cell vector along x and the second in the xy plane (H upper triangular); this cell has H[1,0] = {}, H[2,0] = {}, H[2,1] = {}",
            h[(1, 0)], h[(2, 0)], h[(2, 1)]
        )));
    }
    if !(h[(0, 0)] > 0.0 && h[(1, 1)] > 0.0 && h[(2, 2)] > 0.0) {
        return Err(SampleError::Unrepresentable(
            "LAMMPS needs a positive diagonal of H (a right-handed box)".into(),
        ));
    }
    let n = packing.radii.len();
    if packing.positions.len() != n || packing.density_kg_per_m3.len() != n {
        return Err(SampleError::Unrepresentable(format!(
            "inconsistent packing: {} positions, {n} radii, {} densities",
            packing.positions.len(),
            packing.density_kg_per_m3.len()
        )));
    }
    let mut s = String::with_capacity(96 * n + 512);
    let _ = writeln!(
        s,
        "LAMMPS data file written by jam (atom_style sphere, units si)\n"
    );
    let _ = writeln!(s, "{n} atoms");
    let _ = writeln!(s, "1 atom types\n");
    let _ = writeln!(s, "0 {} xlo xhi", h[(0, 0)]);
    let _ = writeln!(s, "0 {} ylo yhi", h[(1, 1)]);
    let _ = writeln!(s, "0 {} zlo zhi", h[(2, 2)]);
    let (xy, xz, yz) = (h[(0, 1)], h[(0, 2)], h[(1, 2)]);
    if xy != 0.0 || xz != 0.0 || yz != 0.0 {
        let _ = writeln!(s, "{xy} {xz} {yz} xy xz yz");
    }
    let _ = writeln!(s, "\nAtoms # sphere\n");
    for k in 0..n {
        let x = &packing.positions[k];
        let _ = writeln!(
            s,
            "{} 1 {} {} {} {} {} 0 0 0",
            k + 1,
            2.0 * packing.radii[k],
            packing.density_kg_per_m3[k],
            x[0],
            x[1],
            x[2]
        );
    }
    if let Some(v) = &packing.velocities {
        if v.len() != n {
            return Err(SampleError::Unrepresentable(format!(
                "inconsistent packing: {} velocities for {n} particles",
                v.len()
            )));
        }
        let _ = writeln!(s, "\nVelocities\n");
        for (k, vk) in v.iter().enumerate() {
            let _ = writeln!(s, "{} {} {} {} 0 0 0", k + 1, vk[0], vk[1], vk[2]);
        }
    }
    Ok(s)
}

/// Write a packing as a LAMMPS data file (see [`format_lammps_data`]).
pub fn write_lammps_data(packing: &Packing, path: &Path) -> Result<(), SampleError> {
    let text = format_lammps_data(packing)?;
    std::fs::write(path, text).map_err(|e| SampleError::io(&path.display().to_string(), &e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_pieces_are_errors_with_lines() {
        let no_atoms = "title\n\n2 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n";
        let e = parse_lammps_data(no_atoms, "a.data").unwrap_err();
        assert!(e.to_string().contains("Atoms"), "{e}");
        let wrong_style = "title\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\nAtoms # atomic\n\n1 1 0.5 0.5 0.5\n";
        let e = parse_lammps_data(wrong_style, "b.data").unwrap_err();
        assert!(matches!(e, SampleError::Parse { line: 6, .. }), "{e}");
        let short = "title\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\nAtoms\n\n1 1 0.1 1000 0.5 0.5\n";
        let e = parse_lammps_data(short, "c.data").unwrap_err();
        assert_eq!(
            e.to_string(),
            "c.data:8: expected `id type diameter density x y z [ix iy iz]` (7 or 10 columns), found 6 columns"
        );
    }

    /// A data file of three 1 mm spheres in a 10 mm cube; the third at `third_x` (mm).
    fn three(third_x: &str) -> String {
        format!(
            "title\n3 atoms\n0 0.01 xlo xhi\n0 0.01 ylo yhi\n0 0.01 zlo zhi\n\nAtoms # sphere\n\n\
             1 1 0.001 2650 0.002 0.005 0.005\n\
             7 1 0.001 2650 0.005 0.005 0.005\n\
             9 1 0.001 2650 {third_x} 0.005 0.005\n"
        )
    }

    #[test]
    fn coincident_or_deeply_overlapping_atoms_are_input_errors_naming_both() {
        // Atom 9 on atom 7's centre.
        let e = parse_lammps_data(&three("0.005"), "d.data").unwrap_err();
        assert!(matches!(e, SampleError::Parse { line: 11, .. }), "{e}");
        let m = e.to_string();
        assert!(
            m.contains("atoms 7 (line 10) and 9 (line 11) have the same centre"),
            "{m}"
        );
        // Centres 0.5 mm apart: δ = 0.5 mm = 100 % of r (a half-diameter overlap).
        let m = parse_lammps_data(&three("0.0055"), "d.data")
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("atoms 7 (line 10) and 9 (line 11) overlap by 100.0 %"),
            "{m}"
        );
        // 0.9 mm apart: δ = 20 % of r, a dense but possible state: read.
        assert!(parse_lammps_data(&three("0.0059"), "d.data").is_ok());
    }
}
