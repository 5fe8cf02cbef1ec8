//! A run's log: `log.txt` in its folder, and optionally the same lines on stderr.

use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::Mutex;

/// Appends time-stamped lines to a run's `log.txt`.
pub struct RunLog {
    file: Mutex<File>,
    run_id: String,
    echo: bool,
    started: std::time::Instant,
}

impl RunLog {
    /// Creates the log file anew: an old log (or a symbolic link in its place) is removed
    /// first and the new file is created exclusively, so nothing is written through a link.
    pub fn create(path: &Path, run_id: &str, echo: bool) -> std::io::Result<RunLog> {
        match std::fs::remove_file(path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
        let file = File::options().write(true).create_new(true).open(path)?;
        Ok(RunLog {
            file: Mutex::new(file),
            run_id: run_id.to_string(),
            echo,
            started: std::time::Instant::now(),
        })
    }

    /// Writes one line, prefixed by the wall time since the run started.
    pub fn line(&self, text: &str) {
        let t = self.started.elapsed().as_secs_f64();
        let line = format!("[{t:8.1} s] {text}");
        if let Ok(mut f) = self.file.lock() {
            let _ = writeln!(f, "{line}");
        }
        if self.echo {
            eprintln!("[{}] {line}", self.run_id);
        }
    }
}
