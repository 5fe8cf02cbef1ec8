//! The `jam` binary: a thin shell over [`jam::cli`].

fn main() -> std::process::ExitCode {
    jam::cli::main()
}
