//! `sample from "<file>.jam" save "<label>"`: the producing experiment compiled in turn, its
//! runs and saves, and the checks on the chain (cycles, depth, the label).

use super::*;

/// Depth of `sample from "…jam"` chains accepted.
pub(super) const MAX_DEPENDENCY_DEPTH: usize = 8;

impl Compiler {
    /// The producing experiment of `sample from "<file>" save "<label>"`: compiled with the
    /// files that led to it on `stack`, and its runs, each of which must save `label`.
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
        let source = match crate::input_file::read_text(&path, max, "a .jam file") {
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
        self.chain_fits(file, stack, &canonical)?;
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
        self.saves_label(label, &shown, &runs)?;
        Some((
            Dependency {
                file: shown,
                save_label: label.value.clone(),
                run_id: String::new(),
            },
            runs,
        ))
    }

    /// The producer is not already on the chain (a cycle), and the chain is at most
    /// [`MAX_DEPENDENCY_DEPTH`] deep.
    fn chain_fits(&mut self, file: &ast::Str, stack: &[PathBuf], canonical: &Path) -> Option<()> {
        if stack.iter().any(|p| p == canonical) {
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
        Some(())
    }

    /// Every run of the producer `shown` saves `label`; the error lists the labels it saves.
    fn saves_label(&mut self, label: &ast::Str, shown: &str, runs: &ProducerRuns) -> Option<()> {
        if runs.iter().all(|(_, s)| s.contains_key(&label.value)) {
            return Some(());
        }
        let mut labels: Vec<&str> = runs
            .first()
            .map(|(_, s)| s.keys().map(String::as_str).collect())
            .unwrap_or_default();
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
        None
    }
}
