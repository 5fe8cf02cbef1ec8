//! `jam export`: a run's or a save's particles written for other codes.
//!
//! Owns: the command's arguments and what it prints. May not touch: reading the frames
//! ([`crate::batch::export`]) or the formats ([`crate::output::export`]).

use crate::batch::export::{load_frames, Which};
use crate::output::export::{write_export, Format};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Runs `jam export SOURCE --record R --format F [--out PATH]`; exit 2 for bad arguments, 1
/// when nothing could be exported.
pub fn export(
    source: &Path,
    record: &str,
    format: &str,
    out: Option<PathBuf>,
    quiet: bool,
) -> ExitCode {
    let (which, format) = match (record.parse::<Which>(), format.parse::<Format>()) {
        (Ok(w), Ok(f)) => (w, f),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let out = out.unwrap_or_else(|| default_out(source, format));
    let written = load_frames(source, which)
        .and_then(|frames| write_export(&frames, format, &out).map_err(|e| e.to_string()));
    match written {
        Ok(paths) => {
            if !quiet {
                for p in paths {
                    eprintln!("wrote {}", p.display());
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// `<source name>.<extension>` in the working folder (`run.xyz` for a folder `…/run`,
/// `label.xyz` for `…/label.ckpt`).
fn default_out(source: &Path, format: Format) -> PathBuf {
    let name = if source.is_dir() {
        source.file_name()
    } else {
        source.file_stem()
    };
    let stem = name.map_or("export".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("{stem}.{}", format.extension()))
}
