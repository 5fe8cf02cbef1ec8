//! Content checksums (BLAKE3) of the files a run writes and reads: what `run.toml` records of
//! each output ([`FileRecord`]) and what a cache check compares.
//!
//! Owns: the digest and the record of one file. May not touch: which files a run lists (the
//! runner chooses) or the caching rule (the batch planner applies it).

use serde::{Deserialize, Serialize};
use std::io::Read;
use std::path::Path;

/// The BLAKE3 digest of `bytes`, as 64 hex digits.
pub fn digest_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// The size and BLAKE3 digest of a file, read in blocks (memory does not grow with its size).
pub fn file_digest(path: &Path) -> std::io::Result<(u64, String)> {
    let mut f = std::fs::File::open(path)?;
    let mut h = blake3::Hasher::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut size = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        size += n as u64;
        h.update(&buf[..n]);
    }
    Ok((size, h.finalize().to_hex().to_string()))
}

/// One file of a run folder as `run.toml` lists it: its path in the folder, size and digest.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRecord {
    /// The path relative to the run folder (`series.parquet`, `saves/dense.ckpt`).
    pub path: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Its BLAKE3 digest (hex).
    pub blake3: String,
}

impl FileRecord {
    /// The record of `dir/rel` as it is now.
    pub fn of(dir: &Path, rel: &str) -> std::io::Result<FileRecord> {
        let (bytes, blake3) = file_digest(&dir.join(rel))?;
        Ok(FileRecord {
            path: rel.to_string(),
            bytes,
            blake3,
        })
    }

    /// Whether `dir/<path>` still is this file: `Err` says how it differs (missing, size,
    /// content).
    pub fn verify(&self, dir: &Path) -> Result<(), String> {
        let path = dir.join(&self.path);
        let size = match std::fs::metadata(&path) {
            Ok(m) => m.len(),
            Err(_) => return Err(format!("{} is missing", self.path)),
        };
        if size != self.bytes {
            return Err(format!(
                "{} has {size} bytes, run.toml recorded {}",
                self.path, self.bytes
            ));
        }
        match file_digest(&path) {
            Ok((_, d)) if d == self.blake3 => Ok(()),
            Ok(_) => Err(format!(
                "{} differs from what the run wrote (checksum)",
                self.path
            )),
            Err(e) => Err(format!("{}: {e}", self.path)),
        }
    }
}

/// Every listed file of `dir` is as recorded; the first that is not, why.
pub fn verify_all(dir: &Path, files: &[FileRecord]) -> Result<(), String> {
    files.iter().try_for_each(|f| f.verify(dir))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_changed_truncated_or_missing_file_fails_its_record() {
        let d = std::env::temp_dir().join(format!("jam-checksum-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("a.bin"), b"0123456789").unwrap();
        let r = FileRecord::of(&d, "a.bin").unwrap();
        assert_eq!(r.bytes, 10);
        assert!(r.verify(&d).is_ok());
        std::fs::write(d.join("a.bin"), b"0123456780").unwrap();
        assert!(r.verify(&d).unwrap_err().contains("checksum"));
        std::fs::write(d.join("a.bin"), b"01234").unwrap();
        assert!(r.verify(&d).unwrap_err().contains("5 bytes"));
        std::fs::remove_file(d.join("a.bin")).unwrap();
        assert!(r.verify(&d).unwrap_err().contains("missing"));
        let _ = std::fs::remove_dir_all(&d);
    }
}
