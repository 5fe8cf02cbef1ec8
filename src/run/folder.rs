//! The files of a run folder as a run sees them: where saves go, what an earlier attempt left
//! that goes before a run starts, and what a completed run lists in its manifest.
//!
//! Owns: the names of saves and the clean-up of a folder. May not touch: the files' formats
//! ([`crate::output`]).

use super::{err, RunError};
use crate::output::checksum::FileRecord;
use crate::output::layout::{
    RunFolder, CONTACTS, FINAL_STATE, FRAMES, PARTICLES, SAMPLE, SERIES, TRANSITIONS,
};
use std::path::{Path, PathBuf};

/// The name of a save's checkpoint inside a run folder.
pub fn save_path(run_dir: &Path, label: &str) -> PathBuf {
    run_dir.join("saves").join(format!("{label}.ckpt"))
}

/// Removes what an earlier attempt wrote that this one writes again: `run.toml`, the series
/// (final and partial), the transitions.
pub(super) fn remove_old_outputs(folder: &RunFolder) -> Result<(), RunError> {
    for p in [
        folder.manifest(),
        folder.series(),
        folder.series_partial(),
        folder.transitions(),
        folder.dir.join(FRAMES),
        folder.dir.join(PARTICLES),
        folder.dir.join(CONTACTS),
        folder.dir.join(FINAL_STATE),
    ] {
        match std::fs::remove_file(&p) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(err(format!("{}: cannot remove ({e})", p.display())));
            }
            _ => {}
        }
    }
    Ok(())
}

/// The size and checksum of every file a completed run leaves (its tables and saves), for
/// `run.toml`.
pub(super) fn output_records(folder: &RunFolder) -> Result<Vec<FileRecord>, String> {
    let mut names: Vec<String> = [SERIES, TRANSITIONS, SAMPLE]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for n in [FRAMES, PARTICLES, CONTACTS, FINAL_STATE] {
        if folder.dir.join(n).is_file() {
            names.push(n.to_string());
        }
    }
    if let Ok(entries) = std::fs::read_dir(folder.dir.join("saves")) {
        let mut saves: Vec<String> = entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".ckpt") && !n.starts_with('.'))
            .map(|n| format!("saves/{n}"))
            .collect();
        saves.sort();
        names.extend(saves);
    }
    names
        .iter()
        .map(|n| FileRecord::of(&folder.dir, n).map_err(|e| format!("{n}: {e}")))
        .collect()
}

/// Removes the temporary files (`.<name>.tmp-<pid>-<n>`, see [`crate::output::atomic`]) that
/// a killed attempt left in a run folder and its `saves/`.
pub(super) fn remove_partial_files(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join("saves")] {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// The experiment name of a `.jam` file in the results layout: its file stem.
pub fn experiment_stem(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "experiment".into())
}
