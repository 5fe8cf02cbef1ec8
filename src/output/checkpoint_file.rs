//! Checkpoint files (`saves/<label>.ckpt`, mid-run checkpoints): the engine's state bytes
//! followed by a trailer, the magic `JAMSUM1\0` and the BLAKE3 digest of the state (32 bytes).
//! A file that is truncated, altered or not a checkpoint is refused on load with its name and
//! the way to regenerate it.
//!
//! Owns: the trailer and its check. May not touch: the state's byte format (the engine's).

use super::atomic::write_atomic;
use super::OutputError;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"JAMSUM1\0";
const TRAILER_BYTES: usize = 8 + 32;
/// The largest checkpoint read (16 GiB): far beyond any engine state jam can hold.
const MAX_CHECKPOINT_BYTES: u64 = 16 << 30;

/// Writes `state` and its checksum to `path` atomically.
pub fn write_checkpoint(path: &Path, state: &[u8]) -> Result<PathBuf, OutputError> {
    let mut bytes = Vec::with_capacity(state.len() + TRAILER_BYTES);
    bytes.extend_from_slice(state);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(blake3::hash(state).as_bytes());
    write_atomic(path, &bytes)
}

/// Reads a checkpoint written by [`write_checkpoint`] and returns the state bytes once their
/// checksum matches; `regenerate` says how to make the file again (it ends every error).
pub fn read_checkpoint(path: &Path, regenerate: &str) -> Result<Vec<u8>, String> {
    let fail = |what: String| format!("{}: {what}; {regenerate}", path.display());
    let meta = std::fs::metadata(path).map_err(|e| fail(format!("cannot read ({e})")))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    if meta.len() > MAX_CHECKPOINT_BYTES {
        return Err(fail(format!(
            "{} bytes is too large for a checkpoint",
            meta.len()
        )));
    }
    let mut bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read ({e})")))?;
    let n = bytes.len();
    if n < TRAILER_BYTES || &bytes[n - TRAILER_BYTES..n - 32] != MAGIC {
        return Err(fail(format!(
            "not a complete checkpoint ({n} bytes, no checksum trailer: truncated, or not \
             written by this jam)"
        )));
    }
    let state_len = n - TRAILER_BYTES;
    if blake3::hash(&bytes[..state_len]).as_bytes() != &bytes[n - 32..] {
        return Err(fail(
            "corrupt checkpoint (its checksum does not match its contents)".into(),
        ));
    }
    bytes.truncate(state_len);
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flipped_or_truncated_checkpoint_is_refused_with_its_name() {
        let d = std::env::temp_dir().join(format!("jam-ckptfile-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("s.ckpt");
        let state: Vec<u8> = (0..1000u32).map(|i| i as u8).collect();
        write_checkpoint(&p, &state).unwrap();
        assert_eq!(read_checkpoint(&p, "rerun").unwrap(), state);
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[500] ^= 0xff;
        std::fs::write(&p, &bytes).unwrap();
        let e = read_checkpoint(&p, "rerun its producer").unwrap_err();
        assert!(e.contains("s.ckpt") && e.contains("checksum"), "{e}");
        assert!(e.ends_with("rerun its producer"), "{e}");
        bytes[500] ^= 0xff;
        std::fs::write(&p, &bytes[..900]).unwrap();
        let e = read_checkpoint(&p, "rerun").unwrap_err();
        assert!(e.contains("s.ckpt") && e.contains("truncated"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
