//! What `jam export` reads: the frames of a run folder (its dump tables, or its final state)
//! or of a saved state (`.ckpt`).
//!
//! Owns: finding the frames a user asked for and turning a checkpoint into one. May not touch:
//! the export formats ([`crate::output::export`]) or physics.

use crate::engine::Engine;
use crate::output::checkpoint_file::read_checkpoint;
use crate::output::frame::Frame;
use crate::output::layout::{FINAL_STATE, FRAMES};
use crate::output::particles::{frame_index, read_frames};
use crate::program::DumpField;
use crate::run::dump::frame_of;
use std::path::Path;

/// Which frames to export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Which {
    /// The run's final state (`final.ckpt`), or its last dump when it has none.
    Last,
    /// Every dump.
    All,
    /// Dump number `N` (from 0, the `record` column of the tables).
    Record(u32),
}

impl std::str::FromStr for Which {
    type Err = String;
    fn from_str(s: &str) -> Result<Which, String> {
        match s {
            "last" => Ok(Which::Last),
            "all" => Ok(Which::All),
            n => n.parse().map(Which::Record).map_err(|_| {
                format!("`--record {n}`: expected `last`, `all` or a dump number such as 0")
            }),
        }
    }
}

/// The frames of `source` (a run folder or a `.ckpt` file) that `which` names.
pub fn load_frames(source: &Path, which: Which) -> Result<Vec<Frame>, String> {
    let shown = source.display();
    if source.is_file() {
        if which != Which::Last && which != Which::Record(0) && which != Which::All {
            return Err(format!(
                "{shown}: a saved state holds one frame (number 0); use `--record last`"
            ));
        }
        return checkpoint_frame(source).map(|f| vec![f]);
    }
    if !source.is_dir() {
        return Err(format!(
            "{shown}: no such run folder or saved state; give a run folder \
             (results/<experiment>/<run>) or a .ckpt file"
        ));
    }
    let final_state = source.join(FINAL_STATE);
    let has_dumps = source.join(FRAMES).is_file();
    if which == Which::Last && final_state.is_file() {
        return checkpoint_frame(&final_state).map(|f| vec![f]);
    }
    if !has_dumps {
        return Err(format!(
            "{shown}: no particle data: neither dump tables ({FRAMES}) nor a final state \
             ({FINAL_STATE}); finish the run with `jam run`, add a `dump every …` statement for \
             states along the path, or export one of its saves (saves/<label>.ckpt)"
        ));
    }
    let index = frame_index(source).map_err(|e| e.to_string())?;
    let records: Vec<u32> = match which {
        Which::All => index.iter().map(|r| r.0).collect(),
        Which::Last => index.last().map(|r| r.0).into_iter().collect(),
        Which::Record(n) => {
            if !index.iter().any(|r| r.0 == n) {
                return Err(format!(
                    "{shown}: there is no dump {n}; this run has dumps 0 to {} (`--record all` \
                     exports them all)",
                    index.len().saturating_sub(1)
                ));
            }
            vec![n]
        }
    };
    if records.is_empty() {
        return Err(format!("{shown}: the dump tables hold no frame"));
    }
    read_frames(source, &records).map_err(|e| e.to_string())
}

/// The state of a checkpoint as a frame of every field (record 0, stage 0).
pub fn checkpoint_frame(path: &Path) -> Result<Frame, String> {
    let bytes = read_checkpoint(
        path,
        "run the experiment again to write it (`jam run --force`)",
    )?;
    let mut engine = Engine::restore(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    engine
        .settle()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(frame_of(&engine.record(), 0, 0, &DumpField::ALL))
}
