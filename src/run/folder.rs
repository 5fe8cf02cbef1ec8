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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_experiment_is_named_after_its_file_stem_and_a_save_after_its_label() {
        assert_eq!(experiment_stem("experiments/giv_prep.jam"), "giv_prep");
        assert_eq!(experiment_stem("a.b.jam"), "a.b");
        assert_eq!(experiment_stem(""), "experiment");
        let p = save_path(Path::new("results/e/base"), "jammed");
        assert_eq!(p, Path::new("results/e/base/saves/jammed.ckpt"));
    }

    #[test]
    fn a_killed_attempts_temporary_files_go_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("jam-run-folder-{}", std::process::id()));
        let saves = dir.join("saves");
        std::fs::create_dir_all(&saves).unwrap();
        let tmp = [
            dir.join(".series.parquet.tmp-12-0"),
            saves.join(".a.ckpt.tmp-12-1"),
        ];
        let kept = [
            dir.join("log.txt"),
            saves.join("a.ckpt"),
            dir.join(".running"),
        ];
        for p in tmp.iter().chain(&kept) {
            std::fs::write(p, b"x").unwrap();
        }
        remove_partial_files(&dir);
        assert!(tmp.iter().all(|p| !p.exists()));
        assert!(kept.iter().all(|p| p.exists()));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
