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
    let text = crate::input_file::read_text(
        path,
        crate::input_file::MAX_DATA_BYTES,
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
    let mut data = DataFile::new(source);
    if let Some(title) = text.lines().next() {
        data.check_units(title)?;
    }
    for (k, raw) in text.lines().enumerate().skip(1) {
        data.line(k + 1, raw)?;
    }
    data.into_packing(text.lines().count().max(1))
}

/// One atom of the `Atoms` section: (id, line, diameter, density, position).
type AtomLine = (u64, usize, f64, f64, Vector);

/// What a LAMMPS data file has said so far, line by line.
struct DataFile<'a> {
    source: &'a str,
    /// The `N atoms` header: (count, line).
    n_atoms: Option<(usize, usize)>,
    bounds: [Option<(f64, f64)>; 3],
    tilt: (f64, f64, f64),
    section: Option<String>,
    section_line: usize,
    seen_sections: Vec<String>,
    atoms: Vec<AtomLine>,
    /// (id, line, velocity).
    velocities: Vec<(u64, usize, Vector)>,
}

/// One data line's tokens, with the file and line number for its errors.
struct Tokens<'t> {
    source: &'t str,
    line: usize,
    tokens: Vec<&'t str>,
}

impl Tokens<'_> {
    fn num(&self, k: usize, what: &str) -> Result<f64, SampleError> {
        let t = self.tokens[k];
        t.parse::<f64>().map_err(|_| {
            SampleError::parse(
                self.source,
                self.line,
                format!("expected a number for {what}, found `{t}`"),
            )
        })
    }

    fn int(&self, k: usize, what: &str) -> Result<i64, SampleError> {
        let t = self.tokens[k];
        t.parse::<i64>().map_err(|_| {
            SampleError::parse(
                self.source,
                self.line,
                format!("expected an integer for {what}, found `{t}`"),
            )
        })
    }
}

impl<'a> DataFile<'a> {
    fn new(source: &'a str) -> Self {
        DataFile {
            source,
            n_atoms: None,
            bounds: [None; 3],
            tilt: (0.0, 0.0, 0.0),
            section: None,
            section_line: 0,
            seen_sections: Vec::new(),
            atoms: Vec::new(),
            velocities: Vec::new(),
        }
    }

    fn err(&self, line: usize, m: impl Into<String>) -> SampleError {
        SampleError::parse(self.source, line, m)
    }

    /// `write_data` titles say `units = si`; refuses a file that says otherwise.
    fn check_units(&self, title: &str) -> Result<(), SampleError> {
        let Some(p) = title.find("units = ") else {
            return Ok(());
        };
        let units = title[p + 8..].split_whitespace().next().unwrap_or("");
        let units = units.trim_end_matches(',');
        if units != "si" {
            return Err(self.err(
                1,
                format!("the file was written with `units {units}`, expected `units si` (m, kg/m^3, m/s): write it again after `units si` or convert it"),
            ));
        }
        Ok(())
    }

    /// Reads line `line_no` (after the title): a section keyword or a line of data.
    fn line(&mut self, line_no: usize, raw: &str) -> Result<(), SampleError> {
        let (body, comment) = match raw.find('#') {
            Some(p) => (&raw[..p], raw[p + 1..].trim()),
            None => (raw, ""),
        };
        let body = body.trim();
        if body.is_empty() {
            return Ok(());
        }
        let t = Tokens {
            source: self.source,
            line: line_no,
            tokens: body.split_whitespace().collect(),
        };
        if t.tokens[0].parse::<f64>().is_err() {
            return self.section_keyword(line_no, t.tokens.join(" "), comment);
        }
        match self.section.as_deref() {
            None => self.header(&t),
            Some("Atoms") => self.atom(&t),
            Some("Velocities") => self.velocity(&t),
            Some(_) => Ok(()), // Masses, Pair Coeffs, ...: skipped
        }
    }

    fn section_keyword(
        &mut self,
        line_no: usize,
        name: String,
        comment: &str,
    ) -> Result<(), SampleError> {
        if self.seen_sections.contains(&name) {
            return Err(self.err(line_no, format!("section `{name}` appears twice")));
        }
        if name == "Atoms" && !comment.is_empty() && comment != "sphere" {
            return Err(self.err(
                line_no,
                format!(
                    "the Atoms section is of atom_style `{comment}`, expected `sphere` (id type diameter density x y z)"
                ),
            ));
        }
        self.seen_sections.push(name.clone());
        self.section = Some(name);
        self.section_line = line_no;
        Ok(())
    }

    /// A header line: numbers followed by a keyword.
    fn header(&mut self, t: &Tokens) -> Result<(), SampleError> {
        let tokens = &t.tokens;
        let n_num = tokens
            .iter()
            .take_while(|t| t.parse::<f64>().is_ok())
            .count();
        let keyword = tokens[n_num..].join(" ");
        match keyword.as_str() {
            "atoms" => {
                let n = t.int(0, "the number of atoms")?;
                if n < 0 {
                    return Err(self.err(t.line, format!("negative atom count {n}")));
                }
                self.n_atoms = Some((n as usize, t.line));
            }
            "xlo xhi" | "ylo yhi" | "zlo zhi" => self.bound(t, &keyword, n_num)?,
            "xy xz yz" => {
                if n_num != 3 {
                    return Err(self.err(
                        t.line,
                        format!("expected three tilt factors before `xy xz yz`, found {n_num}"),
                    ));
                }
                self.tilt = (t.num(0, "xy")?, t.num(1, "xz")?, t.num(2, "yz")?);
            }
            "" => {
                return Err(self.err(
                    t.line,
                    "expected a header keyword after the numbers (e.g. `atoms`, `xlo xhi`)",
                ))
            }
            _ => {} // atom types, bonds, ellipsoids, ...: irrelevant to spheres
        }
        Ok(())
    }

    /// `lo hi xlo xhi` (or y, z).
    fn bound(&mut self, t: &Tokens, keyword: &str, n_num: usize) -> Result<(), SampleError> {
        if n_num != 2 {
            return Err(self.err(
                t.line,
                format!("expected two numbers before `{keyword}`, found {n_num}"),
            ));
        }
        let lo = t.num(0, "the lower bound")?;
        let hi = t.num(1, "the upper bound")?;
        if !(hi - lo > 0.0 && lo.is_finite() && hi.is_finite()) {
            return Err(self.err(
                t.line,
                format!("expected lo < hi in `{keyword}`, found {lo} {hi}"),
            ));
        }
        let axis = match keyword.as_bytes()[0] {
            b'x' => 0,
            b'y' => 1,
            _ => 2,
        };
        self.bounds[axis] = Some((lo, hi));
        Ok(())
    }

    /// An `Atoms # sphere` line: `id type diameter density x y z [ix iy iz]`.
    fn atom(&mut self, t: &Tokens) -> Result<(), SampleError> {
        let n = t.tokens.len();
        if n != 7 && n != 10 {
            return Err(self.err(
                t.line,
                format!(
                    "expected `id type diameter density x y z [ix iy iz]` (7 or 10 columns), found {n} columns"
                ),
            ));
        }
        let id = t.int(0, "the atom id")?;
        t.int(1, "the atom type")?;
        let d = t.num(2, "the diameter")?;
        let rho = t.num(3, "the density")?;
        if !(d.is_finite() && d > 0.0) {
            return Err(self.err(
                t.line,
                format!("expected a positive diameter, found {d} (a LAMMPS point particle is not a sphere)"),
            ));
        }
        if !(rho.is_finite() && rho > 0.0) {
            return Err(self.err(t.line, format!("expected a positive density, found {rho}")));
        }
        let x = Vector::new(t.num(4, "x")?, t.num(5, "y")?, t.num(6, "z")?);
        for k in 7..n {
            t.int(k, "an image flag")?;
        }
        if id < 1 {
            return Err(self.err(t.line, format!("expected an atom id ≥ 1, found {id}")));
        }
        self.atoms.push((id as u64, t.line, d, rho, x));
        Ok(())
    }

    /// A `Velocities` line: `id vx vy vz wx wy wz` (the spins are read and dropped).
    fn velocity(&mut self, t: &Tokens) -> Result<(), SampleError> {
        if t.tokens.len() != 7 {
            return Err(self.err(
                t.line,
                format!(
                    "expected `id vx vy vz wx wy wz` (7 columns for atom_style sphere), found {} columns",
                    t.tokens.len()
                ),
            ));
        }
        let id = t.int(0, "the atom id")?;
        let v = Vector::new(t.num(1, "vx")?, t.num(2, "vy")?, t.num(3, "vz")?);
        for k in 4..7 {
            t.num(k, "an angular velocity")?;
        }
        self.velocities.push((id.max(0) as u64, t.line, v));
        Ok(())
    }

    /// The packing the file describes, once every line is read (`last_line`: for errors about
    /// what is missing).
    fn into_packing(mut self, last_line: usize) -> Result<Packing, SampleError> {
        let (n, n_line) = self
            .n_atoms
            .ok_or_else(|| self.err(1, "expected a header line `N atoms`, found none"))?;
        let (cell, lo) = self.cell()?;
        self.check_atoms(n, n_line, last_line)?;
        let h_inv = cell
            .try_inverse()
            .ok_or_else(|| self.err(n_line, "the box has zero volume"))?;
        let positions = self
            .atoms
            .iter()
            .map(|a| wrap_into_cell(&cell, &h_inv, a.4 - lo))
            .collect();
        let velocities = self.sorted_velocities(n)?;
        let packing = Packing {
            cell,
            positions,
            radii: self.atoms.iter().map(|a| 0.5 * a.2).collect(),
            density_kg_per_m3: self.atoms.iter().map(|a| a.3).collect(),
            velocities,
        };
        check_no_deep_overlap(&packing, &self.atoms, self.source)?;
        Ok(packing)
    }

    /// The cell matrix H (edges and tilts) and the box's lower corner.
    fn cell(&self) -> Result<(Matrix, Vector), SampleError> {
        let names = ["xlo xhi", "ylo yhi", "zlo zhi"];
        let mut lo = Vector::zeros();
        let mut len = Vector::zeros();
        for k in 0..3 {
            let (l, h) = self.bounds[k].ok_or_else(|| {
                self.err(
                    1,
                    format!("expected a header line `lo hi {}`, found none", names[k]),
                )
            })?;
            lo[k] = l;
            len[k] = h - l;
        }
        let (xy, xz, yz) = self.tilt;
        let cell = Matrix::new(len[0], xy, xz, 0.0, len[1], yz, 0.0, 0.0, len[2]);
        Ok((cell, lo))
    }

    /// The Atoms section exists, has the header's count, and no id twice; sorts it by id.
    fn check_atoms(
        &mut self,
        n: usize,
        n_line: usize,
        last_line: usize,
    ) -> Result<(), SampleError> {
        if !self.seen_sections.iter().any(|s| s == "Atoms") {
            return Err(self.err(
                last_line,
                "expected an `Atoms # sphere` section, found none",
            ));
        }
        if self.atoms.len() != n {
            return Err(self.err(
                self.section_line.max(n_line),
                format!(
                    "the header says {n} atoms (line {n_line}), the Atoms section has {}",
                    self.atoms.len()
                ),
            ));
        }
        self.atoms.sort_by_key(|a| a.0);
        for w in self.atoms.windows(2) {
            if w[0].0 == w[1].0 {
                return Err(self.err(
                    w[1].1,
                    format!(
                        "atom id {} appears twice (first at line {})",
                        w[1].0, w[0].1
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The velocities in the atoms' (sorted) order; `None` without a Velocities section.
    fn sorted_velocities(&mut self, n: usize) -> Result<Option<Vec<Vector>>, SampleError> {
        if self.velocities.is_empty() {
            return Ok(None);
        }
        if self.velocities.len() != n {
            return Err(self.err(
                self.velocities[self.velocities.len() - 1].1,
                format!(
                    "the Velocities section has {} lines for {n} atoms",
                    self.velocities.len()
                ),
            ));
        }
        self.velocities.sort_by_key(|v| v.0);
        let mut out = Vec::with_capacity(n);
        for (a, v) in self.atoms.iter().zip(&self.velocities) {
            if a.0 != v.0 {
                return Err(self.err(
                    v.1,
                    format!("expected a velocity for every atom id; atom {} has none (or an id appears twice)", a.0),
                ));
            }
            out.push(v.2);
        }
        Ok(Some(out))
    }
}

/// Refuses a file with two atoms closer than the engine's runaway bound allows
/// ([`RUNAWAY_OVERLAP_RATIO`] of the smaller radius) or coincident: an error of the input,
/// named by the two atom ids, before any step could report it as an instability.
fn check_no_deep_overlap(
    packing: &Packing,
    atoms: &[AtomLine],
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
