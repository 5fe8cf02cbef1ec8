//! One writer per run folder: an advisory lock (`flock`) on `<run>/.lock`, held from the
//! cache check to the manifest. A second `jam run` that meets a held lock stops with a message
//! naming the holder, or waits for it (`--wait`). The kernel releases the lock when its
//! process ends, however it ends, so the lock of a killed run is taken over at once; the pid
//! in the file is only for the message.
//!
//! Owns: the lock file and its lifetime. May not touch: the run folder's other files.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::unix::io::AsRawFd;
use std::path::Path;

/// The lock file's name inside a run folder.
pub const LOCK: &str = ".lock";

/// A held lock; dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
}

fn flock(f: &File, how: libc::c_int) -> std::io::Result<()> {
    // SAFETY: `flock` reads only the descriptor, which `f` keeps open for the call.
    if unsafe { libc::flock(f.as_raw_fd(), how) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

impl RunLock {
    /// Takes the lock of `run_dir` (created if needed); with `wait`, blocks until the holder
    /// lets go, else fails at once naming it.
    pub fn acquire(run_dir: &Path, wait: bool) -> Result<RunLock, String> {
        std::fs::create_dir_all(run_dir).map_err(|e| format!("{}: {e}", run_dir.display()))?;
        let path = run_dir.join(LOCK);
        let mut file = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags_nofollow()
            .open(&path)
            .map_err(|e| format!("{}: cannot open the lock ({e})", path.display()))?;
        if let Err(e) = flock(&file, libc::LOCK_EX | libc::LOCK_NB) {
            if e.raw_os_error() != Some(libc::EWOULDBLOCK) {
                return Err(format!("{}: cannot lock ({e})", path.display()));
            }
            if !wait {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                return Err(format!(
                    "another jam ({}) is writing {}: wait for it to finish, or run with \
                     --wait to start once it has",
                    describe_holder(holder.trim()),
                    run_dir.display()
                ));
            }
            flock(&file, libc::LOCK_EX).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let _ = file.set_len(0);
        let _ = file.rewind();
        let _ = write!(
            file,
            "pid {} on {}",
            std::process::id(),
            super::running::hostname()
        );
        Ok(RunLock { _file: file })
    }
}

fn describe_holder(text: &str) -> String {
    if text.is_empty() {
        "a process that has just taken the lock".into()
    } else {
        text.to_string()
    }
}

/// `O_NOFOLLOW` on an [`std::fs::OpenOptions`]: the lock is never taken through a link.
trait NoFollow {
    fn custom_flags_nofollow(&mut self) -> &mut Self;
}

impl NoFollow for std::fs::OpenOptions {
    fn custom_flags_nofollow(&mut self) -> &mut Self {
        use std::os::unix::fs::OpenOptionsExt;
        self.custom_flags(libc::O_NOFOLLOW)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_until_the_first_lets_go() {
        let d = std::env::temp_dir().join(format!("jam-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let first = RunLock::acquire(&d, false).unwrap();
        let e = RunLock::acquire(&d, false).unwrap_err();
        assert!(e.contains("another jam") && e.contains("--wait"), "{e}");
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
        drop(first);
        assert!(RunLock::acquire(&d, false).is_ok());
        let _ = std::fs::remove_dir_all(&d);
    }
}
