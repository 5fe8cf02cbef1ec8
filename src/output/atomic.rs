//! Atomic file writes: write to a temporary name in the destination's folder, fsync, rename
//! into place. A reader sees the old file or the complete new one, never a partial file; a
//! writer dropped before [`AtomicFile::finish`] removes its temporary file.
//!
//! Owns: the temporary name and the rename. May not touch: what is written.

use super::OutputError;
use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written under a temporary name, renamed to its destination on
/// [`finish`](AtomicFile::finish).
#[derive(Debug)]
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    file: Option<File>,
}

impl AtomicFile {
    /// Starts writing `dest`: creates `.<name>.tmp-<pid>-<n>` beside it. The folder must exist.
    pub fn create(dest: impl AsRef<Path>) -> Result<AtomicFile, OutputError> {
        let dest = dest.as_ref().to_path_buf();
        let name = dest
            .file_name()
            .ok_or_else(|| OutputError::at(&dest, "not a file name"))?
            .to_string_lossy()
            .into_owned();
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dest.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()));
        // A new file, never one already there (nor a link planted under the temporary name).
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| OutputError::at(&tmp, e))?;
        Ok(AtomicFile {
            dest,
            tmp,
            file: Some(file),
        })
    }

    /// The destination path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The temporary path being written.
    pub fn temp_path(&self) -> &Path {
        &self.tmp
    }

    /// [`finish`](AtomicFile::finish) under another name in the same folder (a failed run's
    /// `series.partial.parquet`).
    pub fn finish_as(mut self, dest: PathBuf) -> Result<PathBuf, OutputError> {
        self.dest = dest;
        self.finish()
    }

    /// Flushes, fsyncs and renames the file into place (and fsyncs the folder where the
    /// platform allows it). The rename replaces whatever the destination was, a symbolic link
    /// included: nothing is written through a link.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        let file = self.file.take().expect("file present until finish");
        file.sync_all().map_err(|e| OutputError::at(&self.tmp, e))?;
        drop(file);
        fs::rename(&self.tmp, &self.dest).map_err(|e| OutputError::at(&self.dest, e))?;
        if let Some(dir) = self.dest.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            // NOTE: a folder fsync makes the rename durable on Linux; where folders cannot be
            // opened as files it is skipped (the rename itself has happened).
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(self.dest.clone())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.as_mut().expect("file present").write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.as_mut().expect("file present").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `dest` atomically.
pub fn write_atomic(dest: impl AsRef<Path>, bytes: &[u8]) -> Result<PathBuf, OutputError> {
    let mut f = AtomicFile::create(dest)?;
    f.write_all(bytes)
        .map_err(|e| OutputError::at(f.temp_path(), e))?;
    f.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("jam-atomic-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn finished_file_is_in_place_and_no_temporary_is_left() {
        let d = scratch("finish");
        let dest = d.join("a.txt");
        write_atomic(&dest, b"hello").unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"hello");
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn dropped_writer_leaves_nothing_and_keeps_the_old_file() {
        let d = scratch("drop");
        let dest = d.join("a.txt");
        fs::write(&dest, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&dest).unwrap();
            f.write_all(b"partial new").unwrap();
            assert!(f.temp_path().exists());
        }
        assert_eq!(fs::read(&dest).unwrap(), b"old");
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_missing_folder_is_a_clear_error() {
        let e = AtomicFile::create("/nonexistent-jam-dir/x.parquet").unwrap_err();
        assert!(e.message().contains("nonexistent-jam-dir"), "{e}");
    }
}
