//! A whole file: its variables and overrides, its sweep, its producer, and one run per point
//! of the sweep.

use super::*;

/// Most runs one experiment may expand to.
pub(super) const MAX_RUNS: usize = 100_000;

impl Compiler {
    pub(super) fn program(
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
}
