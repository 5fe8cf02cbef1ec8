//! Syntax tree → [`Program`]: values to SI, defaults resolved, semantic checks, the sweep
//! expanded into runs, the dependency on another experiment's `save` resolved.
//!
//! Owns: the key tables (which key expects which dimension and range), the defaults, and
//! every check made before anything runs. May not touch: the engine.
//!
//! Defaults (documented in `docs/language.md`): sample `density = 2650 kg/m^3`, `seed = 1`;
//! material `ks = kn`, `friction = 0`, `damping = local 0.1`, `timestep = auto 0.2`,
//! `density_scale = 1`; `compress`/`decompress` rate 1/s; `consolidate` rate cap 1/s, stop when
//! |p − P| ≤ 1 % P and `unbalanced_force < 1e-3`; `relax` stop `unbalanced_force < 1e-4 or
//! coord_cr < 0.05`, max 2e6 steps; lateral servos capped at 1/s; `record every 1000 steps`;
//! detect `p_tol = q_tol = 1 kPa`, `w2_hold = 0.1 %`, `w2_hold_cycles = 0.05`, `w2_noise = 0.1`, `persist = 3`, `percolation = [1, 1.5, 2.2]`.

use super::stage::{self, *};
use super::sweep::{expand, Overrides};
use super::time_step;
use super::*;
use crate::engine::params::DEFAULT_SERVO_GAIN;
use crate::engine::sample::psd::LOGNORMAL_SIGMA_MAX;
use crate::lang::ast::{self, CmpOp, Item, Lateral, Scalar, Span, StatementKind, Value};
use crate::lang::diagnostic::{closest, Diagnostic};
use crate::lang::parse::{parse_override_value, parse_source};
use crate::lang::units::{self, Dimension};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Densest packing of equal spheres (Kepler), the upper bound of `phi0`.
const PHI_MAX: f64 = 0.74;
/// A generous bound on the volumetric strain of any isotropic stage: from a very loose random
/// packing (φ = 0.35) to the densest (0.74), times 3.
const GENERIC_MAX_EPS_V: f64 = 3.0 * 0.747_214_401_830_221; // 3 ln(0.74/0.35)
/// Default cap of a cyclic stage's axial strain rate (1/s): fast enough for the run-out at
/// liquefaction to outpace the next reversal of the target at the paper's frequencies.
const CYCLIC_MAX_RATE_PER_S: f64 = 1.0;
/// Step cap of every stage.
const MAX_STEPS: u64 = 100_000_000;
/// Default bound of `relax`, in steps.
const RELAX_MAX_STEPS: f64 = 2.0e6;
/// `relax`'s default static state: the unbalanced-force ratio `⟨|F^p|⟩/⟨|f^c|⟩` of the
/// load-bearing network below this (rattlers carry no force; see `docs/engine.md`,
/// "Settling"). A vibration of energy `E_k` about equilibrium leaves resultants of order
/// `sqrt(E_k / E_el)` of the contact forces: 1e-4 matches `energy_ratio < 1e-8`.
const RELAX_UNBALANCED_FORCE: f64 = 1e-4;
/// `consolidate`'s static state, as [`RELAX_UNBALANCED_FORCE`]: 1e-3 matches
/// `energy_ratio < 1e-6`.
const CONSOLIDATE_UNBALANCED_FORCE: f64 = 1e-3;
/// Most runs one experiment may expand to.
const MAX_RUNS: usize = 100_000;
/// Depth of `sample from "…jam"` chains accepted.
const MAX_DEPENDENCY_DEPTH: usize = 8;
/// Percolation thresholds k a `detect` block may give (six series columns each).
const MAX_PERCOLATION_KS: usize = 8;
/// Length of a chain of `$` references followed (`let a = $b`, `let b = $c`, …).
const MAX_REF_DEPTH: usize = 32;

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
    let source = crate::lang::input_file::read_text(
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

const SAMPLE_KEYS: &[&str] = &["particles", "psd", "density", "phi0", "seed"];
const MATERIAL_KEYS: &[&str] = &[
    "kn",
    "ks",
    "friction",
    "damping",
    "timestep",
    "density_scale",
    "max_overlap",
];
const DETECT_KEYS: &[&str] = &[
    "p_tol",
    "q_tol",
    "w2_hold",
    "w2_hold_cycles",
    "w2_noise",
    "w2_vanish",
    "persist",
    "percolation",
];
/// A detect key that was replaced by `w2_hold` and `w2_noise`: an error that says so.
const RETIRED_W_TOL: &str = "w_tol";
const SET_KEYS: &[&str] = &["friction", "kn", "ks", "damping"];

/// What a numeric key accepts.
#[derive(Clone, Copy)]
struct Expect {
    dims: &'static [Dimension],
    /// A number without a unit is accepted (dimensionless keys; omega in rad/s).
    bare_ok: bool,
    example: &'static str,
}

const DIMLESS: Expect = Expect {
    dims: &[Dimension::Dimensionless],
    bare_ok: true,
    example: "0.5",
};
const STRESS: Expect = Expect {
    dims: &[Dimension::Stress],
    bare_ok: false,
    example: "100 kPa",
};
const STIFFNESS: Expect = Expect {
    dims: &[Dimension::Stiffness],
    bare_ok: false,
    example: "1e8 N/m",
};
const DENSITY: Expect = Expect {
    dims: &[Dimension::Density],
    bare_ok: false,
    example: "2650 kg/m^3",
};
const LENGTH: Expect = Expect {
    dims: &[Dimension::Length],
    bare_ok: false,
    example: "0.2 mm",
};
const TIME: Expect = Expect {
    dims: &[Dimension::Time],
    bare_ok: false,
    example: "1 ms",
};
const STRAIN_RATE: Expect = Expect {
    dims: &[Dimension::StrainRate],
    bare_ok: false,
    example: "5/s",
};
const RATE: Expect = Expect {
    dims: &[Dimension::StrainRate, Dimension::Velocity],
    bare_ok: false,
    example: "5/s' or '0.025 m/s",
};
const OMEGA: Expect = Expect {
    dims: &[Dimension::AngularFrequency],
    bare_ok: true,
    example: "10pi",
};
const ENERGY: Expect = Expect {
    dims: &[Dimension::Energy],
    bare_ok: false,
    example: "1e-9 J",
};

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

/// The items of a file, sorted by kind.
#[derive(Default)]
struct Items<'f> {
    experiment: Option<&'f ast::Str>,
    lets: Vec<&'f ast::Entry>,
    sample: Option<(&'f ast::SampleSource, Span)>,
    material: Option<&'f ast::Block>,
    path: Option<(&'f [ast::Statement], Span)>,
    record: Option<&'f ast::RecordDecl>,
    dump: Option<&'f ast::DumpDecl>,
    detect: Option<&'f ast::Block>,
    sweeps: Vec<(bool, &'f ast::Block)>,
}

/// One sweep axis: its key and values (with their id text).
struct Axis {
    key: String,
    /// Where the key was written (for "swept twice").
    key_span: Span,
    origin: Rc<Origin>,
    values: Vec<(Val, String)>,
}

impl Compiler {
    fn err(&mut self, origin: &Rc<Origin>, span: Span, msg: impl Into<String>) -> &mut Diagnostic {
        self.errors
            .push(Diagnostic::new(&origin.file, &origin.text, span, msg));
        self.errors.last_mut().expect("just pushed")
    }

    fn err_main(&mut self, span: Span, msg: impl Into<String>) -> &mut Diagnostic {
        let o = self.main.clone();
        self.err(&o, span, msg)
    }

    fn hint(&mut self, hint: impl Into<String>) {
        if let Some(d) = self.errors.last_mut() {
            d.hint = Some(hint.into());
        }
    }

    fn text(&self, origin: &Origin, span: Span) -> String {
        origin
            .text
            .get(span.start..span.end)
            .unwrap_or("")
            .split_whitespace()
            .collect()
    }

    fn items<'f>(&mut self, file: &'f ast::File) -> Items<'f> {
        let mut it = Items::default();
        for item in &file.items {
            let (dup, span, what) = match item {
                Item::Experiment(s, span) => {
                    (it.experiment.replace(s).is_some(), *span, "experiment")
                }
                Item::Let(e) => {
                    let dup = it.lets.iter().any(|l| l.key.name == e.key.name);
                    it.lets.push(e);
                    (dup, e.key.span, "let")
                }
                Item::Sample(s, span) => (it.sample.replace((s, *span)).is_some(), *span, "sample"),
                Item::Material(b) => (it.material.replace(b).is_some(), b.span, "material"),
                Item::Path(st, span) => (it.path.replace((st, *span)).is_some(), *span, "path"),
                Item::Record(r) => (it.record.replace(r).is_some(), r.span, "record"),
                Item::Dump(d) => (it.dump.replace(d).is_some(), d.span, "dump"),
                Item::Detect(b) => (it.detect.replace(b).is_some(), b.span, "detect"),
                Item::Sweep { zip, block, .. } => {
                    it.sweeps.push((*zip, block));
                    (false, block.span, "sweep")
                }
            };
            if dup {
                if what == "let" {
                    self.err_main(span, "this variable is defined twice").hint =
                        Some("give each 'let' its own name".into());
                } else {
                    self.err_main(span, format!("a second '{what}': an experiment has one"))
                        .hint = Some(format!("merge the two '{what}' declarations"));
                }
            }
        }
        it
    }

    fn program(
        &mut self,
        file: &ast::File,
        overrides: &Overrides,
        stack: &mut Vec<PathBuf>,
    ) -> Option<(Program, ProducerRuns)> {
        let it = self.items(file);
        let end = Span::new(self.main.text.len(), self.main.text.len());
        let experiment = match it.experiment {
            Some(s) => s.value.clone(),
            None => {
                self.err_main(Span::default(), "this file does not name its experiment")
                    .hint = Some("start the file with 'experiment \"a short description\"'".into());
                String::new()
            }
        };
        if it.sample.is_none() {
            self.err_main(end, "this experiment has no 'sample'").hint =
                Some("add 'sample { particles = …; psd = …; phi0 = … }' or 'sample from …'".into());
        }
        if it.path.is_none() {
            self.err_main(end, "this experiment has no 'path'").hint =
                Some("add 'path { compress rate 5/s until jammed; }'".into());
        }
        if it.material.is_none() {
            self.err_main(end, "this experiment has no 'material'").hint =
                Some("add 'material { kn = 1e8 N/m; friction = 0.25 }'".into());
        }
        let sample_is_generated = matches!(it.sample, Some((ast::SampleSource::Generate(_), _)));
        for block in [it.material, it.detect].into_iter().flatten() {
            self.check_duplicate_keys(block);
        }
        if let Some((ast::SampleSource::Generate(b), _)) = it.sample {
            self.check_duplicate_keys(b);
        }

        // Variables and command-line values.
        let mut env = Env::default();
        for l in &it.lets {
            if SAMPLE_KEYS.contains(&l.key.name.as_str())
                || MATERIAL_KEYS.contains(&l.key.name.as_str())
            {
                self.err_main(
                    l.key.span,
                    format!(
                        "'{}' is a sample or material key, not a free name",
                        l.key.name
                    ),
                )
                .hint = Some("give the variable another name (e.g. 'mu_prep')".into());
            }
            env.vars.insert(
                l.key.name.clone(),
                Val {
                    value: l.value.clone(),
                    origin: self.main.clone(),
                },
            );
        }
        let let_names: Vec<String> = it.lets.iter().map(|l| l.key.name.clone()).collect();
        let mut set_keys = Vec::new();
        for (key, text) in &overrides.set {
            let label = format!("--set {key}={text}");
            let Some(val) = self.override_value(&label, text) else {
                continue;
            };
            if !self.sweepable(
                key,
                &let_names,
                sample_is_generated,
                &val.origin,
                Span::default(),
            ) {
                continue;
            }
            set_keys.push(key.clone());
            if let_names.contains(key) {
                env.vars.insert(key.clone(), val);
            } else {
                env.keys.insert(key.clone(), val.clone());
                env.vars.insert(key.clone(), val);
            }
        }

        // Sweep axes, grouped: a plain sweep gives one group per key, a zip sweep one group.
        let mut groups: Vec<Vec<Axis>> = Vec::new();
        for (zip, block) in &it.sweeps {
            let mut zipped = Vec::new();
            for e in &block.entries {
                if !self.sweepable(
                    &e.key.name,
                    &let_names,
                    sample_is_generated,
                    &self.main.clone(),
                    e.key.span,
                ) {
                    continue;
                }
                if set_keys.contains(&e.key.name) {
                    continue;
                }
                let Some(axis) = self.axis(&e.key.name, e.key.span, &e.value, &self.main.clone())
                else {
                    continue;
                };
                if *zip {
                    zipped.push((axis, e.span));
                } else {
                    groups.push(vec![axis]);
                }
            }
            if let Some(((first, _), rest)) = zipped.split_first() {
                let n = first.values.len();
                for (a, span) in rest {
                    if a.values.len() != n {
                        self.err_main(
                            *span,
                            format!(
                                "'sweep zip' pairs lists of equal length: '{}' has {} values, '{}' has {}",
                                a.key,
                                a.values.len(),
                                first.key,
                                n
                            ),
                        )
                        .hint = Some("give every list of a 'sweep zip' the same number of values, or use 'sweep' for a product".into());
                    }
                }
            }
            if !zipped.is_empty() {
                groups.push(zipped.into_iter().map(|(a, _)| a).collect());
            }
        }
        for (key, text) in &overrides.sweep {
            let label = format!("--sweep {key}={text}");
            let Some(val) = self.override_value(&label, text) else {
                continue;
            };
            if !self.sweepable(
                key,
                &let_names,
                sample_is_generated,
                &val.origin.clone(),
                Span::default(),
            ) {
                continue;
            }
            let origin = val.origin.clone();
            let Some(axis) = self.axis(
                key,
                Span::new(0, val.origin.text.len()),
                &val.value,
                &origin,
            ) else {
                continue;
            };
            // The command line replaces the file's axis of the same key, in its place when it
            // sweeps alone, so that repeating the file's values keeps its run ids (and cache).
            if let Some(g) = groups.iter_mut().find(|g| g.len() == 1 && g[0].key == *key) {
                g[0] = axis;
                continue;
            }
            for g in &mut groups {
                g.retain(|a| a.key != *key);
            }
            groups.retain(|g| !g.is_empty());
            groups.push(vec![axis]);
        }
        let mut seen_keys = Vec::new();
        let mut twice = Vec::new();
        for g in &groups {
            for a in g {
                if seen_keys.contains(&a.key) {
                    twice.push((a.origin.clone(), a.key_span, a.key.clone()));
                }
                seen_keys.push(a.key.clone());
            }
        }
        for (origin, span, key) in twice {
            self.err(&origin, span, format!("'{key}' is swept twice"))
                .hint =
                Some("sweep each key in one place; 'sweep zip' and 'sweep' axes multiply".into());
        }

        // The producing experiment.
        let producer = match it.sample {
            Some((ast::SampleSource::FromSave { file, label }, _)) => {
                Some(self.producer(file, label, stack)?)
            }
            _ => None,
        };

        if !self.errors.is_empty() {
            return None;
        }
        let (sample_src, _) = it.sample?;
        let (statements, _) = it.path?;
        let lengths: Vec<(usize, usize)> = groups
            .iter()
            .map(|g| (g.len(), g.first().map_or(0, |a| a.values.len())))
            .collect();
        let producer_count = producer.as_ref().map_or(1, |(_, runs)| runs.len().max(1));
        let count = lengths
            .iter()
            .fold(producer_count, |n, (_, len)| n.saturating_mul(*len));
        if count > MAX_RUNS {
            let span = it.sweeps.first().map_or(Span::default(), |(_, b)| b.span);
            self.err_main(
                span,
                format!("this sweep makes {count} runs; at most {MAX_RUNS} are allowed"),
            )
            .hint = Some("sweep fewer values, or split the study into several experiments".into());
            return None;
        }
        let axes: Vec<&Axis> = groups.iter().flatten().collect();
        let points = expand(&lengths);
        let producer_runs: ProducerRuns = match &producer {
            Some((_, runs)) => runs.clone(),
            None => vec![("base".to_string(), Saves::new())],
        };
        let mut runs = Vec::new();
        let mut saves_out = Vec::new();
        for (producer_id, producer_saves) in &producer_runs {
            // Each run id names a folder: two points of the sweep may not share one.
            let mut ids_seen: HashMap<String, Vec<usize>> = HashMap::new();
            for point in &points {
                let mut env = env.clone();
                let mut id_parts = Vec::new();
                if producer.is_some() && producer_id != "base" {
                    id_parts.push(producer_id.clone());
                }
                for (axis, &i) in axes.iter().zip(point) {
                    let (val, text) = &axis.values[i];
                    // A run id names a folder: the `/` of a unit (`N/m`, `m/s`) is written `_`.
                    id_parts.push(format!("{}={}", axis.key, text.replace('/', "_")));
                    env.vars.insert(axis.key.clone(), val.clone());
                    if !let_names.contains(&axis.key) {
                        env.keys.insert(axis.key.clone(), val.clone());
                    }
                }
                let id = if id_parts.is_empty() {
                    "base".to_string()
                } else {
                    id_parts.join(",")
                };
                if let Some(first) = ids_seen.insert(id.clone(), point.clone()) {
                    self.same_run_id(&axes, &first, point, &id);
                    continue;
                }
                let depends_on = producer.as_ref().map(|(dep, _)| Dependency {
                    run_id: producer_id.clone(),
                    ..dep.clone()
                });
                let start_phi = match (&depends_on, sample_src) {
                    (Some(d), _) => producer_saves.get(&d.save_label).copied().flatten(),
                    _ => None,
                };
                let before = self.errors.len();
                let run = self.run(
                    &env,
                    &it,
                    sample_src,
                    statements,
                    id.clone(),
                    depends_on,
                    start_phi,
                );
                if self.errors.len() > before {
                    continue;
                }
                if let Some((run, saves)) = run {
                    saves_out.push((id, saves));
                    runs.push(run);
                }
            }
        }
        if !self.errors.is_empty() {
            return None;
        }
        Some((
            Program {
                experiment,
                source_file: self.main.file.clone(),
                source_hash: source_hash(&self.main.text),
                runs,
            },
            saves_out,
        ))
    }

    /// Two sweep points whose values write the same run id (`a b` and `ab`, `a/b` and `a_b`):
    /// an error at the first value where they differ, naming both.
    fn same_run_id(&mut self, axes: &[&Axis], first: &[usize], second: &[usize], id: &str) {
        let Some(k) = (0..axes.len()).find(|&k| first[k] != second[k]) else {
            return;
        };
        let text = |i: usize| {
            let v = &axes[k].values[i].0;
            let sp = v.value.span();
            v.origin
                .text
                .get(sp.start..sp.end)
                .unwrap_or("")
                .to_string()
        };
        let (a, b) = (text(first[k]), text(second[k]));
        let v = &axes[k].values[second[k]].0;
        let origin = v.origin.clone();
        let span = v.value.span();
        self.err(
            &origin,
            span,
            format!(
                "the values {a} and {b} of '{}' both make the run id `{id}`: the two runs would \
                 share one folder",
                axes[k].key
            ),
        )
        .hint = Some(
            "sweep values that differ in more than spaces and `/` (an id drops spaces and writes \
             `/` as `_`)"
                .into(),
        );
    }

    fn check_duplicate_keys(&mut self, block: &ast::Block) {
        for (i, e) in block.entries.iter().enumerate() {
            if block.entries[..i].iter().any(|f| f.key.name == e.key.name) {
                self.err_main(
                    e.key.span,
                    format!("'{}' is set twice in this block", e.key.name),
                )
                .hint = Some("keep one of the two lines".into());
            }
        }
    }

    fn override_value(&mut self, label: &str, text: &str) -> Option<Val> {
        match parse_override_value(label, text) {
            Ok(value) => Some(Val {
                value,
                origin: Rc::new(Origin {
                    file: label.to_string(),
                    text: text.to_string(),
                }),
            }),
            Err(d) => {
                self.errors.push(d);
                None
            }
        }
    }

    /// Whether `key` may be swept or overridden; reports why not.
    fn sweepable(
        &mut self,
        key: &str,
        lets: &[String],
        generated: bool,
        origin: &Rc<Origin>,
        span: Span,
    ) -> bool {
        if lets.iter().any(|l| l == key) || MATERIAL_KEYS.contains(&key) {
            return true;
        }
        if SAMPLE_KEYS.contains(&key) {
            if generated {
                return true;
            }
            self.err(
                origin,
                span,
                format!(
                    "'{key}' is a key of a generated sample, and this sample is read from a file"
                ),
            );
            return false;
        }
        let known: Vec<&str> = lets
            .iter()
            .map(String::as_str)
            .chain(SAMPLE_KEYS.iter().copied())
            .chain(MATERIAL_KEYS.iter().copied())
            .collect();
        let suggestion = closest(key, known.iter().copied());
        self.err(
            origin,
            span,
            format!("'{key}' is not a key that can be swept or set"),
        );
        self.hint(match suggestion {
            Some(s) => format!("did you mean '{s}'? A sweep key names a sample or material key or a 'let' variable"),
            None => "a sweep key names a sample or material key (particles, phi0, seed, friction, kn, …) or a 'let' variable".into(),
        });
        false
    }

    fn axis(
        &mut self,
        key: &str,
        key_span: Span,
        value: &Value,
        origin: &Rc<Origin>,
    ) -> Option<Axis> {
        let mk = |s: Scalar, text: String| {
            (
                Val {
                    value: Value::Scalar(s),
                    origin: origin.clone(),
                },
                text,
            )
        };
        let values: Vec<(Val, String)> = match value {
            Value::List { items, span } => {
                if items.is_empty() {
                    self.err(
                        origin,
                        *span,
                        format!("the sweep over '{key}' has no values"),
                    );
                    return None;
                }
                items
                    .iter()
                    .map(|s| mk(s.clone(), self.text(origin, s.span())))
                    .collect()
            }
            Value::Range { start, end, span } => {
                if end < start {
                    self.err(origin, *span, format!("the range {start}..{end} is empty"))
                        .hint = Some("ranges are inclusive and increasing, e.g. '1..4'".into());
                    return None;
                }
                if end.saturating_sub(*start) >= 10_000 {
                    self.err(
                        origin,
                        *span,
                        "a range of more than 10000 values is not a sweep a person means",
                    );
                    return None;
                }
                (*start..=*end)
                    .map(|i| {
                        let q = ast::Quantity {
                            number: i.to_string(),
                            pi: false,
                            unit: None,
                            span: *span,
                        };
                        mk(Scalar::Quantity(q), i.to_string())
                    })
                    .collect()
            }
            Value::Scalar(s) => vec![mk(s.clone(), self.text(origin, s.span()))],
            other => vec![(
                Val {
                    value: other.clone(),
                    origin: origin.clone(),
                },
                self.text(origin, other.span()),
            )],
        };
        Some(Axis {
            key: key.to_string(),
            key_span,
            origin: origin.clone(),
            values,
        })
    }

    fn producer(
        &mut self,
        file: &ast::Str,
        label: &ast::Str,
        stack: &mut Vec<PathBuf>,
    ) -> Option<(Dependency, ProducerRuns)> {
        let path = join_clean(&self.dir, &file.value);
        let shown = path.display().to_string();
        let canonical = path.canonicalize().unwrap_or_else(|_| path.clone());
        let max = crate::lang::parse::MAX_SOURCE_BYTES as u64;
        let source = match crate::lang::input_file::read_text(&path, max, "a .jam file") {
            Ok(s) => s,
            Err(e) => {
                self.err_main(
                    file.span,
                    format!(
                        "cannot read the experiment '{shown}': {}",
                        e.trim_start_matches(&format!("cannot read {shown}: "))
                    ),
                )
                .hint = Some("the path is relative to this .jam file".into());
                return None;
            }
        };
        if stack.contains(&canonical) {
            self.err_main(
                file.span,
                "experiments that start from each other's saves form a cycle",
            )
            .hint = Some(
                "an experiment cannot start from its own save, directly or through others".into(),
            );
            return None;
        }
        if stack.len() >= MAX_DEPENDENCY_DEPTH {
            self.err_main(
                file.span,
                format!(
                    "this chain of 'sample from' experiments is more than \
                     {MAX_DEPENDENCY_DEPTH} deep, the most jam follows"
                ),
            )
            .hint = Some("start a deep chain from a LAMMPS data file or a shorter chain".into());
            return None;
        }
        stack.push(canonical);
        let compiled = compile_inner(&source, &path, &Overrides::default(), stack);
        stack.pop();
        let (_program, runs) = match compiled {
            Ok(x) => x,
            Err(ds) => {
                let first = ds
                    .first()
                    .map(|d| format!(" ({}:{}:{}: {})", d.file, d.line, d.column, d.message))
                    .unwrap_or_default();
                self.err_main(
                    file.span,
                    format!("the experiment '{shown}' does not compile{first}"),
                )
                .hint = Some(format!("run 'jam check {shown}'"));
                return None;
            }
        };
        let labels: Vec<&String> = runs
            .first()
            .map(|(_, s)| s.keys().collect())
            .unwrap_or_default();
        if !runs.iter().all(|(_, s)| s.contains_key(&label.value)) {
            let mut labels: Vec<&str> = labels.iter().map(|s| s.as_str()).collect();
            labels.sort();
            self.err_main(
                label.span,
                format!("the experiment '{shown}' has no 'save \"{}\"'", label.value),
            )
            .hint = Some(if labels.is_empty() {
                format!(
                    "'{shown}' saves nothing: add 'save \"{}\"' to its path",
                    label.value
                )
            } else {
                let s = closest(&label.value, labels.iter().copied());
                let list = labels
                    .iter()
                    .map(|l| format!("\"{l}\""))
                    .collect::<Vec<_>>()
                    .join(", ");
                match s {
                    Some(s) => format!("did you mean \"{s}\"? it saves {list}"),
                    None => format!("it saves {list}"),
                }
            });
            return None;
        }
        Some((
            Dependency {
                file: shown,
                save_label: label.value.clone(),
                run_id: String::new(),
            },
            runs,
        ))
    }

    // ------------------------------------------------------------ values

    /// Follows `$name` references to a value.
    fn resolve(&mut self, env: &Env, val: &Val) -> Option<Val> {
        let mut cur = val.clone();
        let mut names: Vec<String> = Vec::new();
        for _ in 0..MAX_REF_DEPTH {
            let Value::Scalar(Scalar::Ref(r)) = &cur.value else {
                return Some(cur);
            };
            if names.contains(&r.name) {
                break;
            }
            names.push(r.name.clone());
            match env.vars.get(&r.name) {
                Some(v) => cur = v.clone(),
                None => {
                    let suggestion = closest(&r.name, env.vars.keys().map(String::as_str));
                    let origin = cur.origin.clone();
                    self.err(&origin, r.span, format!("'${}' is not defined", r.name));
                    self.hint(match suggestion {
                        Some(s) => format!("did you mean '${s}'?"),
                        None => format!("define it with 'let {} = …' or sweep it", r.name),
                    });
                    return None;
                }
            }
        }
        let origin = val.origin.clone();
        let msg = if names.len() >= MAX_REF_DEPTH {
            format!(
                "this '$' reference goes through more than {MAX_REF_DEPTH} variables (${}); \
                 that is the most jam follows",
                names.join(" → $")
            )
        } else {
            format!(
                "these '$' references refer to each other in a circle (${})",
                names.join(" → $")
            )
        };
        self.err(&origin, val.value.span(), msg);
        None
    }

    fn resolve_scalar(&mut self, env: &Env, s: &Scalar, origin: &Rc<Origin>) -> Option<Sv> {
        let v = self.resolve(
            env,
            &Val {
                value: Value::Scalar(s.clone()),
                origin: origin.clone(),
            },
        )?;
        match v.value {
            Value::Scalar(scalar) => Some(Sv {
                scalar,
                origin: v.origin,
            }),
            other => {
                self.err(
                    &v.origin,
                    other.span(),
                    "expected a single value here, not a list or a call",
                );
                None
            }
        }
    }

    /// A number in SI for `key`, checked against what the key expects.
    fn number(&mut self, key: &str, sv: &Sv, expect: Expect) -> Option<f64> {
        let origin = sv.origin.clone();
        let span = sv.scalar.span();
        let q = match &sv.scalar {
            Scalar::Quantity(q) => q,
            Scalar::Str(_) => {
                self.err(
                    &origin,
                    span,
                    format!(
                        "'{key}' expects {} such as '{}', not a string",
                        expect.dims[0].describe(),
                        expect.example
                    ),
                );
                return None;
            }
            Scalar::Ref(_) => unreachable!("resolved"),
        };
        let unit = q.unit.as_ref().map(|u| u.name.as_str());
        let (v, dim) = match units::to_si(&q.number, q.pi, unit) {
            Ok(x) => x,
            Err(msg) => {
                let uspan = match &q.unit {
                    Some(u) if msg.starts_with("unknown unit") => u.span,
                    _ => span,
                };
                self.err(&origin, uspan, format!("{msg} in '{key}'"));
                let hint = if unit == Some("pi") {
                    Some(format!(
                        "π is written right after its number, without a space: '{}pi'",
                        q.number
                    ))
                } else {
                    unit.filter(|u| units::lookup(u).is_none())
                        .and_then(units::suggest)
                        .map(|s| format!("did you mean '{s}'?"))
                };
                let all: Vec<String> = expect
                    .dims
                    .iter()
                    .flat_map(|d| d.unit_names())
                    .map(String::from)
                    .collect();
                let units_text = if all.is_empty() {
                    String::new()
                } else {
                    format!("'{key}' takes {}", all.join(", "))
                };
                self.hint(match hint {
                    Some(h) => format!("{h}; {units_text}"),
                    None => units_text,
                });
                return None;
            }
        };
        let expected_units = || {
            let mut names: Vec<&str> = expect.dims.iter().flat_map(|d| d.unit_names()).collect();
            if expect.bare_ok && !expect.dims.contains(&Dimension::Dimensionless) {
                names.push("a bare number");
            }
            names.join(", ")
        };
        if unit.is_none() && !expect.bare_ok {
            self.err(
                &origin,
                span,
                format!(
                    "'{key}' needs a unit: {} such as '{}'",
                    expect.dims[0].describe(),
                    expect.example
                ),
            )
            .hint = Some(format!("units of '{key}': {}", expected_units()));
            return None;
        }
        let ok = unit.is_none() || expect.dims.contains(&dim);
        if !ok {
            let u = unit.unwrap_or("");
            let uspan = q.unit.as_ref().map_or(span, |u| u.span);
            let what = expect
                .dims
                .iter()
                .map(|d| d.describe())
                .collect::<Vec<_>>()
                .join(" or ");
            self.err(
                &origin,
                uspan,
                if dim == Dimension::Dimensionless {
                    format!("'{key}' expects {what}, but '{u}' makes a plain number")
                } else {
                    format!(
                        "'{key}' expects {what}, but '{u}' is a unit of {}",
                        dim.describe()
                            .trim_start_matches("a ")
                            .trim_start_matches("an ")
                    )
                },
            )
            .hint = Some(format!("units of '{key}': {}", expected_units()));
            return None;
        }
        Some(v)
    }

    fn number_of(
        &mut self,
        env: &Env,
        key: &str,
        val: &Val,
        expect: Expect,
    ) -> Option<(f64, Dimension, Sv)> {
        let v = self.resolve(env, val)?;
        let Value::Scalar(s) = &v.value else {
            self.err(
                &v.origin,
                v.value.span(),
                format!(
                    "'{key}' expects a single value such as '{}'",
                    expect.example
                ),
            );
            return None;
        };
        let sv = Sv {
            scalar: s.clone(),
            origin: v.origin.clone(),
        };
        let x = self.number(key, &sv, expect)?;
        let dim = match &sv.scalar {
            Scalar::Quantity(q) => q
                .unit
                .as_ref()
                .and_then(|u| units::lookup(&u.name))
                .map_or(Dimension::Dimensionless, |u| u.dimension),
            _ => Dimension::Dimensionless,
        };
        Some((x, dim, sv))
    }

    fn scalar_number(
        &mut self,
        env: &Env,
        key: &str,
        s: &Scalar,
        origin: &Rc<Origin>,
        expect: Expect,
    ) -> Option<(f64, Sv)> {
        let sv = self.resolve_scalar(env, s, origin)?;
        let x = self.number(key, &sv, expect)?;
        Some((x, sv))
    }

    /// Reports `value` outside a range at the value's span.
    /// A further percolation threshold `k`: refused when one before it names the same columns
    /// (`1` and `1.0`) or when there are already [`MAX_PERCOLATION_KS`].
    fn percolation_k_fits(&mut self, before: &[f64], k: f64, sv: &Sv) -> Option<()> {
        let column = |k: f64| crate::output::series::percolation_columns(k)[0].clone();
        let why = if before.iter().any(|&b| column(b) == column(k)) {
            format!(
                "the percolation threshold k = {k} is given twice (column {})",
                column(k)
            )
        } else if before.len() >= MAX_PERCOLATION_KS {
            format!("at most {MAX_PERCOLATION_KS} percolation thresholds may be given")
        } else {
            return Some(());
        };
        let origin = sv.origin.clone();
        self.err(&origin, sv.scalar.span(), why).hint =
            Some("give each k once, e.g. 'percolation = [1, 1.5, 2.2]'".into());
        None
    }

    fn range_err(&mut self, key: &str, sv: &Sv, value: f64, what: &str) {
        let origin = sv.origin.clone();
        self.err(
            &origin,
            sv.scalar.span(),
            format!("'{key}' must be {what}, but is {value}"),
        );
    }

    fn integer(&mut self, key: &str, sv: &Sv, v: f64, min: f64, max: f64) -> Option<u64> {
        if v.fract() != 0.0 || v < min || v > max {
            self.range_err(key, sv, v, &format!("a whole number from {min} to {max:e}"));
            return None;
        }
        Some(v as u64)
    }

    /// The value of `key` in a block, with overrides applied.
    fn key_value(&self, env: &Env, block: Option<&ast::Block>, key: &str) -> Option<Val> {
        if let Some(v) = env.keys.get(key) {
            return Some(v.clone());
        }
        block
            .and_then(|b| b.entries.iter().find(|e| e.key.name == key))
            .map(|e| Val {
                value: e.value.clone(),
                origin: self.main.clone(),
            })
    }

    fn unknown_keys(&mut self, block: &ast::Block, known: &[&str], what: &str) {
        for e in &block.entries {
            if !known.contains(&e.key.name.as_str()) {
                let s = closest(&e.key.name, known.iter().copied());
                self.err_main(e.key.span, format!("'{}' is not a {what} key", e.key.name));
                self.hint(match s {
                    Some(s) => format!("did you mean '{s}'?"),
                    None => format!("{what} keys: {}", known.join(", ")),
                });
            }
        }
    }

    // ------------------------------------------------------------ one run

    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        env: &Env,
        it: &Items,
        sample_src: &ast::SampleSource,
        statements: &[ast::Statement],
        id: String,
        depends_on: Option<Dependency>,
        start_phi: Option<f64>,
    ) -> Option<(Run, Saves)> {
        let (sample, phi0) = self.sample(env, sample_src, start_phi)?;
        let material = self.material(env, it.material)?;
        let record = self.record(env, it.record)?;
        let dump = match it.dump {
            Some(d) => Some(self.dump(env, d)?),
            None => None,
        };
        let detect = self.detect(env, it.detect)?;
        self.time_step = self.check_time_step(env, it, &sample, &material);
        let mut stages = Vec::new();
        let mut saves = Saves::new();
        let mut phi = phi0;
        for st in statements {
            let before = self.errors.len();
            let stage = self.stage(env, st, &mut phi, &mut saves);
            if let Some(stage) = stage {
                if self.errors.len() == before {
                    stages.push(stage);
                }
            }
        }
        if let Some((_, dt_s)) = self.time_step.take() {
            self.check_strain_per_step(env, it, &stages, dt_s);
        }
        self.check_fire_friction(statements, &stages, material.friction);
        if let (RecordRule::Cycles { .. }, Some(decl)) = (record, it.record) {
            if !stages.iter().any(|s| s.kind == StageKind::Cyclic) {
                self.err_main(decl.span, "'record every … cycles' counts load cycles, but no stage of the path is cyclic")
                    .hint = Some("record every … steps, phi, strain or a time instead".into());
            }
        }
        if let (
            Some(DumpRule {
                every: RecordRule::Cycles { .. },
                ..
            }),
            Some(decl),
        ) = (&dump, it.dump)
        {
            if !stages.iter().any(|s| s.kind == StageKind::Cyclic) {
                self.err_main(
                    decl.span,
                    "'dump every … cycles' counts load cycles, but no stage of the path is cyclic",
                )
                .hint = Some("dump every … steps, phi, strain or a time instead".into());
            }
        }
        if statements.is_empty() {
            if let Some((_, span)) = it.path {
                self.err_main(span, "the path is empty").hint =
                    Some("add a statement such as 'compress rate 5/s until jammed;'".into());
            }
        }
        Some((
            Run {
                id,
                sample,
                material,
                stages,
                record,
                dump,
                detect,
                depends_on,
            },
            saves,
        ))
    }

    /// The engine's time-step rule where it can be known before the run (a generated sample):
    /// `t_c = sqrt(m_min / k_n)` must be a usable number and a fixed `Δt` at most
    /// [`time_step::MAX_TIME_STEP_FRACTION`] of it. Returns `(m_min, Δt)`.
    fn check_time_step(
        &mut self,
        env: &Env,
        it: &Items,
        sample: &SampleSpec,
        m: &MaterialSpec,
    ) -> Option<(f64, f64)> {
        let m_min_kg = time_step::min_mass_kg(sample, m)?;
        let t_c_s = (m_min_kg / m.kn_n_per_m).sqrt();
        if !(t_c_s.is_finite() && t_c_s > 0.0 && m.kn_n_per_m >= f64::MIN_POSITIVE) {
            self.err_at_key(
                env,
                it.material,
                "kn",
                format!(
                    "kn = {:e} N/m with the lightest sphere ({m_min_kg:.3e} kg) gives no usable \
                 time step (sqrt(m_min/kn) = {t_c_s:e} s)",
                    m.kn_n_per_m
                ),
            )
            .hint = Some("a contact stiffness is typically 1e4 to 1e9 N/m".into());
            return None;
        }
        let dt_s = time_step::time_step_s(m.timestep, t_c_s);
        let bound_s = time_step::MAX_TIME_STEP_FRACTION * t_c_s;
        if dt_s > bound_s {
            self.err_at_key(
                env,
                it.material,
                "timestep",
                format!(
                    "the time step {dt_s:.4e} s exceeds {} sqrt(m_min/kn) = {bound_s:.4e} s, \
                 which the integration does not resolve",
                    time_step::MAX_TIME_STEP_FRACTION
                ),
            )
            .hint = Some("use 'timestep = auto 0.2', a softer kn or density scaling".into());
            return None;
        }
        Some((m_min_kg, dt_s))
    }

    /// The strain a rate-controlled stage applies per step, `rate × Δt`, must stay below
    /// [`time_step::MAX_STRAIN_PER_STEP`]; reported at `kn`, which sets Δt.
    fn check_strain_per_step(&mut self, env: &Env, it: &Items, stages: &[Stage], dt_s: f64) {
        let Some((k, rate)) = time_step::fastest_rate_per_s(stages) else {
            return;
        };
        let strain = rate * dt_s;
        if strain.is_finite() && strain <= time_step::MAX_STRAIN_PER_STEP {
            return;
        }
        self.err_at_key(
            env,
            it.material,
            "kn",
            format!(
                "the time step {dt_s:.4e} s makes stage {k} ({} at {rate} /s) strain the cell by \
             {strain:.3e} per step, above {} (the contacts are not resolved)",
                stages[k].kind.name(),
                time_step::MAX_STRAIN_PER_STEP
            ),
        )
        .hint = Some("stiffen kn (typically 1e4 to 1e9 N/m) or lower the rate".into());
    }

    /// An error at the value of `key` of `block` (or at the block when the key has its
    /// default).
    fn err_at_key(
        &mut self,
        env: &Env,
        block: Option<&ast::Block>,
        key: &str,
        msg: String,
    ) -> &mut Diagnostic {
        match self.key_value(env, block, key) {
            Some(v) => {
                let origin = v.origin.clone();
                self.err(&origin, v.value.span(), msg)
            }
            None => self.err_main(block.map_or(Span::default(), |b| b.span), msg),
        }
    }

    fn sample(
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
            ast::SampleSource::Generate(block) => {
                self.unknown_keys(block, SAMPLE_KEYS, "sample");
                let b = Some(block);
                let missing = |c: &mut Self, key: &str, example: &str| {
                    c.err_main(block.span, format!("the sample does not say '{key}'"))
                        .hint = Some(format!("add '{key} = {example}'"));
                };
                let particles = match self.key_value(env, b, "particles") {
                    Some(v) => {
                        let (x, _, sv) = self.number_of(env, "particles", &v, DIMLESS)?;
                        self.integer("particles", &sv, x, 2.0, 1e8)?
                    }
                    None => {
                        missing(self, "particles", "2000");
                        return None;
                    }
                };
                let psd = match self.key_value(env, b, "psd") {
                    Some(v) => self.psd(env, &v)?,
                    None => {
                        missing(self, "psd", "mono(0.2 mm)");
                        return None;
                    }
                };
                let density = match self.key_value(env, b, "density") {
                    Some(v) => {
                        let (x, _, sv) = self.number_of(env, "density", &v, DENSITY)?;
                        if x <= 0.0 {
                            self.range_err("density", &sv, x, "positive");
                            return None;
                        }
                        x
                    }
                    None => 2650.0,
                };
                let phi0 = match self.key_value(env, b, "phi0") {
                    Some(v) => {
                        let (x, _, sv) = self.number_of(env, "phi0", &v, DIMLESS)?;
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
                        x
                    }
                    None => {
                        missing(self, "phi0", "0.5");
                        return None;
                    }
                };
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
        }
    }

    fn psd(&mut self, env: &Env, val: &Val) -> Option<Psd> {
        let v = self.resolve(env, val)?;
        let origin = v.origin.clone();
        let forms = "mono(d), uniform(dmin, dmax), bidisperse(d_small, d_large, fraction_small), lognormal(median, sigma) or table \"file.csv\"";
        match &v.value {
            Value::Call { name, args, span } => {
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
                            &origin,
                            name.span,
                            format!("unknown size distribution '{other}'"),
                        );
                        self.hint(match s {
                            Some(s) => format!("did you mean '{s}'? psd is {forms}"),
                            None => format!("psd is {forms}"),
                        });
                        return None;
                    }
                };
                if args.len() != arity {
                    self.err(
                        &origin,
                        *span,
                        format!(
                            "'{}' takes {arity} value(s), {} given",
                            name.name,
                            args.len()
                        ),
                    )
                    .hint = Some(format!("psd is {forms}"));
                    return None;
                }
                let mut lengths = Vec::new();
                for (i, a) in args.iter().enumerate() {
                    let lognormal_sigma = name.name == "lognormal" && i == 1;
                    let bidisperse_fraction = name.name == "bidisperse" && i == 2;
                    let expect = if lognormal_sigma || bidisperse_fraction {
                        DIMLESS
                    } else {
                        LENGTH
                    };
                    let (x, sv) = self.scalar_number(env, "psd", a, &origin, expect)?;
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
                    lengths.push(x);
                }
                Some(match name.name.as_str() {
                    "mono" => Psd::Mono { d_m: lengths[0] },
                    "uniform" => {
                        if lengths[0] > lengths[1] {
                            self.err(&origin, *span, "uniform(dmin, dmax) needs dmin ≤ dmax");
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
            Value::Tagged { terms, span } if terms.len() == 1 && terms[0].tag.name == "table" => {
                let Scalar::Str(s) = &terms[0].value else {
                    self.err(
                        &origin,
                        *span,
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
                        self.err(&origin, s.span, msg).hint = Some("the path is relative to this .jam file; the table has a header 'diameter_mm,percent_passing_by_mass' and one row per sieve".into());
                        None
                    }
                }
            }
            other => {
                self.err(&origin, other.span(), "psd expects a size distribution")
                    .hint = Some(format!("psd is {forms}"));
                None
            }
        }
    }

    fn material(&mut self, env: &Env, block: Option<&ast::Block>) -> Option<MaterialSpec> {
        if let Some(b) = block {
            self.unknown_keys(b, MATERIAL_KEYS, "material");
        }
        let kn = match self.key_value(env, block, "kn") {
            Some(v) => self.positive(env, "kn", &v, STIFFNESS)?,
            None => {
                let span = block.map_or(Span::default(), |b| b.span);
                self.err_main(span, "the material does not say 'kn'").hint =
                    Some("add 'kn = 1e8 N/m' (the normal contact stiffness)".into());
                return None;
            }
        };
        let ks = match self.key_value(env, block, "ks") {
            Some(v) => self.positive(env, "ks", &v, STIFFNESS)?,
            None => kn,
        };
        let friction = match self.key_value(env, block, "friction") {
            Some(v) => self.friction(env, &v)?,
            None => 0.0,
        };
        let damping = match self.key_value(env, block, "damping") {
            Some(v) => self.damping(env, &v)?,
            None => Damping {
                local: 0.1,
                viscous: 0.0,
                background: 0.0,
            },
        };
        let timestep = match self.key_value(env, block, "timestep") {
            Some(v) => self.timestep(env, &v)?,
            None => Timestep::Auto { fraction: 0.2 },
        };
        let density_scale = match self.key_value(env, block, "density_scale") {
            Some(v) => self.positive(env, "density_scale", &v, DIMLESS)?,
            None => 1.0,
        };
        let max_overlap = match self.key_value(env, block, "max_overlap") {
            Some(v) => Some(self.max_overlap(env, &v)?),
            None => None,
        };
        Some(MaterialSpec {
            kn_n_per_m: kn,
            ks_n_per_m: ks,
            friction,
            damping,
            timestep,
            density_scale,
            max_overlap,
        })
    }

    /// `max_overlap = 10 %`: the strict overlap guard, a fraction of the smaller radius up to
    /// the engine's runaway bound.
    fn max_overlap(&mut self, env: &Env, v: &Val) -> Option<f64> {
        let (x, _, sv) = self.number_of(env, "max_overlap", v, DIMLESS)?;
        let bound = crate::engine::stability::RUNAWAY_OVERLAP_RATIO;
        if !(x > 0.0 && x <= bound) {
            let what = format!(
                "a fraction of the smaller radius in (0, {} %], e.g. 10 %",
                100.0 * bound
            );
            self.range_err("max_overlap", &sv, x, &what);
            return None;
        }
        Some(x)
    }

    fn positive(&mut self, env: &Env, key: &str, v: &Val, expect: Expect) -> Option<f64> {
        let (x, _, sv) = self.number_of(env, key, v, expect)?;
        if x <= 0.0 {
            self.range_err(key, &sv, x, "positive");
            return None;
        }
        Some(x)
    }

    fn friction(&mut self, env: &Env, v: &Val) -> Option<f64> {
        let (x, _, sv) = self.number_of(env, "friction", v, DIMLESS)?;
        if x < 0.0 {
            self.range_err("friction", &sv, x, "zero or positive");
            return None;
        }
        Some(x)
    }

    fn damping(&mut self, env: &Env, val: &Val) -> Option<Damping> {
        let v = self.resolve(env, val)?;
        let origin = v.origin.clone();
        let mut d = Damping {
            local: 0.0,
            viscous: 0.0,
            background: 0.0,
        };
        let terms: Vec<(Option<ast::Ident>, Scalar)> = match &v.value {
            Value::Tagged { terms, .. } => terms
                .iter()
                .map(|t| (Some(t.tag.clone()), t.value.clone()))
                .collect(),
            Value::Scalar(s) => vec![(None, s.clone())],
            other => {
                self.err(
                    &origin,
                    other.span(),
                    "damping expects terms such as 'local 0.1' or 'local 0.1, background 0.01'",
                );
                return None;
            }
        };
        for (tag, s) in terms {
            let (x, sv) = self.scalar_number(env, "damping", &s, &origin, DIMLESS)?;
            if !(0.0..1.0).contains(&x) {
                self.range_err("damping", &sv, x, "in [0, 1)");
                return None;
            }
            let name = tag.as_ref().map_or("local", |t| t.name.as_str());
            let slot = match name {
                "local" => &mut d.local,
                "viscous" => &mut d.viscous,
                "background" => &mut d.background,
                other => {
                    let s = closest(other, ["local", "viscous", "background"]);
                    let span = tag.as_ref().map_or(sv.scalar.span(), |t| t.span);
                    self.err(&origin, span, format!("unknown damping term '{other}'"));
                    self.hint(match s {
                        Some(s) => format!(
                            "did you mean '{s}'? damping terms are local, viscous and background"
                        ),
                        None => "damping terms are local, viscous and background".into(),
                    });
                    return None;
                }
            };
            *slot = x;
        }
        Some(d)
    }

    fn timestep(&mut self, env: &Env, val: &Val) -> Option<Timestep> {
        let v = self.resolve(env, val)?;
        let origin = v.origin.clone();
        match &v.value {
            Value::Word(w) if w.name == "auto" => Some(Timestep::Auto { fraction: 0.2 }),
            Value::Tagged { terms, .. } if terms.len() == 1 && terms[0].tag.name == "auto" => {
                let (x, sv) =
                    self.scalar_number(env, "timestep", &terms[0].value, &origin, DIMLESS)?;
                if !(x > 0.0 && x <= time_step::MAX_TIME_STEP_FRACTION) {
                    let what = format!(
                        "a fraction of the critical time step in (0, {}]",
                        time_step::MAX_TIME_STEP_FRACTION
                    );
                    self.range_err("timestep", &sv, x, &what);
                    return None;
                }
                Some(Timestep::Auto { fraction: x })
            }
            Value::Scalar(s) => {
                let (x, sv) = self.scalar_number(env, "timestep", s, &origin, TIME)?;
                if x <= 0.0 {
                    self.range_err("timestep", &sv, x, "positive");
                    return None;
                }
                Some(Timestep::Fixed { seconds: x })
            }
            other => {
                self.err(&origin, other.span(), "timestep expects 'auto 0.2' (a fraction of the critical step) or a time such as '1e-9 s'");
                None
            }
        }
    }

    fn record(&mut self, env: &Env, decl: Option<&ast::RecordDecl>) -> Option<RecordRule> {
        let Some(d) = decl else {
            return Some(RecordRule::Steps { n: 1000 });
        };
        self.spacing(env, d, "record")
    }

    /// `dump every …`: the spacing as a record's, then the fields (none written: all).
    fn dump(&mut self, env: &Env, d: &ast::DumpDecl) -> Option<DumpRule> {
        let every = self.spacing(env, &d.every, "dump");
        let mut fields = Vec::new();
        for f in &d.fields {
            match DumpField::from_name(&f.name) {
                Some(x) if !fields.contains(&x) => fields.push(x),
                Some(_) => {
                    self.err_main(f.span, format!("'{}' is listed twice", f.name))
                        .hint = Some("name each field once".into());
                }
                None => {
                    let names = DumpField::ALL.map(DumpField::name);
                    let s = closest(&f.name, names);
                    self.err_main(f.span, format!("'{}' is not a dump field", f.name))
                        .hint = Some(match s {
                        Some(s) => {
                            format!("did you mean '{s}'? dump fields: {}", DumpField::names())
                        }
                        None => format!("dump fields: {}", DumpField::names()),
                    });
                }
            }
        }
        if d.fields.is_empty() {
            fields = DumpField::ALL.to_vec();
        }
        fields.sort();
        Some(DumpRule {
            every: every?,
            fields,
        })
    }

    /// The interval of `record every …` or `dump every …` (`what` names the statement).
    fn spacing(&mut self, env: &Env, d: &ast::RecordDecl, what: &str) -> Option<RecordRule> {
        let origin = self.main.clone();
        let sv = self.resolve_scalar(env, &d.every, &origin)?;
        let axis = d.axis.as_ref().map(|a| a.name.as_str());
        let rule = match axis {
            Some("phi") => RecordRule::Phi {
                dphi: self.number(what, &sv, DIMLESS)?,
            },
            Some("strain") => RecordRule::Strain {
                dstrain: self.number(what, &sv, DIMLESS)?,
            },
            Some("cycles") | Some("cycle") => RecordRule::Cycles {
                dcycles: self.number(what, &sv, DIMLESS)?,
            },
            Some(_) => {
                let x = self.number(what, &sv, DIMLESS)?;
                RecordRule::Steps {
                    n: self.integer(what, &sv, x, 1.0, 1e12)?,
                }
            }
            None => {
                let is_time = matches!(&sv.scalar, Scalar::Quantity(q) if q.unit.as_ref().is_some_and(|u| units::lookup(&u.name).is_some_and(|u| u.dimension == Dimension::Time)));
                if !is_time {
                    self.err(&origin, d.span, format!("the {what} interval does not say what it counts"))
                        .hint = Some("write 'every 200 steps', 'every 0.0005 phi', 'every 0.01 % strain', 'every 0.02 cycles' or 'every 1 ms'".into());
                    return None;
                }
                RecordRule::Time {
                    dt_s: self.number(what, &sv, TIME)?,
                }
            }
        };
        let x = match rule {
            RecordRule::Phi { dphi: x }
            | RecordRule::Strain { dstrain: x }
            | RecordRule::Cycles { dcycles: x }
            | RecordRule::Time { dt_s: x } => x,
            RecordRule::Steps { n } => n as f64,
        };
        if x <= 0.0 || (matches!(rule, RecordRule::Phi { .. }) && x >= 0.1) {
            self.range_err(what, &sv, x, "positive (and below 0.1 for phi)");
            return None;
        }
        Some(rule)
    }

    /// A dimensionless `detect` key: `Some(None)` when it is not set, `Some(Some(x))` when `ok`
    /// accepts its value, `None` (after a range error saying `expect`) when not.
    fn detect_number(
        &mut self,
        env: &Env,
        block: Option<&ast::Block>,
        key: &str,
        ok: impl Fn(f64) -> bool,
        expect: &str,
    ) -> Option<Option<f64>> {
        let Some(v) = self.key_value(env, block, key) else {
            return Some(None);
        };
        let (x, _, sv) = self.number_of(env, key, &v, DIMLESS)?;
        if !ok(x) {
            self.range_err(key, &sv, x, expect);
            return None;
        }
        Some(Some(x))
    }

    fn detect(&mut self, env: &Env, block: Option<&ast::Block>) -> Option<DetectSpec> {
        let mut d = DetectSpec::default();
        let Some(b) = block else {
            return Some(d);
        };
        let known: Vec<&str> = DETECT_KEYS.iter().copied().chain([RETIRED_W_TOL]).collect();
        self.unknown_keys(b, &known, "detect");
        if let Some(v) = self.key_value(env, block, "p_tol") {
            d.p_tol_pa = self.positive(env, "p_tol", &v, STRESS)?;
        }
        if let Some(v) = self.key_value(env, block, "q_tol") {
            d.q_tol_pa = self.positive(env, "q_tol", &v, STRESS)?;
        }
        if let Some(e) = b.entries.iter().find(|e| e.key.name == RETIRED_W_TOL) {
            self.err_main(
                e.key.span,
                "'w_tol' is retired: the W2 detectors now use the sign of W2, held over \
                 'w2_hold' of the stage coordinate, with 'w2_noise' setting which increments count",
            );
            self.hint("write for example 'w2_hold = 0.1 %' and 'w2_noise = 0.1' (or drop the line for the defaults)");
        }
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_hold",
            |x| x > 0.0 && x < 0.1,
            "above 0 and below 10 % (an extent of phi or strain, such as '0.1 %')",
        )? {
            d.w2_hold = x;
        }
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_hold_cycles",
            |x| x > 0.0 && x <= 1.0,
            "above 0 and at most 1 (a fraction of a load cycle)",
        )? {
            d.w2_hold_cycles = x;
        }
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_noise",
            |x| (0.0..1.0).contains(&x),
            "at least 0 and below 1 (a fraction of the stage's median stress increment)",
        )? {
            d.w2_noise = x;
        }
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_vanish",
            |x| x > 0.0 && x < 1.0,
            "between 0 and 1 (a fraction of the stage maximum of |W2|/|de|^2)",
        )? {
            d.w2_vanish_frac = x;
        }
        if let Some(v) = self.key_value(env, block, "persist") {
            let (x, _, sv) = self.number_of(env, "persist", &v, DIMLESS)?;
            d.persist = self.integer("persist", &sv, x, 1.0, 1e6)? as u32;
        }
        if let Some(v) = self.key_value(env, block, "percolation") {
            let v = self.resolve(env, &v)?;
            let items = match &v.value {
                Value::List { items, .. } => items.clone(),
                Value::Scalar(s) => vec![s.clone()],
                other => {
                    self.err(
                        &v.origin,
                        other.span(),
                        "percolation expects a list of k values such as '[1.0, 1.5, 2.2]'",
                    );
                    return None;
                }
            };
            d.percolation_k.clear();
            for s in &items {
                let (x, sv) = self.scalar_number(env, "percolation", s, &v.origin, DIMLESS)?;
                if x <= 0.0 {
                    self.range_err("percolation", &sv, x, "positive");
                    return None;
                }
                self.percolation_k_fits(&d.percolation_k, x, &sv)?;
                d.percolation_k.push(x);
            }
        }
        Some(d)
    }

    // ------------------------------------------------------------ stages

    fn source_span(&self, span: Span) -> SourceSpan {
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

    fn rate(
        &mut self,
        env: &Env,
        s: Option<&Scalar>,
        sign: f64,
        what: &str,
    ) -> Option<AxisControl> {
        let Some(s) = s else {
            return Some(AxisControl::StrainRate { rate_per_s: sign });
        };
        let origin = self.main.clone();
        let sv = self.resolve_scalar(env, s, &origin)?;
        let x = self.number("rate", &sv, RATE)?;
        if x <= 0.0 {
            self.range_err("rate", &sv, x, "positive");
            self.hint(format!("the direction is in the statement: '{what}'; use 'compress' or 'decompress' rather than a negative rate"));
            return None;
        }
        let is_velocity = matches!(&sv.scalar, Scalar::Quantity(q) if q.unit.as_ref().is_some_and(|u| units::lookup(&u.name).is_some_and(|u| u.dimension == Dimension::Velocity)));
        Some(if is_velocity {
            AxisControl::Velocity {
                velocity_m_per_s: sign * x,
            }
        } else {
            AxisControl::StrainRate {
                rate_per_s: sign * x,
            }
        })
    }

    fn strain_rate(&mut self, env: &Env, s: &Scalar) -> Option<f64> {
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, "rate", s, &origin, STRAIN_RATE)?;
        if x <= 0.0 {
            self.range_err("rate", &sv, x, "positive");
            return None;
        }
        Some(x)
    }

    /// The servo of a cyclic stage: its gain g (default [`DEFAULT_SERVO_GAIN`], in (0, 1]) and
    /// the cap on its axial strain rate (default [`CYCLIC_MAX_RATE_PER_S`]), each written once.
    fn cyclic_servo(
        &mut self,
        env: &Env,
        gain: &[Scalar],
        max_rate: &[Scalar],
    ) -> Option<(f64, f64)> {
        for (what, clauses) in [("gain", gain), ("max rate", max_rate)] {
            if let Some(again) = clauses.get(1) {
                self.err_main(again.span(), format!("`{what}` is written twice"))
                    .hint = Some(format!("keep one `{what}` clause"));
                return None;
            }
        }
        let g = match gain.first() {
            None => DEFAULT_SERVO_GAIN,
            Some(s) => {
                let origin = self.main.clone();
                let (g, sv) = self.scalar_number(env, "gain", s, &origin, DIMLESS)?;
                if !(g > 0.0 && g <= 1.0) {
                    self.range_err("gain", &sv, g, "in (0, 1]");
                    return None;
                }
                g
            }
        };
        let cap = match max_rate.first() {
            None => CYCLIC_MAX_RATE_PER_S,
            Some(s) => {
                let origin = self.main.clone();
                let (r, sv) = self.scalar_number(env, "max rate", s, &origin, STRAIN_RATE)?;
                if r <= 0.0 {
                    self.range_err("max rate", &sv, r, "positive");
                    return None;
                }
                r
            }
        };
        Some((g, cap))
    }

    fn stress(&mut self, env: &Env, key: &str, s: &Scalar) -> Option<f64> {
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, key, s, &origin, STRESS)?;
        if x <= 0.0 {
            self.range_err(key, &sv, x, "positive");
            return None;
        }
        Some(x)
    }

    fn stage(
        &mut self,
        env: &Env,
        st: &ast::Statement,
        phi: &mut Option<f64>,
        saves: &mut Saves,
    ) -> Option<Stage> {
        let mut stage = Stage {
            kind: StageKind::Relax,
            control: CellControl::fixed(),
            stop: None,
            max_bound: None,
            p_target_pa: None,
            material_change: None,
            save_label: None,
            fire: None,
            span: self.source_span(st.span),
        };
        let start_phi = *phi;
        match &st.kind {
            StatementKind::Compress { rate, stop } | StatementKind::Decompress { rate, stop } => {
                let compress = matches!(st.kind, StatementKind::Compress { .. });
                let (kind, sign, word) = if compress {
                    (StageKind::Compress, 1.0, "compress")
                } else {
                    (StageKind::Decompress, -1.0, "decompress")
                };
                stage.kind = kind;
                stage.control =
                    CellControl::isotropic(self.rate(env, rate.as_ref(), sign, word)?);
                let cond = self.stop(env, stop, kind, start_phi)?;
                let target = phi_target(&cond);
                let bound = match (target, start_phi) {
                    (Some(t), Some(s)) => 3.0 * (t / s).ln().abs(),
                    _ => eps_target(&cond, "eps_v_stage")
                        .map_or(GENERIC_MAX_EPS_V, |e| 3.0 * e.abs()),
                };
                stage.max_bound = Some(MaxBound {
                    quantity: "eps_v_stage".into(),
                    value: bound,
                    max_steps: MAX_STEPS,
                });
                *phi = only_phi_target(&cond);
                stage.stop = Some(cond);
            }
            StatementKind::Relax { stop, max } => {
                stage.kind = StageKind::Relax;
                stage.stop = Some(match stop {
                    Some(s) => self.stop(env, s, StageKind::Relax, start_phi)?,
                    None => StopCondition {
                        any: vec![
                            stage::StopAtom::Compare {
                                quantity: "unbalanced_force".into(),
                                op: Compare::Less,
                                value: RELAX_UNBALANCED_FORCE,
                                abs: false,
                            },
                            stage::StopAtom::Compare {
                                quantity: "coord_cr".into(),
                                op: Compare::Less,
                                value: 0.05,
                                abs: false,
                            },
                        ],
                    },
                });
                let default = MaxBound {
                    quantity: "steps_stage".into(),
                    value: RELAX_MAX_STEPS,
                    max_steps: MAX_STEPS,
                };
                stage.max_bound = Some(match max {
                    None => default,
                    Some(m) => self.written_max(env, m, default)?,
                });
            }
            StatementKind::Quench => stage.kind = StageKind::Quench,
            StatementKind::Consolidate { target, rate } => {
                stage.kind = StageKind::Consolidate;
                let p = match target.atoms.as_slice() {
                    [ast::StopAtom::Compare {
                        quantity,
                        abs: false,
                        op: CmpOp::Reach,
                        value,
                        ..
                    }] if quantity.name == "p" => self.stress(env, "p", value)?,
                    _ => {
                        self.err_main(target.span, "consolidate takes a mean stress target")
                            .hint = Some("write 'consolidate to p = 100 kPa'".into());
                        return None;
                    }
                };
                let cap = match rate {
                    Some(r) => self.strain_rate(env, r)?,
                    None => 1.0,
                };
                stage.control = CellControl::isotropic(AxisControl::StressServo {
                    target_pa: p,
                    max_rate_per_s: cap,
                });
                stage.p_target_pa = Some(p);
                stage.stop = Some(StopCondition {
                    any: vec![stage::StopAtom::Settled {
                        p_target_pa: p,
                        rel_tol: 0.01,
                        unbalanced_force_below: CONSOLIDATE_UNBALANCED_FORCE,
                    }],
                });
                stage.max_bound = Some(MaxBound {
                    quantity: "eps_v_stage".into(),
                    value: GENERIC_MAX_EPS_V,
                    max_steps: MAX_STEPS,
                });
                *phi = None;
            }
            StatementKind::Triaxial {
                extension,
                rate,
                lateral,
                stop,
            } => {
                stage.kind = StageKind::Triaxial;
                let r = self.strain_rate(env, rate)?;
                let axial = AxisControl::StrainRate {
                    rate_per_s: if *extension { -r } else { r },
                };
                let side = self.lateral(env, lateral)?;
                stage.control = CellControl {
                    axes: [side, side, axial],
                    shear_xz_rate_per_s: 0.0,
                };
                let constant_volume = matches!(lateral, Lateral::ConstantVolume(_));
                let kind_ctx = if constant_volume {
                    StageContext::ConstantVolume
                } else {
                    StageContext::Free
                };
                let cond = self.stop_ctx(
                    env,
                    stop,
                    StageKind::Triaxial,
                    start_phi,
                    kind_ctx,
                    Some(!extension),
                )?;
                let bound = eps_target(&cond, "eps_a_stage").map_or(0.5, |e| 3.0 * e.abs());
                stage.max_bound = Some(MaxBound {
                    quantity: "eps_a_stage".into(),
                    value: bound,
                    max_steps: MAX_STEPS,
                });
                stage.stop = Some(cond);
                if !constant_volume {
                    *phi = None;
                }
            }
            StatementKind::Cyclic {
                q,
                omega,
                gain,
                max_rate,
                lateral,
                stop,
            } => {
                let (gain, max_rate_per_s) = self.cyclic_servo(env, gain, max_rate)?;
                stage.kind = StageKind::Cyclic;
                let amplitude = self.stress(env, "q", q)?;
                let origin = self.main.clone();
                let (w, sv) = self.scalar_number(env, "omega", omega, &origin, OMEGA)?;
                if w <= 0.0 {
                    self.range_err("omega", &sv, w, "positive");
                    return None;
                }
                let side = match lateral {
                    Some(l) => self.lateral(env, l)?,
                    None => AxisControl::ConstantVolume,
                };
                let constant_volume = matches!(side, AxisControl::ConstantVolume);
                stage.control = CellControl {
                    axes: [
                        side,
                        side,
                        AxisControl::CyclicDeviator {
                            amplitude_pa: amplitude,
                            omega_rad_per_s: w,
                            gain,
                            max_rate_per_s,
                        },
                    ],
                    shear_xz_rate_per_s: 0.0,
                };
                let ctx = if constant_volume {
                    StageContext::ConstantVolume
                } else {
                    StageContext::Free
                };
                let cond = self.stop_ctx(env, stop, StageKind::Cyclic, start_phi, ctx, None)?;
                let bound = cond
                    .any
                    .iter()
                    .find_map(|a| match a {
                        stage::StopAtom::Reach { quantity, value }
                        | stage::StopAtom::Compare {
                            quantity, value, ..
                        } if quantity == "cycle" => Some(3.0 * value),
                        _ => None,
                    })
                    .unwrap_or(100.0);
                stage.max_bound = Some(MaxBound {
                    quantity: "cycle".into(),
                    value: bound,
                    max_steps: MAX_STEPS,
                });
                stage.stop = Some(cond);
                if !constant_volume {
                    *phi = None;
                }
            }
            StatementKind::Shear { plane, rate, stop } => {
                stage.kind = StageKind::Shear;
                if plane.name != "xz" {
                    self.err_main(plane.span, format!("simple shear in the '{}' plane is not available", plane.name))
                        .hint = Some("write 'shear simple xz' (velocity gradient ∂v_x/∂z; z is the axial direction)".into());
                    return None;
                }
                let r = self.strain_rate(env, rate)?;
                stage.control = CellControl {
                    axes: [AxisControl::Fixed; 3],
                    shear_xz_rate_per_s: r,
                };
                let cond = self.stop_ctx(
                    env,
                    stop,
                    StageKind::Shear,
                    start_phi,
                    StageContext::ConstantVolume,
                    None,
                )?;
                let bound = eps_target(&cond, "gamma_stage").map_or(1.0, |e| 3.0 * e.abs());
                stage.max_bound = Some(MaxBound {
                    quantity: "gamma_stage".into(),
                    value: bound,
                    max_steps: MAX_STEPS,
                });
                stage.stop = Some(cond);
            }
            StatementKind::Set(entry) => {
                stage.kind = StageKind::Set;
                let key = entry.key.name.as_str();
                let val = Val {
                    value: entry.value.clone(),
                    origin: self.main.clone(),
                };
                stage.material_change = Some(match key {
                    "friction" => MaterialChange::Friction {
                        value: self.friction(env, &val)?,
                    },
                    "kn" => MaterialChange::Kn {
                        n_per_m: self.set_kn(env, &val)?,
                    },
                    "ks" => MaterialChange::Ks {
                        n_per_m: self.positive(env, "ks", &val, STIFFNESS)?,
                    },
                    "damping" => MaterialChange::Damping {
                        damping: self.damping(env, &val)?,
                    },
                    other => {
                        let s = closest(other, SET_KEYS.iter().copied());
                        self.err_main(entry.key.span, format!("'set' cannot change '{other}'"));
                        self.hint(match s {
                            Some(s) => format!(
                                "did you mean '{s}'? 'set' changes friction, kn, ks or damping"
                            ),
                            None => "'set' changes friction, kn, ks or damping".into(),
                        });
                        return None;
                    }
                });
            }
            StatementKind::Save(label) => {
                stage.kind = StageKind::Save;
                if label.value.trim().is_empty() {
                    self.err_main(label.span, "a save label cannot be empty")
                        .hint = Some("write e.g. 'save \"phi_0.6164\"'".into());
                    return None;
                }
                if saves.contains_key(&label.value) {
                    self.err_main(
                        label.span,
                        format!("the label \"{}\" is saved twice", label.value),
                    )
                    .hint = Some("give each save its own label".into());
                    return None;
                }
                saves.insert(label.value.clone(), *phi);
                stage.save_label = Some(label.value.clone());
            }
            StatementKind::Minimize { ftol, repeated } => {
                stage.kind = StageKind::Minimize;
                self.fire_repeated(*repeated)?;
                stage.fire = Some(self.fire_spec(env, st, ftol.as_ref(), None)?);
            }
            StatementKind::FindPhiJ {
                p,
                tol,
                ftol,
                repeated,
            } => {
                stage.kind = StageKind::FindPhiJ;
                self.fire_repeated(*repeated)?;
                stage.fire = Some(self.fire_spec(env, st, ftol.as_ref(), Some((p, tol)))?);
                *phi = None;
            }
        }
        if let (Some(m), Some(default)) = (&st.max, stage.max_bound.clone()) {
            stage.max_bound = Some(self.written_max(env, m, default)?);
        }
        Some(stage)
    }

    /// The FIRE settings of `minimize` (`find` `None`) or `find phi_J` (its `p` and `tol`):
    /// positive dimensionless numbers, defaults from the engine, and a bound in steps only.
    fn fire_spec(
        &mut self,
        env: &Env,
        st: &ast::Statement,
        ftol: Option<&Scalar>,
        find: Option<(&Option<Scalar>, &Option<Scalar>)>,
    ) -> Option<FireSpec> {
        use crate::engine::{fire, phi_j};
        let max_steps = match &st.max {
            None => fire::DEFAULT_MAX_STEPS,
            Some((s, true)) => {
                let origin = self.main.clone();
                let sv = self.resolve_scalar(env, s, &origin)?;
                let x = self.number("max", &sv, DIMLESS)?;
                self.integer("max", &sv, x, 1.0, MAX_STEPS as f64)?
            }
            Some((s, false)) => {
                self.err_main(
                    s.span(),
                    "a minimisation is bounded in FIRE steps, not in time",
                )
                .hint = Some("write 'max 100000 steps'".into());
                return None;
            }
        };
        let mut spec = FireSpec {
            ftol: self.fire_number(env, "ftol", ftol, fire::DEFAULT_FTOL)?,
            max_steps,
            p_target: None,
            phi_tol: None,
        };
        if let Some((p, tol)) = find {
            spec.p_target =
                Some(self.fire_number(env, "p", p.as_ref(), phi_j::DEFAULT_P_TARGET)?);
            let t = self.fire_number(env, "tol", tol.as_ref(), phi_j::DEFAULT_TOL)?;
            if t >= phi_j::FIRST_STEP {
                let sv = tol.as_ref().map(|s| s.span()).unwrap_or(st.keyword);
                self.err_main(
                    sv,
                    format!(
                        "'tol' must be below the first step δφ = {}",
                        phi_j::FIRST_STEP
                    ),
                )
                .hint = Some("write e.g. 'tol = 1e-6'".into());
                return None;
            }
            spec.phi_tol = Some(t);
        }
        Some(spec)
    }

    /// A setting of `minimize` or `find phi_J` written twice: an error at the second.
    fn fire_repeated(&mut self, repeated: Option<Span>) -> Option<()> {
        let Some(span) = repeated else {
            return Some(());
        };
        self.err_main(span, "this setting is written twice in the statement")
            .hint = Some("keep one 'p = …', 'tol = …' and 'ftol = …' each".into());
        None
    }

    /// A positive dimensionless setting of `minimize` or `find phi_J`, or its default.
    fn fire_number(
        &mut self,
        env: &Env,
        key: &str,
        s: Option<&Scalar>,
        default: f64,
    ) -> Option<f64> {
        let Some(s) = s else {
            return Some(default);
        };
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, key, s, &origin, DIMLESS)?;
        if !(x.is_finite() && x > 0.0) {
            self.range_err(key, &sv, x, "positive");
            if key == "p" {
                self.hint("p is the dimensionless pressure p⟨d⟩/k_n: write e.g. 'p = 1e-6'");
            }
            return None;
        }
        Some(x)
    }

    /// `minimize` and `find phi_J` where the friction in force at that point of the path (the
    /// material's, then each `set friction`) is not zero: FIRE minimises a potential energy,
    /// which Coulomb friction does not have.
    fn check_fire_friction(
        &mut self,
        statements: &[ast::Statement],
        stages: &[Stage],
        mut friction: f64,
    ) {
        for stage in stages {
            if let Some(MaterialChange::Friction { value }) = stage.material_change {
                friction = value;
            }
            if stage.fire.is_none() || friction == 0.0 {
                continue;
            }
            let Some(st) = statements
                .iter()
                .find(|st| st.span.start == stage.span.start)
            else {
                continue;
            };
            self.err_main(
                st.keyword,
                format!(
                    "'{}' minimises a potential energy, which a frictional packing (friction = \
                     {friction}) does not have",
                    if stage.kind == StageKind::FindPhiJ {
                        "find phi_J"
                    } else {
                        "minimize"
                    }
                ),
            )
            .hint =
                Some("put 'set friction = 0' before it (or friction = 0 in the material)".into());
        }
    }

    /// A written `max N steps` (the stage's step bound, its strain bound kept) or `max T` (a
    /// time bound in place of the stage's default one).
    fn written_max(
        &mut self,
        env: &Env,
        (s, in_steps): &(Scalar, bool),
        default: MaxBound,
    ) -> Option<MaxBound> {
        let origin = self.main.clone();
        let sv = self.resolve_scalar(env, s, &origin)?;
        if *in_steps {
            let x = self.number("max", &sv, DIMLESS)?;
            let n = self.integer("max", &sv, x, 1.0, MAX_STEPS as f64)?;
            return Some(if default.quantity == "steps_stage" {
                MaxBound {
                    quantity: "steps_stage".into(),
                    value: n as f64,
                    max_steps: n,
                }
            } else {
                MaxBound {
                    max_steps: n,
                    ..default
                }
            });
        }
        let x = self.number("max", &sv, TIME)?;
        if x <= 0.0 {
            self.range_err("max", &sv, x, "positive");
            return None;
        }
        Some(MaxBound {
            quantity: "time_stage".into(),
            value: x,
            max_steps: MAX_STEPS,
        })
    }

    /// `set kn = K`: positive, and the run's time step at most
    /// [`time_step::MAX_TIME_STEP_FRACTION`] `sqrt(m_min / K)` (the engine's check at the
    /// change).
    fn set_kn(&mut self, env: &Env, val: &Val) -> Option<f64> {
        let kn = self.positive(env, "kn", val, STIFFNESS)?;
        let Some((m_min_kg, dt_s)) = self.time_step else {
            return Some(kn);
        };
        let bound_s = time_step::MAX_TIME_STEP_FRACTION * (m_min_kg / kn).sqrt();
        if dt_s > bound_s || kn < f64::MIN_POSITIVE {
            self.err(
                &val.origin,
                val.value.span(),
                format!(
                    "kn = {kn:e} N/m makes the run's time step {dt_s:.4e} s larger than {} \
                 sqrt(m_min/kn) = {bound_s:.4e} s",
                    time_step::MAX_TIME_STEP_FRACTION
                ),
            )
            .hint = Some(
                "start the run with the stiffest kn it will use (the time step is \
                          set from the material's kn), or use density scaling"
                    .into(),
            );
            return None;
        }
        Some(kn)
    }

    fn lateral(&mut self, env: &Env, l: &Lateral) -> Option<AxisControl> {
        Some(match l {
            Lateral::ConstantVolume(_) => AxisControl::ConstantVolume,
            Lateral::MeanHeld(_) => AxisControl::HoldMeanStress {
                max_rate_per_s: 1.0,
            },
            Lateral::Pressure(s, _) => AxisControl::StressServo {
                target_pa: self.stress(env, "p", s)?,
                max_rate_per_s: 1.0,
            },
        })
    }

    fn stop(
        &mut self,
        env: &Env,
        stop: &ast::Stop,
        kind: StageKind,
        start_phi: Option<f64>,
    ) -> Option<StopCondition> {
        let ctx = if kind == StageKind::Relax {
            StageContext::FixedCell
        } else {
            StageContext::Free
        };
        self.stop_ctx(env, stop, kind, start_phi, ctx, None)
    }

    /// Compiles a stop condition and checks that each atom can fire in this stage.
    /// `axial_compression`: for triaxial stages, whether ε_a grows (Some(true)) or shrinks.
    fn stop_ctx(
        &mut self,
        env: &Env,
        stop: &ast::Stop,
        kind: StageKind,
        start_phi: Option<f64>,
        ctx: StageContext,
        axial_compression: Option<bool>,
    ) -> Option<StopCondition> {
        let mut any = Vec::new();
        let origin = self.main.clone();
        for atom in &stop.atoms {
            let (quantity, abs, op, value, span) = match atom {
                ast::StopAtom::Jammed(_) => {
                    any.push(stage::StopAtom::Jammed);
                    continue;
                }
                ast::StopAtom::Unjammed(_) => {
                    any.push(stage::StopAtom::Unjammed);
                    continue;
                }
                ast::StopAtom::Compare {
                    quantity,
                    abs,
                    op,
                    value,
                    span,
                } => (quantity, *abs, *op, value, *span),
            };
            let Some((column, expect)) = stop_quantity(&quantity.name) else {
                let s = closest(&quantity.name, STOP_NAMES.iter().copied());
                self.err_main(
                    quantity.span,
                    format!("'{}' is not a quantity a stage can stop on", quantity.name),
                );
                self.hint(match s {
                    Some(s) => format!("did you mean '{s}'?"),
                    None => "stop on phi, p, q, eps_a, eps_v, gamma, cycles, time, steps, a criteria column such as coord_cr or energy_ratio, jammed or unjammed".into(),
                });
                continue;
            };
            let Some((x, sv)) = self.scalar_number(env, &quantity.name, value, &origin, expect)
            else {
                continue;
            };
            let kind_name = kind.name();
            let never = |c: &mut Self, why: String| {
                c.err_main(
                    span,
                    format!("this stop condition can never be reached: {why}"),
                );
            };
            match column {
                "cycle" if kind != StageKind::Cyclic => {
                    never(
                        self,
                        format!(
                            "'{}' counts load cycles, and only a cyclic stage has them",
                            quantity.name
                        ),
                    );
                    self.hint("use 'time = …' or 'steps = …', or a strain, to bound this stage");
                    continue;
                }
                "gamma_stage" if kind != StageKind::Shear => {
                    never(self, format!("'gamma' is the simple-shear strain, and a {kind_name} stage does not shear the cell"));
                    continue;
                }
                "phi" | "eps_v_stage" if ctx != StageContext::Free => {
                    let why = if ctx == StageContext::FixedCell {
                        "the cell is held fixed"
                    } else {
                        "the volume is held constant"
                    };
                    never(
                        self,
                        format!(
                            "'{}' does not change in a {kind_name} stage: {why}",
                            quantity.name
                        ),
                    );
                    continue;
                }
                "phi" if !(x > 0.0 && x < 1.0) => {
                    self.range_err("phi", &sv, x, "a solid fraction between 0 and 1");
                    continue;
                }
                _ if x < 0.0 && (abs || NON_NEGATIVE.contains(&column)) => {
                    let written = if abs {
                        format!("abs({})", quantity.name)
                    } else {
                        quantity.name.clone()
                    };
                    let what = match op {
                        CmpOp::Greater => "holds from the start",
                        _ => "can never be reached",
                    };
                    self.err(
                        &sv.origin,
                        sv.scalar.span(),
                        format!("'{written}' is never negative, so this stop condition {what}"),
                    )
                    .hint = Some(format!("the threshold is a size: write {}", -x));
                    continue;
                }
                _ => {}
            }
            // Direction checks: compress only increases phi and eps_v, decompress decreases.
            let grows = match kind {
                StageKind::Compress => Some(true),
                StageKind::Decompress => Some(false),
                _ => None,
            };
            if let (Some(grows), "phi", Some(p0), false) = (grows, column, start_phi, abs) {
                let unreachable = match (op, grows) {
                    (CmpOp::Reach | CmpOp::Greater, true) => x <= p0,
                    (CmpOp::Reach | CmpOp::Less, false) => x >= p0,
                    _ => false,
                };
                let at_once = match (op, grows) {
                    (CmpOp::Less, true) => x > p0,
                    (CmpOp::Greater, false) => x < p0,
                    _ => false,
                };
                if at_once {
                    self.err_main(
                        span,
                        format!(
                            "this stop condition already holds when the stage starts (phi = {p0}), so the stage would stop at once"
                        ),
                    )
                    .hint = Some(format!("did you mean 'phi {} {x}'?", if grows { '>' } else { '<' }));
                    continue;
                }
                if unreachable {
                    never(
                        self,
                        format!(
                            "this stage starts at phi = {p0} and {kind_name} {} phi",
                            if grows {
                                "only increases"
                            } else {
                                "only decreases"
                            }
                        ),
                    );
                    self.hint(if grows {
                        format!("use 'decompress' to go down to phi = {x}, or a target above {p0}")
                    } else {
                        format!("use 'compress' to go up to phi = {x}, or a target below {p0}")
                    });
                    continue;
                }
            }
            let signed_growth = match (column, kind) {
                ("eps_v_stage", StageKind::Compress) => Some(true),
                ("eps_v_stage", StageKind::Decompress) => Some(false),
                ("eps_a_stage", StageKind::Triaxial) => axial_compression,
                _ => None,
            };
            if let (Some(g), false) = (signed_growth, abs) {
                let unreachable = match (op, g) {
                    (CmpOp::Reach | CmpOp::Greater, true) => x <= 0.0,
                    (CmpOp::Reach | CmpOp::Less, false) => x >= 0.0,
                    _ => false,
                };
                if unreachable {
                    never(self, format!("'{}' counts from 0 at the start of the stage and {} in this stage (compression positive)", quantity.name, if g { "grows" } else { "decreases" }));
                    self.hint(if g {
                        "give a positive strain, e.g. '15%'"
                    } else {
                        "give a negative strain, e.g. '-5%', or use abs(…)"
                    });
                    continue;
                }
            }
            if abs && op != CmpOp::Greater && x <= 0.0 {
                never(self, "an absolute value is never below zero".to_string());
                continue;
            }
            any.push(match op {
                CmpOp::Reach => stage::StopAtom::Reach {
                    quantity: column.to_string(),
                    value: x,
                },
                CmpOp::Less => stage::StopAtom::Compare {
                    quantity: column.to_string(),
                    op: Compare::Less,
                    value: x,
                    abs,
                },
                CmpOp::Greater => stage::StopAtom::Compare {
                    quantity: column.to_string(),
                    op: Compare::Greater,
                    value: x,
                    abs,
                },
            });
        }
        if any.len() != stop.atoms.len() {
            return None;
        }
        Some(StopCondition { any })
    }
}

/// `dir/rel` with `.` and `name/..` removed lexically (so outputs show
/// `experiments/data/toyoura_psd.csv`, not `experiments/paper/../data/…`).
fn join_clean(dir: &Path, rel: &str) -> PathBuf {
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

/// What the cell can do in a stage, for reachability.
#[derive(Clone, Copy, PartialEq, Eq)]
enum StageContext {
    /// The volume may change.
    Free,
    /// The volume is held constant.
    ConstantVolume,
    /// The cell is held fixed.
    FixedCell,
}

/// Names a stop condition may use.
const STOP_NAMES: &[&str] = &[
    "phi",
    "p",
    "q",
    "eps_a",
    "eps_v",
    "eps_q",
    "gamma",
    "cycles",
    "cycle",
    "time",
    "steps",
    "sigma_xx",
    "sigma_yy",
    "sigma_zz",
    "sigma_xy",
    "sigma_yz",
    "sigma_xz",
    "coord_cr",
    "coord_star",
    "coord_mech",
    "coord_mech_thornton",
    "sliding_fraction",
    "coord_iso",
    "n_rattlers",
    "nonrattler_fraction",
    "e_kin",
    "e_pot",
    "energy_ratio",
    "w2_micro",
    "w2_micro_norm",
    "w2_macro",
    "w2_macro_norm",
    "inertial_number",
    "unbalanced_force",
    "order_q6",
];

/// Stop columns that are never negative: a negative threshold on one is a sign slip.
const NON_NEGATIVE: &[&str] = &[
    "cycle",
    "time_stage",
    "steps_stage",
    "coord_cr",
    "coord_star",
    "coord_mech",
    "coord_mech_thornton",
    "sliding_fraction",
    "coord_iso",
    "n_rattlers",
    "nonrattler_fraction",
    "e_kin",
    "e_pot",
    "energy_ratio",
    "inertial_number",
    "unbalanced_force",
    "order_q6",
];

/// The column a written stop quantity compiles to, and what its value must be.
fn stop_quantity(name: &str) -> Option<(&'static str, Expect)> {
    Some(match name {
        "phi" => ("phi", DIMLESS),
        "p" => ("p", STRESS),
        "q" => ("q", STRESS),
        "sigma_xx" => ("sigma_xx", STRESS),
        "sigma_yy" => ("sigma_yy", STRESS),
        "sigma_zz" => ("sigma_zz", STRESS),
        "sigma_xy" => ("sigma_xy", STRESS),
        "sigma_yz" => ("sigma_yz", STRESS),
        "sigma_xz" => ("sigma_xz", STRESS),
        "eps_a" | "eps_a_stage" => ("eps_a_stage", DIMLESS),
        "eps_v" | "eps_v_stage" => ("eps_v_stage", DIMLESS),
        "eps_q" | "eps_q_stage" => ("eps_q_stage", DIMLESS),
        "gamma" | "gamma_stage" => ("gamma_stage", DIMLESS),
        "cycles" | "cycle" => ("cycle", DIMLESS),
        "time" => ("time_stage", TIME),
        "steps" => ("steps_stage", DIMLESS),
        "e_kin" => ("e_kin", ENERGY),
        "e_pot" => ("e_pot", ENERGY),
        "w2_micro" => ("w2_micro", ENERGY),
        "w2_macro" => ("w2_macro", ENERGY),
        other => {
            let n = STOP_NAMES.iter().find(|n| **n == other)?;
            (n, DIMLESS)
        }
    })
}

/// The phi of a `phi = X` atom.
fn phi_target(c: &StopCondition) -> Option<f64> {
    c.any.iter().find_map(|a| match a {
        stage::StopAtom::Reach { quantity, value } if quantity == "phi" => Some(*value),
        _ => None,
    })
}

/// The phi after the stage, when the only way it stops is reaching a phi.
fn only_phi_target(c: &StopCondition) -> Option<f64> {
    match c.any.as_slice() {
        [stage::StopAtom::Reach { quantity, value }] if quantity == "phi" => Some(*value),
        _ => None,
    }
}

/// The largest strain target on `column` in a condition.
fn eps_target(c: &StopCondition, column: &str) -> Option<f64> {
    c.any
        .iter()
        .filter_map(|a| match a {
            stage::StopAtom::Reach { quantity, value }
            | stage::StopAtom::Compare {
                quantity, value, ..
            } if quantity == column => Some(value.abs()),
            _ => None,
        })
        .reduce(f64::max)
}

/// Reads a grading table: `#` comments, a header whose first column names the diameter unit
/// (`diameter_mm`, `diameter_um` or `diameter_m`), then `diameter,percent_passing` rows with
/// diameters increasing and percentages non-decreasing from 0 to 100.
pub fn read_psd_table(path: &Path) -> Result<Vec<PsdRow>, String> {
    let shown = path.display();
    let text = crate::lang::input_file::read_text(
        path,
        crate::lang::input_file::MAX_TABLE_BYTES,
        "a size table",
    )
    .map_err(|e| {
        let e = e
            .trim_start_matches(&format!("cannot read {shown}: "))
            .to_string();
        format!("cannot read the size table '{shown}': {e}")
    })?;
    let mut exp10 = None;
    let mut rows: Vec<PsdRow> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let at = || format!("'{}' line {}", path.display(), i + 1);
        if exp10.is_none() {
            exp10 = Some(match cols.first().copied() {
                Some(h) if h.ends_with("_mm") => -3,
                Some(h) if h.ends_with("_um") => -6,
                Some(h) if h.ends_with("_m") => 0,
                _ => return Err(format!("{}: the header's first column must name the diameter's unit (diameter_mm, diameter_um or diameter_m)", at())),
            });
            continue;
        }
        if cols.len() < 2 {
            return Err(format!("{}: expected 'diameter,percent_passing'", at()));
        }
        let d = units::scale_decimal(cols[0], exp10.unwrap_or(0)).filter(|d| *d > 0.0);
        let pct = cols[1]
            .parse::<f64>()
            .ok()
            .filter(|p| (0.0..=100.0).contains(p));
        let (Some(d), Some(pct)) = (d, pct) else {
            return Err(format!(
                "{}: expected a positive diameter and a percentage in [0, 100]",
                at()
            ));
        };
        if let Some(last) = rows.last() {
            if d <= last.diameter_m || pct < last.percent_passing {
                return Err(format!(
                    "{}: diameters must increase and percentages must not decrease",
                    at()
                ));
            }
        }
        rows.push(PsdRow {
            diameter_m: d,
            percent_passing: pct,
        });
    }
    match rows.last() {
        Some(r) if rows.len() >= 2 && r.percent_passing == 100.0 => Ok(rows),
        _ => Err(format!(
            "the size table '{}' needs at least two rows and must end at 100 % passing",
            path.display()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "experiment \"t\"\nsample { particles = 100; psd = mono(0.2 mm); phi0 = 0.5 }\nmaterial { kn = 1e8 N/m }\n";

    fn ok(path: &str) -> Run {
        let src = format!("{HEAD}path {{ {path} }}\n");
        let p = compile(&src, Path::new("t.jam")).unwrap_or_else(|d| panic!("{}", d[0].render()));
        p.runs.into_iter().next().unwrap()
    }

    fn err(path: &str) -> Diagnostic {
        let src = format!("{HEAD}path {{ {path} }}\n");
        compile(&src, Path::new("t.jam")).unwrap_err().remove(0)
    }

    #[test]
    fn dump_reads_its_spacing_as_record_does_and_defaults_to_every_field() {
        let run = |tail: &str| {
            let src = format!("{HEAD}path {{ relax; }}\n{tail}\n");
            compile(&src, Path::new("t.jam")).map(|p| p.runs[0].dump.clone())
        };
        assert_eq!(run("").unwrap(), None);
        let d = run("dump every 200 steps").unwrap().unwrap();
        assert_eq!(d.every, RecordRule::Steps { n: 200 });
        assert_eq!(d.fields, DumpField::ALL);
        let d = run("dump every 1 ms rattler, position network\nrecord every 50 steps")
            .unwrap()
            .unwrap();
        assert_eq!(d.every, RecordRule::Time { dt_s: 1e-3 });
        assert_eq!(
            d.fields,
            [DumpField::Position, DumpField::Rattler, DumpField::Network]
        );
        let e = run("dump every 0.01 % strain radius radius").unwrap_err();
        assert!(e[0].message.contains("listed twice"), "{}", e[0].message);
        let e = run("dump every -3 steps").unwrap_err();
        assert!(e[0].message.contains("'dump' must be"), "{}", e[0].message);
    }

    #[test]
    fn w2_vanish_is_read_and_bounded() {
        let src = |v: &str| format!("{HEAD}path {{ relax; }}\ndetect {{ w2_vanish = {v} }}\n");
        let p = compile(&src("1e-2"), Path::new("t.jam")).unwrap();
        assert_eq!(p.runs[0].detect.w2_vanish_frac, 1e-2);
        let d = compile(&src("1.5"), Path::new("t.jam"))
            .unwrap_err()
            .remove(0);
        assert!(d.message.contains("w2_vanish"), "{}", d.message);
        let p = compile(&format!("{HEAD}path {{ relax; }}\n"), Path::new("t.jam")).unwrap();
        assert_eq!(p.runs[0].detect.w2_vanish_frac, 1e-3);
    }

    #[test]
    fn phi_is_followed_through_relax_and_quench() {
        // 0.5 → 0.6, relax and quench keep it, so decompressing "to 0.65" is unreachable.
        let d = err(
            "compress rate 1/s to phi = 0.6; relax; quench; decompress rate 1/s to phi = 0.65;",
        );
        assert!(d.message.contains("starts at phi = 0.6"), "{}", d.message);
        // Once a stage ends at an unknown phi (jammed), nothing is claimed.
        ok("compress rate 1/s until jammed; decompress rate 1/s to phi = 0.55;");
    }

    #[test]
    fn every_state_ended_stage_takes_a_written_max() {
        let run = ok(
            "consolidate to p = 100 kPa max 1e5 steps; compress rate 1/s until \
                      jammed max 0.5 s; relax max 2000 steps; shear simple xz rate 1/s until \
                      gamma = 10% max 300 steps;",
        );
        let b: Vec<_> = run
            .stages
            .iter()
            .map(|s| s.max_bound.clone().unwrap())
            .collect();
        // Steps: the step bound, the strain bound kept.
        assert_eq!(
            (b[0].quantity.as_str(), b[0].max_steps),
            ("eps_v_stage", 100_000)
        );
        assert_eq!(b[0].value, GENERIC_MAX_EPS_V);
        // A time: in place of the strain bound.
        assert_eq!((b[1].quantity.as_str(), b[1].value), ("time_stage", 0.5));
        assert_eq!(
            (b[2].quantity.as_str(), b[2].max_steps),
            ("steps_stage", 2000)
        );
        assert_eq!(
            (b[3].quantity.as_str(), b[3].max_steps),
            ("gamma_stage", 300)
        );
        let d = err("consolidate to p = 100 kPa max -3 s;");
        assert!(
            d.message.contains("'max' must be positive"),
            "{}",
            d.message
        );
    }

    #[test]
    fn max_bound_is_three_times_the_needed_volumetric_strain() {
        let run = ok("compress rate 2/s to phi = 0.6;");
        let m = run.stages[0].max_bound.clone().unwrap();
        // φ ∝ 1/V, so reaching 0.6 from 0.5 needs |ε_v| = ln(0.6/0.5) = 0.18232.
        assert_eq!(m.quantity, "eps_v_stage");
        assert!((m.value - 3.0 * (1.2f64).ln()).abs() < 1e-15);
        assert_eq!(m.max_steps, MAX_STEPS);
    }

    #[test]
    fn hertz_and_pi_give_the_same_cyclic_stage() {
        let a = ok("consolidate to p = 100 kPa; cyclic q = 10 kPa omega = 5 Hz until cycles = 2;");
        let b = ok("consolidate to p = 100 kPa; cyclic q = 10 kPa omega = 10pi until cycles = 2;");
        let w = |r: &Run| match r.stages[1].control.axes[2] {
            AxisControl::CyclicDeviator {
                omega_rad_per_s, ..
            } => omega_rad_per_s,
            other => panic!("{other:?}"),
        };
        assert!((w(&a) - w(&b)).abs() < 1e-12);
        assert!((w(&b) - 31.415_926_535_897_93).abs() < 1e-12);
    }

    #[test]
    fn triaxial_controls_and_directions() {
        let r = ok("triaxial extension rate 0.5/s lateral p = 50 kPa until eps_a < -2%;");
        let c = r.stages[0].control;
        assert_eq!(c.axes[2], AxisControl::StrainRate { rate_per_s: -0.5 });
        assert_eq!(
            c.axes[0],
            AxisControl::StressServo {
                target_pa: 5e4,
                max_rate_per_s: 1.0
            }
        );
        let d = err("triaxial extension rate 0.5/s constant volume until eps_a = 2%;");
        assert!(d.message.contains("never be reached"), "{}", d.message);
        let r = ok("shear simple xz rate 0.1/s until gamma = 20%;");
        assert_eq!(r.stages[0].control.shear_xz_rate_per_s, 0.1);
        assert_eq!(r.stages[0].max_bound.clone().unwrap().value, 3.0 * 0.2);
    }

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
    fn join_clean_removes_parent_steps() {
        assert_eq!(
            join_clean(Path::new("experiments/paper"), "../data/x.csv"),
            PathBuf::from("experiments/data/x.csv")
        );
        assert_eq!(join_clean(Path::new(""), "../x"), PathBuf::from("../x"));
    }
}
