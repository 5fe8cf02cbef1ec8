//! Values: `$` references followed, numbers to SI checked against what their key expects,
//! range errors, and a key's value with overrides applied.

use super::*;

/// Length of a chain of `$` references followed (`let a = $b`, `let b = $c`, …).
pub(super) const MAX_REF_DEPTH: usize = 32;

impl Compiler {
    /// Follows `$name` references to a value.
    pub(super) fn resolve(&mut self, env: &Env, val: &Val) -> Option<Val> {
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

    pub(super) fn resolve_scalar(
        &mut self,
        env: &Env,
        s: &Scalar,
        origin: &Rc<Origin>,
    ) -> Option<Sv> {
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
    pub(super) fn number(&mut self, key: &str, sv: &Sv, expect: Expect) -> Option<f64> {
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
                self.unit_error(key, &origin, span, q, expect, &msg);
                return None;
            }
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
            .hint = Some(format!("units of '{key}': {}", expected_units(expect)));
            return None;
        }
        if unit.is_some() && !expect.dims.contains(&dim) {
            self.dimension_error(key, &origin, span, q, expect, dim);
            return None;
        }
        Some(v)
    }

    /// A unit that is not known, or a number too large: the error `msg` and a hint with the
    /// units of `key`.
    fn unit_error(
        &mut self,
        key: &str,
        origin: &Rc<Origin>,
        span: Span,
        q: &ast::Quantity,
        expect: Expect,
        msg: &str,
    ) {
        let unit = q.unit.as_ref().map(|u| u.name.as_str());
        let uspan = match &q.unit {
            Some(u) if msg.starts_with("unknown unit") => u.span,
            _ => span,
        };
        self.err(origin, uspan, format!("{msg} in '{key}'"));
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
    }

    /// A unit of another dimension than `key` takes (`dim`, the unit's).
    fn dimension_error(
        &mut self,
        key: &str,
        origin: &Rc<Origin>,
        span: Span,
        q: &ast::Quantity,
        expect: Expect,
        dim: Dimension,
    ) {
        let u = q.unit.as_ref().map_or("", |u| u.name.as_str());
        let uspan = q.unit.as_ref().map_or(span, |u| u.span);
        let what = expect
            .dims
            .iter()
            .map(|d| d.describe())
            .collect::<Vec<_>>()
            .join(" or ");
        self.err(
            origin,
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
        .hint = Some(format!("units of '{key}': {}", expected_units(expect)));
    }

    pub(super) fn number_of(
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

    pub(super) fn scalar_number(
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

    pub(super) fn range_err(&mut self, key: &str, sv: &Sv, value: f64, what: &str) {
        let origin = sv.origin.clone();
        self.err(
            &origin,
            sv.scalar.span(),
            format!("'{key}' must be {what}, but is {value}"),
        );
    }

    pub(super) fn integer(
        &mut self,
        key: &str,
        sv: &Sv,
        v: f64,
        min: f64,
        max: f64,
    ) -> Option<u64> {
        if v.fract() != 0.0 || v < min || v > max {
            self.range_err(key, sv, v, &format!("a whole number from {min} to {max:e}"));
            return None;
        }
        Some(v as u64)
    }

    pub(super) fn positive(
        &mut self,
        env: &Env,
        key: &str,
        v: &Val,
        expect: Expect,
    ) -> Option<f64> {
        let (x, _, sv) = self.number_of(env, key, v, expect)?;
        if x <= 0.0 {
            self.range_err(key, &sv, x, "positive");
            return None;
        }
        Some(x)
    }

    /// A statement's value of `key` in SI, of the kind `expect` says, refused unless positive
    /// (as [`Compiler::positive`] for a block entry's value).
    pub(super) fn positive_scalar(
        &mut self,
        env: &Env,
        key: &str,
        s: &Scalar,
        expect: Expect,
    ) -> Option<f64> {
        let origin = self.main.clone();
        let (x, sv) = self.scalar_number(env, key, s, &origin, expect)?;
        if x <= 0.0 {
            self.range_err(key, &sv, x, "positive");
            return None;
        }
        Some(x)
    }

    /// The value of `key` in a block, with overrides applied.
    pub(super) fn key_value(
        &self,
        env: &Env,
        block: Option<&ast::Block>,
        key: &str,
    ) -> Option<Val> {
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

    pub(super) fn unknown_keys(&mut self, block: &ast::Block, known: &[&str], what: &str) {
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
}

/// The units `expect` takes, for the hints (and "a bare number" where one will do).
fn expected_units(expect: Expect) -> String {
    let mut names: Vec<&str> = expect.dims.iter().flat_map(|d| d.unit_names()).collect();
    if expect.bare_ok && !expect.dims.contains(&Dimension::Dimensionless) {
        names.push("a bare number");
    }
    names.join(", ")
}
