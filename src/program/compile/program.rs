//! A whole file: its declarations, variables and overrides, its sweep and producer, and one
//! run per point of the sweep.

use super::*;

/// Most runs one experiment may expand to.
pub(super) const MAX_RUNS: usize = 100_000;

/// The producing experiment: the dependency (without a run id) and its runs.
type Producer = Option<(Dependency, ProducerRuns)>;

impl Compiler {
    /// The whole file, phase by phase: declarations, variables, sweep axes, producer, runs.
    pub(super) fn program(
        &mut self,
        file: &ast::File,
        overrides: &Overrides,
        stack: &mut Vec<PathBuf>,
    ) -> Option<(Program, ProducerRuns)> {
        let it = self.items(file);
        let experiment = self.declarations(&it);
        let sample_is_generated = matches!(it.sample, Some((ast::SampleSource::Generate(_), _)));
        let mut env = self.lets(&it);
        let let_names: Vec<String> = it.lets.iter().map(|l| l.key.name.clone()).collect();
        let set_keys = self.set_overrides(&mut env, overrides, &let_names, sample_is_generated);
        let groups = self.sweep_groups(&it, overrides, &let_names, &set_keys, sample_is_generated);
        let producer = match it.sample {
            Some((ast::SampleSource::FromSave { file, label }, _)) => {
                Some(self.producer(file, label, stack)?)
            }
            _ => None,
        };
        if !self.errors.is_empty() {
            return None;
        }
        let (Some(_), Some(_)) = (it.sample, it.path) else {
            return None;
        };
        self.run_count_fits(&it, &groups, &producer)?;
        let (runs, saves_out) = self.runs(&env, &it, &groups, &producer, &let_names);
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

    /// The experiment's name, and errors for a missing `sample`, `path` or `material` and for
    /// keys set twice in a block.
    fn declarations(&mut self, it: &Items) -> String {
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
        for block in [it.material, it.detect].into_iter().flatten() {
            self.check_duplicate_keys(block);
        }
        if let Some((ast::SampleSource::Generate(b), _)) = it.sample {
            self.check_duplicate_keys(b);
        }
        experiment
    }

    /// The `let` variables, each refused where it takes the name of a sample or material key.
    fn lets(&mut self, it: &Items) -> Env {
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
        env
    }

    /// The number of runs the sweep makes (times the producer's runs), at most [`MAX_RUNS`].
    fn run_count_fits(
        &mut self,
        it: &Items,
        groups: &[Vec<Axis>],
        producer: &Producer,
    ) -> Option<()> {
        let producer_count = producer.as_ref().map_or(1, |(_, runs)| runs.len().max(1));
        let count = group_lengths(groups)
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
        Some(())
    }

    /// One run per producer run and point of the sweep, with the saves of each; two points
    /// whose ids are the same are an error.
    fn runs(
        &mut self,
        env: &Env,
        it: &Items,
        groups: &[Vec<Axis>],
        producer: &Producer,
        let_names: &[String],
    ) -> (Vec<Run>, ProducerRuns) {
        let axes: Vec<&Axis> = groups.iter().flatten().collect();
        let points = expand(&group_lengths(groups));
        let producer_runs: ProducerRuns = match producer {
            Some((_, runs)) => runs.clone(),
            None => vec![("base".to_string(), Saves::new())],
        };
        let mut runs = Vec::new();
        let mut saves_out = Vec::new();
        for (producer_id, producer_saves) in &producer_runs {
            // Each run id names a folder: two points of the sweep may not share one.
            let mut ids_seen: HashMap<String, Vec<usize>> = HashMap::new();
            for point in &points {
                let prefix = (producer.is_some() && producer_id != "base").then_some(producer_id);
                let (env, id) = point_env(env, &axes, point, prefix, let_names);
                if let Some(first) = ids_seen.insert(id.clone(), point.clone()) {
                    self.same_run_id(&axes, &first, point, &id);
                    continue;
                }
                let depends_on = producer.as_ref().map(|(dep, _)| Dependency {
                    run_id: producer_id.clone(),
                    ..dep.clone()
                });
                let start_phi = depends_on
                    .as_ref()
                    .and_then(|d| producer_saves.get(&d.save_label).copied().flatten());
                let before = self.errors.len();
                let run = self.run(&env, it, id.clone(), depends_on, start_phi);
                if self.errors.len() > before {
                    continue;
                }
                if let Some((run, saves)) = run {
                    saves_out.push((id, saves));
                    runs.push(run);
                }
            }
        }
        (runs, saves_out)
    }
}

/// For each group of axes, how many axes it has and how many values each takes.
fn group_lengths(groups: &[Vec<Axis>]) -> Vec<(usize, usize)> {
    groups
        .iter()
        .map(|g| (g.len(), g.first().map_or(0, |a| a.values.len())))
        .collect()
}

/// A point of the sweep: the run's values (its swept keys set in `env`) and its id, made of
/// the producer's run id (`prefix`) and the swept values in written order.
fn point_env(
    env: &Env,
    axes: &[&Axis],
    point: &[usize],
    prefix: Option<&String>,
    let_names: &[String],
) -> (Env, String) {
    let mut env = env.clone();
    let mut id_parts: Vec<String> = prefix.into_iter().cloned().collect();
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
    (env, id)
}
