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
}
