//! `jam collect DIR`: the experiment-level tables rebuilt from the finished run folders, so
//! that a campaign run by array tasks on a cluster ends with the same files as a `jam run` on
//! one machine.
//!
//! Owns: finding the experiments of a results folder. May not touch: the tables themselves
//! (that is [`super::summarise`]).

use super::status::{scan, FolderState};
use std::path::Path;

/// Summarises every experiment folder of `results_dir` that holds at least one completed run
/// (folders whose name starts with `.`, such as `.jam-plan`, are not experiments); returns each
/// experiment with its rendered table, or the first error.
pub fn collect(results_dir: &Path) -> Result<Vec<(String, String)>, String> {
    let found = scan(results_dir)?;
    let mut experiments: Vec<String> = found
        .iter()
        .filter(|f| !f.experiment.starts_with('.'))
        .filter(|f| matches!(f.state, FolderState::Done(_)))
        .map(|f| f.experiment.clone())
        .collect();
    experiments.dedup();
    if experiments.is_empty() {
        return Err(format!(
            "{}: no completed run to summarise",
            results_dir.display()
        ));
    }
    let mut out = Vec::new();
    for exp in experiments {
        let table = super::summarise(results_dir, &exp, None).map_err(|e| format!("{exp}: {e}"))?;
        out.push((exp, table));
    }
    Ok(out)
}
