//! Reading an input file (a `.jam` file, a size table, a LAMMPS data file) safely: only a
//! regular file, only up to a size limit checked before reading (and enforced while reading,
//! should the file grow), and only UTF-8 text, an invalid byte being an error at its line,
//! column and byte offset. A FIFO, a device (`/dev/zero`) or a folder is refused without
//! being opened for a blocking read.
//!
//! Owns: the checks and their messages. May not touch: what the text means (the callers parse
//! it).

use std::io::Read;
use std::path::Path;

/// The largest size table read (bytes): a sieve table is a few lines.
pub const MAX_TABLE_BYTES: u64 = 4 << 20;
/// The largest LAMMPS data file read (bytes): about 8 million spheres at 120 bytes a line.
pub const MAX_DATA_BYTES: u64 = 1 << 30;

/// The text of `path`, a regular file of at most `limit_bytes` bytes of UTF-8. `what` names
/// the file's role in errors ("a .jam file", "a size table"); every error names the path.
pub fn read_text(path: &Path, limit_bytes: u64, what: &str) -> Result<String, String> {
    let bytes = read_bytes(path, limit_bytes, what)?;
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let (line, column) = line_column(bytes, at);
        format!(
            "{}:{line}:{column}: not UTF-8 text (byte 0x{:02x} at byte offset {at}); {what} \
             must be UTF-8",
            path.display(),
            bytes[at]
        )
    })
}

/// The bytes of `path`, a regular file of at most `limit_bytes` bytes.
pub fn read_bytes(path: &Path, limit_bytes: u64, what: &str) -> Result<Vec<u8>, String> {
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    check_kind(&meta, path, what)?;
    check_size(meta.len(), path, limit_bytes, what)?;
    // Non-blocking: should the path have become a FIFO since, the open does not wait for a
    // writer; the kind is checked again on the open file.
    let file = open_nonblocking(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    let meta = file
        .metadata()
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    check_kind(&meta, path, what)?;
    check_size(meta.len(), path, limit_bytes, what)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    check_size(bytes.len() as u64, path, limit_bytes, what)?;
    Ok(bytes)
}

fn open_nonblocking(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::File::options()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
}

fn check_kind(meta: &std::fs::Metadata, path: &Path, what: &str) -> Result<(), String> {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_file() {
        return Ok(());
    }
    let kind = if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    };
    Err(format!(
        "{} is {kind}: {what} must be a regular file",
        path.display()
    ))
}

fn check_size(len: u64, path: &Path, limit_bytes: u64, what: &str) -> Result<(), String> {
    if len > limit_bytes {
        return Err(format!(
            "{} is larger than {limit_bytes} bytes ({len} or more), the most {what} may be",
            path.display()
        ));
    }
    Ok(())
}

/// The 1-based line and column (in characters) of byte `at` of `bytes`.
fn line_column(bytes: &[u8], at: usize) -> (usize, usize) {
    let before = &bytes[..at];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let column = String::from_utf8_lossy(&before[start..]).chars().count() + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("jam-input-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_device_a_fifo_and_a_folder_are_refused_without_reading() {
        let e = read_text(Path::new("/dev/zero"), 100, "a size table").unwrap_err();
        assert!(e.contains("/dev/zero is a device"), "{e}");
        let d = dir("fifo");
        let fifo = d.join("table.csv");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: `c` is a valid NUL-terminated path for the call.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let t = std::time::Instant::now();
        let e = read_text(&fifo, 100, "a size table").unwrap_err();
        assert!(e.contains("FIFO") && e.contains("table.csv"), "{e}");
        assert!(t.elapsed().as_secs() < 5);
        let e = read_text(&d, 100, "a .jam file").unwrap_err();
        assert!(e.contains("is a folder"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_file_over_the_limit_and_bad_utf8_are_errors_with_their_place() {
        let d = dir("limit");
        let big = d.join("big.jam");
        std::fs::write(&big, vec![b'#'; 101]).unwrap();
        let e = read_text(&big, 100, "a .jam file").unwrap_err();
        assert!(
            e.contains("larger than 100 bytes") && e.contains("big.jam"),
            "{e}"
        );
        std::fs::write(&big, vec![b'#'; 100]).unwrap();
        assert_eq!(read_text(&big, 100, "a .jam file").unwrap().len(), 100);
        let bad = d.join("bad.jam");
        std::fs::write(&bad, b"line one\nab\xffc\n").unwrap();
        let e = read_text(&bad, 100, "a .jam file").unwrap_err();
        assert!(
            e.contains("bad.jam:2:3:") && e.contains("0xff") && e.contains("offset 11"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
