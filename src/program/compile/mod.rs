//! Syntax tree → [`Program`]: values to SI, defaults resolved, semantic checks, the sweep
//! expanded into runs, the dependency on another experiment's `save` resolved. One file per
//! thing compiled (sample, material, stop conditions, each statement kind, ...).
//!
//! Owns: the key tables (which key expects which dimension and range), the defaults, and
//! every check made before anything runs. May not touch: the engine (it reads only the
//! engine's bounds and its size-table reader).
//!
//! Defaults (documented in `docs/language.md`): sample `density = 2650 kg/m^3`, `seed = 1`;
//! material `ks = kn`, `friction = 0`, `damping = local 0.1`, `timestep = auto 0.2`,
//! `density_scale = 1`; `compress`/`decompress` rate 1/s; `consolidate` rate cap 1/s, stop when
//! |p − P| ≤ 1 % P and `unbalanced_force < 1e-3`; `relax` stop `unbalanced_force < 1e-4 or
//! coord_cr < 0.05`, max 2e6 steps; lateral servos capped at 1/s; `record every 1000 steps`;
//! detect `p_tol = q_tol = 1 kPa`, `w2_hold = 0.1 %`, `w2_hold_cycles = 0.05`, `w2_noise = 0.1`, `persist = 3`, `percolation = [1, 1.5, 2.2]`.

mod dependency;
mod detect;
mod items;
mod keys;
mod material;
mod program;
mod record;
mod run;
mod sample;
mod statement;
mod stop;
mod sweep;
mod value;

pub use sample::read_psd_table;

use crate::engine::sample::psd::LOGNORMAL_SIGMA_MAX;
use crate::lang::ast::{self, CmpOp, Item, Lateral, Scalar, Span, StatementKind, Value};
use crate::lang::diagnostic::{closest, Diagnostic};
use crate::lang::parse::{parse_override_value, parse_source};
use crate::lang::units::{self, Dimension};
use crate::program::stage::{self, *};
use crate::program::sweep::{expand, Overrides};
use crate::program::time_step;
use crate::program::*;
use items::Items;
use keys::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use stop::{eps_target, only_phi_target, phi_target, StageContext};
use sweep::Axis;

/// Compiles the `.jam` file at `path` (read from disk).
pub fn compile_file(path: &Path) -> Result<Program, Vec<Diagnostic>> {
    compile_file_with_overrides(path, &Overrides::default())
}

/// Compiles the `.jam` file at `path` with command-line overrides.
pub fn compile_file_with_overrides(
    path: &Path,
    overrides: &Overrides,
) -> Result<Program, Vec<Diagnostic>> {
    let label = path.display().to_string();
    let source = crate::input_file::read_text(
        path,
        crate::lang::parse::MAX_SOURCE_BYTES as u64,
        "a .jam file",
    )
    .map_err(|e| vec![Diagnostic::new(&label, "", Span::default(), e)])?;
    compile_with_overrides(&source, path, overrides)
}

/// Compiles `source`, the text of the file at `path` (relative paths inside it resolve
/// against `path`'s folder).
pub fn compile(source: &str, path: &Path) -> Result<Program, Vec<Diagnostic>> {
    compile_with_overrides(source, path, &Overrides::default())
}

/// Compiles `source` with `--set`/`--sweep` overrides applied.
pub fn compile_with_overrides(
    source: &str,
    path: &Path,
    overrides: &Overrides,
) -> Result<Program, Vec<Diagnostic>> {
    compile_inner(source, path, overrides, &mut Vec::new()).map(|(p, _)| p)
}

/// Where a value was written: the file, or a command-line override.
#[derive(Debug)]
struct Origin {
    file: String,
    text: String,
}

/// A value with the text it came from.
#[derive(Clone, Debug)]
struct Val {
    value: Value,
    origin: Rc<Origin>,
}

/// A scalar with the text it came from.
#[derive(Clone, Debug)]
struct Sv {
    scalar: Scalar,
    origin: Rc<Origin>,
}

/// What a run's values are: `let` variables and swept keys (for `$name`), and overridden
/// sample/material keys.
#[derive(Clone, Default)]
struct Env {
    vars: HashMap<String, Val>,
    keys: HashMap<String, Val>,
}

/// For each save label of a run, the solid fraction at the save when it is known.
type Saves = HashMap<String, Option<f64>>;

/// The producer's runs: id and saves.
type ProducerRuns = Vec<(String, Saves)>;

struct Compiler {
    main: Rc<Origin>,
    dir: PathBuf,
    errors: Vec<Diagnostic>,
    /// Grading tables already read (a sweep compiles the sample once per run).
    tables: HashMap<PathBuf, Result<Vec<PsdRow>, String>>,
    /// Byte offset of the start of every line of the main file: a stage's line and column
    /// by binary search, so that compiling stays linear in the file's length.
    line_starts: Vec<usize>,
    /// The run being compiled: its lightest mass (kg) and time step (s), where the sample is
    /// generated (for the checks of `set kn`).
    time_step: Option<(f64, f64)>,
}

/// The byte offsets where the lines of `text` start (0 first).
fn line_starts(text: &str) -> Vec<usize> {
    std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect()
}

fn compile_inner(
    source: &str,
    path: &Path,
    overrides: &Overrides,
    stack: &mut Vec<PathBuf>,
) -> Result<(Program, ProducerRuns), Vec<Diagnostic>> {
    let label = path.display().to_string();
    let file = parse_source(&label, source).map_err(|d| vec![d])?;
    let mut c = Compiler {
        main: Rc::new(Origin {
            file: label.clone(),
            text: source.to_string(),
        }),
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        errors: Vec::new(),
        tables: HashMap::new(),
        line_starts: line_starts(source),
        time_step: None,
    };
    let result = c.program(&file, overrides, stack);
    let mut errors = c.errors;
    // Sweep points repeat the same mistake: report each once.
    let mut seen = std::collections::HashSet::new();
    errors.retain(|d| seen.insert((d.file.clone(), d.span, d.message.clone())));
    match result {
        Some(p) if errors.is_empty() => Ok(p),
        _ => {
            if errors.is_empty() {
                errors.push(Diagnostic::new(
                    &label,
                    source,
                    Span::default(),
                    "the experiment could not be compiled",
                ));
            }
            Err(errors)
        }
    }
}

impl Compiler {
    pub(super) fn err(
        &mut self,
        origin: &Rc<Origin>,
        span: Span,
        msg: impl Into<String>,
    ) -> &mut Diagnostic {
        self.errors
            .push(Diagnostic::new(&origin.file, &origin.text, span, msg));
        self.errors.last_mut().expect("just pushed")
    }

    pub(super) fn err_main(&mut self, span: Span, msg: impl Into<String>) -> &mut Diagnostic {
        let o = self.main.clone();
        self.err(&o, span, msg)
    }

    pub(super) fn hint(&mut self, hint: impl Into<String>) {
        if let Some(d) = self.errors.last_mut() {
            d.hint = Some(hint.into());
        }
    }

    pub(super) fn text(&self, origin: &Origin, span: Span) -> String {
        origin
            .text
            .get(span.start..span.end)
            .unwrap_or("")
            .split_whitespace()
            .collect()
    }

    pub(super) fn source_span(&self, span: Span) -> SourceSpan {
        let text = &self.main.text;
        let mut start = span.start.min(text.len());
        while !text.is_char_boundary(start) {
            start -= 1;
        }
        let line = self.line_starts.partition_point(|&s| s <= start);
        let line_start = self.line_starts[line - 1];
        SourceSpan {
            start: span.start,
            end: span.end,
            line,
            column: text[line_start..start].chars().count() + 1,
        }
    }
}

/// `dir/rel` with `.` and `name/..` removed lexically (so outputs show
/// `experiments/data/toyoura_psd.csv`, not `experiments/paper/../data/…`).
pub(super) fn join_clean(dir: &Path, rel: &str) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in dir.join(rel).components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) const HEAD: &str = "experiment \"t\"\nsample { particles = 100; psd = mono(0.2 mm); phi0 = 0.5 }\nmaterial { kn = 1e8 N/m }\n";

    pub(super) fn ok(path: &str) -> Run {
        let src = format!("{HEAD}path {{ {path} }}\n");
        let p = compile(&src, Path::new("t.jam")).unwrap_or_else(|d| panic!("{}", d[0].render()));
        p.runs.into_iter().next().unwrap()
    }

    pub(super) fn err(path: &str) -> Diagnostic {
        let src = format!("{HEAD}path {{ {path} }}\n");
        compile(&src, Path::new("t.jam")).unwrap_err().remove(0)
    }

    #[test]
    fn join_clean_removes_parent_steps() {
        assert_eq!(
            join_clean(Path::new("experiments/paper"), "../data/x.csv"),
            PathBuf::from("experiments/data/x.csv")
        );
        assert_eq!(join_clean(Path::new(""), "../x"), PathBuf::from("../x"));
    }
}
