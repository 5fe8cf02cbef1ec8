//! Sweep axes and command-line overrides: which keys may be swept or set, the values of an
//! axis, and run ids that two points would share.

use super::*;

/// One sweep axis: its key and values (with their id text).
pub(super) struct Axis {
    pub(super) key: String,
    /// Where the key was written (for "swept twice").
    pub(super) key_span: Span,
    pub(super) origin: Rc<Origin>,
    pub(super) values: Vec<(Val, String)>,
}

impl Compiler {
    /// `--set key=value`: each value in `env` (a variable, and a key unless a `let` has that
    /// name); returns the keys set, which the file's sweeps then leave alone.
    pub(super) fn set_overrides(
        &mut self,
        env: &mut Env,
        overrides: &Overrides,
        let_names: &[String],
        sample_is_generated: bool,
    ) -> Vec<String> {
        let mut set_keys = Vec::new();
        for (key, text) in &overrides.set {
            let label = format!("--set {key}={text}");
            let Some(val) = self.override_value(&label, text) else {
                continue;
            };
            if !self.sweepable(
                key,
                let_names,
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
        set_keys
    }

    /// The sweep axes in groups (a plain sweep gives one group per key, a zip sweep one
    /// group), `--sweep` axes in place of or after the file's; a key swept twice is an error.
    pub(super) fn sweep_groups(
        &mut self,
        it: &Items,
        overrides: &Overrides,
        let_names: &[String],
        set_keys: &[String],
        sample_is_generated: bool,
    ) -> Vec<Vec<Axis>> {
        let mut groups = self.file_sweeps(it, let_names, set_keys, sample_is_generated);
        self.command_line_sweeps(&mut groups, overrides, let_names, sample_is_generated);
        self.swept_twice(&groups);
        groups
    }

    /// The file's `sweep` and `sweep zip` blocks, less the keys `--set` fixes.
    fn file_sweeps(
        &mut self,
        it: &Items,
        let_names: &[String],
        set_keys: &[String],
        sample_is_generated: bool,
    ) -> Vec<Vec<Axis>> {
        let mut groups: Vec<Vec<Axis>> = Vec::new();
        for (zip, block) in &it.sweeps {
            let mut zipped = Vec::new();
            for e in &block.entries {
                if !self.sweepable(
                    &e.key.name,
                    let_names,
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
            self.zip_lengths_match(&zipped);
            if !zipped.is_empty() {
                groups.push(zipped.into_iter().map(|(a, _)| a).collect());
            }
        }
        groups
    }

    /// The lists of a `sweep zip` have the same length.
    fn zip_lengths_match(&mut self, zipped: &[(Axis, Span)]) {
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
    }

    /// `--sweep key=values`: replaces the file's axis of the same key, or adds one.
    fn command_line_sweeps(
        &mut self,
        groups: &mut Vec<Vec<Axis>>,
        overrides: &Overrides,
        let_names: &[String],
        sample_is_generated: bool,
    ) {
        for (key, text) in &overrides.sweep {
            let label = format!("--sweep {key}={text}");
            let Some(val) = self.override_value(&label, text) else {
                continue;
            };
            if !self.sweepable(
                key,
                let_names,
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
            for g in groups.iter_mut() {
                g.retain(|a| a.key != *key);
            }
            groups.retain(|g| !g.is_empty());
            groups.push(vec![axis]);
        }
    }

    /// A key in two axes (of the file, of a zip, of the command line) is an error.
    fn swept_twice(&mut self, groups: &[Vec<Axis>]) {
        let mut seen_keys = Vec::new();
        let mut twice = Vec::new();
        for g in groups {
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
    }

    /// Two sweep points whose values write the same run id (`a b` and `ab`, `a/b` and `a_b`):
    /// an error at the first value where they differ, naming both.
    pub(super) fn same_run_id(
        &mut self,
        axes: &[&Axis],
        first: &[usize],
        second: &[usize],
        id: &str,
    ) {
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

    pub(super) fn override_value(&mut self, label: &str, text: &str) -> Option<Val> {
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
    pub(super) fn sweepable(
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

    pub(super) fn axis(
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
            Value::Range { start, end, span } => self
                .range_values(*start, *end, *span, origin)?
                .into_iter()
                .map(|(s, text)| mk(s, text))
                .collect(),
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

    /// The integers of `start..end` (inclusive, at most 10000 of them) as quantities, with
    /// their texts.
    fn range_values(
        &mut self,
        start: i64,
        end: i64,
        span: Span,
        origin: &Rc<Origin>,
    ) -> Option<Vec<(Scalar, String)>> {
        if end < start {
            self.err(origin, span, format!("the range {start}..{end} is empty"))
                .hint = Some("ranges are inclusive and increasing, e.g. '1..4'".into());
            return None;
        }
        if end.saturating_sub(start) >= 10_000 {
            self.err(
                origin,
                span,
                "a range of more than 10000 values is not a sweep a person means",
            );
            return None;
        }
        let values = (start..=end)
            .map(|i| {
                let q = ast::Quantity {
                    number: i.to_string(),
                    pi: false,
                    unit: None,
                    span,
                };
                (Scalar::Quantity(q), i.to_string())
            })
            .collect();
        Some(values)
    }
}
