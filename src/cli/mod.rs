//! Command-line interface: argument parsing and exit codes; all work is done by the library.

use std::process::ExitCode;

/// Entry point of the `jam` binary.
pub fn main() -> ExitCode {
    eprintln!("jam: no commands yet");
    ExitCode::FAILURE
}
