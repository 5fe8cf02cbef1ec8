//! `sample from "<file>.jam" save "<label>"`: the producing experiment compiled in turn, its
//! runs and saves, and the checks on the chain (cycles, depth, the label).

use super::*;

/// Depth of `sample from "…jam"` chains accepted.
pub(super) const MAX_DEPENDENCY_DEPTH: usize = 8;

impl Compiler {
    pub(super) fn producer(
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
}
