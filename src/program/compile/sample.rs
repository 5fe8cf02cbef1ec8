//! The `sample` block: a generated sample's keys and its size distribution, or the file a
//! sample is read from.

use super::*;

/// Densest packing of equal spheres (Kepler), the upper bound of `phi0`.
pub(super) const PHI_MAX: f64 = 0.74;

/// The forms of `psd`, for the messages.
const PSD_FORMS: &str = "mono(d), uniform(dmin, dmax), bidisperse(d_small, d_large, fraction_small), lognormal(median, sigma) or table \"file.csv\"";

impl Compiler {
    /// The sample a run starts from, and its solid fraction when it is known (a generated
    /// sample's `phi0`, a producer's save).
    pub(super) fn sample(
        &mut self,
        env: &Env,
        src: &ast::SampleSource,
        start_phi: Option<f64>,
    ) -> Option<(SampleSpec, Option<f64>)> {
        match src {
            ast::SampleSource::FromSave { file, label } => Some((
                SampleSpec::FromSave {
                    file: join_clean(&self.dir, &file.value).display().to_string(),
                    label: label.value.clone(),
                },
                start_phi,
            )),
            ast::SampleSource::FromLammps(p) => {
                let path = join_clean(&self.dir, &p.value);
                if !path.is_file() {
                    self.err_main(
                        p.span,
                        format!("the LAMMPS data file '{}' does not exist", path.display()),
                    )
                    .hint = Some("the path is relative to this .jam file".into());
                    return None;
                }
                Some((
                    SampleSpec::FromLammps {
                        path: path.display().to_string(),
                    },
                    None,
                ))
            }
            ast::SampleSource::Generate(block) => self.generated_sample(env, block),
        }
    }

    /// `sample { particles = …; psd = …; density = …; phi0 = …; seed = … }`.
    fn generated_sample(
        &mut self,
        env: &Env,
        block: &ast::Block,
    ) -> Option<(SampleSpec, Option<f64>)> {
        self.unknown_keys(block, SAMPLE_KEYS, "sample");
        let b = Some(block);
        let missing = |c: &mut Self, key: &str, example: &str| {
            c.err_main(block.span, format!("the sample does not say '{key}'"))
                .hint = Some(format!("add '{key} = {example}'"));
        };
        let Some(v) = self.key_value(env, b, "particles") else {
            missing(self, "particles", "2000");
            return None;
        };
        let (x, _, sv) = self.number_of(env, "particles", &v, DIMLESS)?;
        let particles = self.integer("particles", &sv, x, 2.0, 1e8)?;
        let Some(v) = self.key_value(env, b, "psd") else {
            missing(self, "psd", "mono(0.2 mm)");
            return None;
        };
        let psd = self.psd(env, &v)?;
        let density = match self.key_value(env, b, "density") {
            Some(v) => self.positive(env, "density", &v, DENSITY)?,
            None => 2650.0,
        };
        let Some(v) = self.key_value(env, b, "phi0") else {
            missing(self, "phi0", "0.5");
            return None;
        };
        let phi0 = self.phi0(env, &v)?;
        let seed = match self.key_value(env, b, "seed") {
            Some(v) => {
                let (x, _, sv) = self.number_of(env, "seed", &v, DIMLESS)?;
                self.integer("seed", &sv, x, 0.0, 9.007_199_254_740_992e15)?
            }
            None => 1,
        };
        Some((
            SampleSpec::Generate {
                particles,
                psd,
                density_kg_per_m3: density,
                phi0,
                seed,
            },
            Some(phi0),
        ))
    }

    /// `phi0`: a solid fraction below the densest packing of spheres.
    fn phi0(&mut self, env: &Env, v: &Val) -> Option<f64> {
        let (x, _, sv) = self.number_of(env, "phi0", v, DIMLESS)?;
        if !(x > 0.0 && x < PHI_MAX) {
            self.range_err(
                "phi0",
                &sv,
                x,
                "between 0 and 0.74 (the densest packing of spheres)",
            );
            self.hint("phi0 is a solid fraction, e.g. 'phi0 = 0.5'");
            return None;
        }
        Some(x)
    }

    /// `psd = …`: one of the size distributions.
    pub(super) fn psd(&mut self, env: &Env, val: &Val) -> Option<Psd> {
        let v = self.resolve(env, val)?;
        let origin = v.origin.clone();
        match &v.value {
            Value::Call { name, args, span } => self.psd_call(env, &origin, name, args, *span),
            Value::Tagged { terms, span } if terms.len() == 1 && terms[0].tag.name == "table" => {
                self.psd_table(&origin, &terms[0].value, *span)
            }
            other => {
                self.err(&origin, other.span(), "psd expects a size distribution")
                    .hint = Some(format!("psd is {PSD_FORMS}"));
                None
            }
        }
    }

    /// `mono(d)`, `uniform(dmin, dmax)`, `bidisperse(d_small, d_large, fraction_small)` or
    /// `lognormal(median, sigma)`.
    fn psd_call(
        &mut self,
        env: &Env,
        origin: &Rc<Origin>,
        name: &ast::Ident,
        args: &[Scalar],
        span: Span,
    ) -> Option<Psd> {
        let arity = match name.name.as_str() {
            "mono" => 1,
            "uniform" | "lognormal" => 2,
            "bidisperse" => 3,
            other => {
                let s = closest(
                    other,
                    ["mono", "uniform", "bidisperse", "lognormal", "table"],
                );
                self.err(
                    origin,
                    name.span,
                    format!("unknown size distribution '{other}'"),
                );
                self.hint(match s {
                    Some(s) => format!("did you mean '{s}'? psd is {PSD_FORMS}"),
                    None => format!("psd is {PSD_FORMS}"),
                });
                return None;
            }
        };
        if args.len() != arity {
            self.err(
                origin,
                span,
                format!(
                    "'{}' takes {arity} value(s), {} given",
                    name.name,
                    args.len()
                ),
            )
            .hint = Some(format!("psd is {PSD_FORMS}"));
            return None;
        }
        let lengths = self.psd_arguments(env, origin, &name.name, args)?;
        Some(match name.name.as_str() {
            "mono" => Psd::Mono { d_m: lengths[0] },
            "uniform" => {
                if lengths[0] > lengths[1] {
                    self.err(origin, span, "uniform(dmin, dmax) needs dmin ≤ dmax");
                    return None;
                }
                Psd::Uniform {
                    dmin_m: lengths[0],
                    dmax_m: lengths[1],
                }
            }
            "bidisperse" => Psd::Bidisperse {
                d_small_m: lengths[0],
                d_large_m: lengths[1],
                number_fraction_small: lengths[2],
            },
            _ => Psd::Lognormal {
                median_m: lengths[0],
                sigma: lengths[1],
            },
        })
    }

    /// The values of a size distribution `form`: lengths, but for the lognormal's sigma and
    /// the bidisperse fraction (dimensionless), each in its range.
    fn psd_arguments(
        &mut self,
        env: &Env,
        origin: &Rc<Origin>,
        form: &str,
        args: &[Scalar],
    ) -> Option<Vec<f64>> {
        let mut values = Vec::new();
        for (i, a) in args.iter().enumerate() {
            let lognormal_sigma = form == "lognormal" && i == 1;
            let bidisperse_fraction = form == "bidisperse" && i == 2;
            let expect = if lognormal_sigma || bidisperse_fraction {
                DIMLESS
            } else {
                LENGTH
            };
            let (x, sv) = self.scalar_number(env, "psd", a, origin, expect)?;
            if bidisperse_fraction && !(x > 0.0 && x < 1.0) {
                self.range_err("psd", &sv, x, "a number fraction between 0 and 1");
                return None;
            }
            if x <= 0.0 {
                self.range_err("psd", &sv, x, "positive");
                return None;
            }
            if lognormal_sigma && x >= LOGNORMAL_SIGMA_MAX {
                let what = format!(
                    "a standard deviation of ln d in (0, {LOGNORMAL_SIGMA_MAX}) (e.g. 0.25)"
                );
                self.range_err("psd", &sv, x, &what);
                return None;
            }
            values.push(x);
        }
        Some(values)
    }

    /// `table "file.csv"`: a sieve table, read once per compilation.
    fn psd_table(&mut self, origin: &Rc<Origin>, file: &Scalar, span: Span) -> Option<Psd> {
        let Scalar::Str(s) = file else {
            self.err(
                origin,
                span,
                "table needs a file name in quotes: table \"psd.csv\"",
            );
            return None;
        };
        let path = join_clean(&self.dir, &s.value);
        match self
            .tables
            .entry(path.clone())
            .or_insert_with(|| read_psd_table(&path))
            .clone()
        {
            Ok(rows) => Some(Psd::Table {
                path: path.display().to_string(),
                rows,
            }),
            Err(msg) => {
                self.err(origin, s.span, msg).hint = Some("the path is relative to this .jam file; the table has a header 'diameter_mm,percent_passing_by_mass' and one row per sieve".into());
                None
            }
        }
    }
}

/// Reads a grading table with the engine's reader ([`crate::engine::sample::Psd::from_table_csv`]:
/// `#` comments, a header whose first column names the diameter unit, then
/// `diameter,percent_passing` rows with diameters increasing and percentages non-decreasing
/// from 0 to 100); its errors as the compiler writes them, the file and line first.
pub fn read_psd_table(path: &Path) -> Result<Vec<PsdRow>, String> {
    use crate::engine::sample::{Psd as Sieve, SampleError};
    match Sieve::from_table_csv(path) {
        Ok(Sieve::Table { rows }) => Ok(rows
            .into_iter()
            .map(|(diameter_m, percent_passing)| PsdRow {
                diameter_m,
                percent_passing,
            })
            .collect()),
        Err(SampleError::Io { path, message }) => Err(format!(
            "cannot read the size table '{path}': {}",
            message.trim_start_matches(&format!("cannot read {path}: "))
        )),
        Err(SampleError::Parse {
            path,
            line,
            message,
        }) => Err(format!("'{path}' line {line}: {message}")),
        Ok(_) => Err(format!("'{}' is not a sieve table", path.display())),
        Err(other) => Err(format!("the size table '{}': {other}", path.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grading_table_reader_checks_units_and_order() {
        let dir = std::env::temp_dir().join(format!("jam_psd_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("t.csv");
        std::fs::write(&f, "# c\ndiameter_um,percent\n100,0\n200,50\n300,100\n").unwrap();
        let rows = read_psd_table(&f).unwrap();
        assert_eq!(
            rows[1],
            PsdRow {
                diameter_m: 0.0002,
                percent_passing: 50.0
            }
        );
        std::fs::write(&f, "diameter_mm,percent\n0.2,0\n0.1,100\n").unwrap();
        assert!(read_psd_table(&f).unwrap_err().contains("increase"));
        std::fs::write(&f, "diameter,percent\n0.1,0\n0.2,100\n").unwrap();
        assert!(read_psd_table(&f).unwrap_err().contains("unit"));
        std::fs::write(&f, "diameter_mm,percent\n0.1,0\n0.2,90\n").unwrap();
        assert!(read_psd_table(&f).unwrap_err().contains("100"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn size_table_errors_name_the_line_and_what_was_found() {
        let dir = std::env::temp_dir().join(format!("jam_psd_lines_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("t.csv");
        std::fs::write(&f, "diameter_mm,percent_passing_by_mass\n0.1,0\n0.2,x\n").unwrap();
        assert_eq!(
            read_psd_table(&f).unwrap_err(),
            format!(
                "'{}' line 3: expected a number for the percent passing, found `x`",
                f.display()
            )
        );
        // A table that does not start at 0 % is refused here, not when the run generates it.
        std::fs::write(&f, "diameter_mm,percent\n0.1,10\n0.2,100\n").unwrap();
        let e = read_psd_table(&f).unwrap_err();
        assert!(e.contains("line 3") && e.contains("start at 0 %"), "{e}");
        // Comments after a row, and a third column, are read past.
        std::fs::write(&f, "# c\nsize_mm,percent,note\n0.1,0 # a\n0.2,100,x\n").unwrap();
        assert_eq!(read_psd_table(&f).unwrap().len(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
