//! `record every …` and `dump every …`: the spacing of the records and the fields of a dump.

use super::*;

impl Compiler {
    pub(super) fn record(
        &mut self,
        env: &Env,
        decl: Option<&ast::RecordDecl>,
    ) -> Option<RecordRule> {
        let Some(d) = decl else {
            return Some(RecordRule::Steps { n: 1000 });
        };
        self.spacing(env, d, "record")
    }

    /// `dump every …`: the spacing as a record's, then the fields (none written: all).
    pub(super) fn dump(&mut self, env: &Env, d: &ast::DumpDecl) -> Option<DumpRule> {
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
    pub(super) fn spacing(
        &mut self,
        env: &Env,
        d: &ast::RecordDecl,
        what: &str,
    ) -> Option<RecordRule> {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::compile::tests::*;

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
}
