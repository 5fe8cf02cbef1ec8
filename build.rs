//! Build script: records the git commit the binary was built from (`JAM_GIT_COMMIT`, written
//! into every run's `run.toml`), with `-dirty` when tracked files differ from that commit.
//! Outside a git checkout (a source tarball) nothing is recorded and run.toml says so by
//! leaving `git_commit` out. An explicit `JAM_GIT_COMMIT` in the environment wins.

use std::path::Path;
use std::process::Command;

/// Runs git without letting it write: a plain `git status` refreshes `.git/index` (in a fresh
/// clone every entry is racily clean, so it always does), which would make cargo rerun this
/// script, and rebuild jam, at the next command.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .env("GIT_OPTIONAL_LOCKS", "0")
        .args(args)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    println!("cargo:rerun-if-env-changed=JAM_GIT_COMMIT");
    for p in ["src", "grammar", "Cargo.toml", "Cargo.lock", "build.rs"] {
        println!("cargo:rerun-if-changed={p}");
    }
    if let Ok(explicit) = std::env::var("JAM_GIT_COMMIT") {
        println!("cargo:rustc-env=JAM_GIT_COMMIT={explicit}");
        return;
    }
    let Some(commit) = git(&["rev-parse", "HEAD"]) else {
        return;
    };
    // Rerun when HEAD moves (a commit, a checkout). Edits to the sources are watched above; the
    // index is not watched, since staging changes no byte of the binary.
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        let head = Path::new(&dir).join("HEAD");
        if head.exists() {
            println!("cargo:rerun-if-changed={}", head.display());
        }
    }
    if let Some(dir) = git(&["rev-parse", "--git-common-dir"]) {
        for f in ["refs/heads", "packed-refs"] {
            let p = Path::new(&dir).join(f);
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
    }
    let dirty =
        git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let suffix = if dirty { "-dirty" } else { "" };
    println!("cargo:rustc-env=JAM_GIT_COMMIT={commit}{suffix}");
}
