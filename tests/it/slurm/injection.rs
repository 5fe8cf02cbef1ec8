//! Hostile words in every user-supplied field of `jam run --executor slurm`: a newline, `%`,
//! quotes and `$()` in `--partition`, `--time`, `--sbatch-arg`, `--out` and the file names.
//! A field that would change the script's meaning is refused before anything is written; the
//! others reach the script quoted, so that running it executes nothing but `jam`, with the
//! words verbatim.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const PRODUCER: &str = "tests/slurm/producer.jam";

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-slurm-injection-slurm-inj-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn jam(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_jam"))
        .args(args)
        .output()
        .expect("jam")
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn dry_run(file: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        file,
        "--executor",
        "slurm",
        "--out",
        out.to_str().unwrap(),
        "--dry-run",
    ];
    args.extend_from_slice(extra);
    jam(&args)
}

#[test]
fn a_control_character_or_percent_in_a_slurm_option_is_refused() {
    let d = temp("refuse");
    let out = d.join("out");
    let payload = format!("touch {}", d.join("PWNED").display());
    let cases: Vec<(String, String)> = vec![
        ("--partition".into(), format!("debug\n{payload}")),
        ("--partition".into(), "debug%j".into()),
        ("--partition".into(), "debug $(id)".into()),
        ("--time".into(), format!("1:00:00\n{payload}")),
        ("--time".into(), "1:00:00%x".into()),
        ("--sbatch-arg".into(), format!("--account=a\n{payload}")),
        ("--sbatch-arg".into(), format!("--account=a\r{payload}")),
        ("--sbatch-arg".into(), "account=a".into()),
    ];
    for (flag, value) in &cases {
        let o = dry_run(PRODUCER, &out, &[&format!("{flag}={value}")]);
        let s = text(&o);
        assert_eq!(o.status.code(), Some(2), "{flag} {value:?}: {s}");
        assert!(s.contains(flag.as_str()), "{flag} {value:?}: {s}");
        assert!(
            !s.contains("#!/bin/bash"),
            "{flag} {value:?} wrote a script: {s}"
        );
        assert!(!s.contains('\u{1b}'), "{s}");
    }
    assert!(!d.join("PWNED").exists());
    assert!(!out.exists());
}

/// The script with `jam` replaced by a stand-in that prints its arguments, one per line.
fn run_script(script: &str, exe: &str, dir: &Path) -> Output {
    let echo = dir.join("echo-args");
    std::fs::write(
        &echo,
        "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\"; done\n",
    )
    .unwrap();
    Command::new("chmod").arg("+x").arg(&echo).status().unwrap();
    let script = script.replacen(
        &format!("exec {exe} "),
        &format!("exec {} ", echo.display()),
        1,
    );
    let path = dir.join("task.sbatch");
    std::fs::write(&path, script).unwrap();
    Command::new("bash")
        .arg(&path)
        .current_dir(dir)
        .env("SLURM_ARRAY_TASK_ID", "0")
        .output()
        .unwrap()
}

#[test]
fn quotes_dollars_and_percent_reach_the_script_verbatim_and_run_nothing() {
    let d = temp("verbatim");
    // A file name and a results folder with a quote, a `$()` and a `%`.
    let name = "it's \"$(touch PWNED)\" 100%.jam";
    let file = d.join(name);
    std::fs::copy(PRODUCER, &file).unwrap();
    let out = d.join("out%j");
    let sbatch_arg = "--comment=$(touch PWNED) 'q' %j";
    let o = dry_run(
        file.to_str().unwrap(),
        &out,
        &[
            "--partition=debug",
            "--time=0:05:00",
            &format!("--sbatch-arg={sbatch_arg}"),
        ],
    );
    let s = text(&o);
    assert!(o.status.success(), "{s}");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    // The level-0 script: from its first line to the line after its `exec`.
    let start = stdout.find("#!/bin/bash").unwrap();
    let end = start + stdout[start..].find("\nexec ").unwrap();
    let end = end + 1 + stdout[end + 1..].find('\n').unwrap() + 1;
    let script = &stdout[start..end];
    let plain = [
        "set -eu",
        "cpus=\"${SLURM_CPUS_PER_TASK:-1}\"",
        "export RAYON_NUM_THREADS=\"$cpus\"",
    ];
    for line in script.lines() {
        assert!(
            line.starts_with('#') || plain.contains(&line) || line.starts_with("exec "),
            "a bare shell line in the script: {line:?}\n{script}"
        );
    }
    // Slurm expands `%` in --output: the folder's own `%` is doubled, jam's patterns are not.
    let out_line = script
        .lines()
        .find(|l| l.starts_with("#SBATCH --output="))
        .unwrap();
    assert!(out_line.contains("/out%%j/.jam-plan/logs/"), "{out_line}");
    assert!(out_line.ends_with("-%A_%a.out"), "{out_line}");
    assert!(
        script.contains(&format!("#SBATCH {sbatch_arg}\n")),
        "{script}"
    );
    // Run it: nothing but the stand-in runs, and it gets every word as given.
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_jam")).unwrap();
    let r = run_script(script, &exe.to_string_lossy(), &d);
    let args = String::from_utf8_lossy(&r.stdout).into_owned();
    assert!(r.status.success(), "{}", text(&r));
    let args: Vec<&str> = args.lines().collect();
    assert_eq!(args[0], "run");
    assert_eq!(args[1], file.to_str().unwrap());
    let o_at = args.iter().position(|a| *a == "--out").unwrap();
    assert_eq!(args[o_at + 1], out.to_str().unwrap());
    assert!(args.last().unwrap().ends_with(":0:0"), "{args:?}");
    assert!(!d.join("PWNED").exists(), "the script ran a payload");
}
