//! `jam check` as a user runs it: exit codes, the summary on stdout, diagnostics on stderr,
//! `--json`, `--set` and `--sweep`.

use std::process::Command;

fn jam(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_jam"))
        .args(args)
        .output()
        .expect("run jam");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn check_a_good_file_prints_a_summary_and_exits_zero() {
    let (code, out, err) = jam(&["check", "experiments/paper/g4_cyclic_liquefaction.jam"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("2 runs (q_cyc=10kPa; q_cyc=5kPa)"), "{out}");
    assert!(
        out.contains("consolidate [xyz: servo to 100000 Pa"),
        "{out}"
    );
    assert!(
        out.contains("cyclic [xy: constant volume; z: q = 10000 Pa"),
        "{out}"
    );
    assert!(
        out.contains("until unjammed or |eps_a_stage| > 0.05 or cycle = 50"),
        "{out}"
    );
    assert!(out.contains("record every 0.001 cycles"), "{out}");
    assert!(err.is_empty(), "{err}");
}

#[test]
fn check_a_bad_file_prints_the_diagnostic_and_exits_nonzero() {
    let f = "tests/lang/errors/compress_below_phi0.jam";
    let (code, out, err) = jam(&["check", "experiments/quickstart.jam", f]);
    assert_eq!(code, 1);
    assert!(
        out.contains("quickstart"),
        "the good file is still summarised: {out}"
    );
    assert!(err.contains(&format!("{f}:5:29")), "{err}");
    assert!(
        err.contains("path { compress rate 5/s to phi = 0.4; }"),
        "{err}"
    );
    assert!(err.contains("^^^^^^^^^"), "{err}");
    assert!(err.contains("help: use 'decompress'"), "{err}");
}

#[test]
fn json_is_the_compiled_programs() {
    let (code, out, err) = jam(&["check", "--json", "experiments/paper/g3_shear_jamming.jam"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    let run = &v[0]["runs"][0];
    assert_eq!(run["stages"][0]["kind"], "triaxial");
    assert_eq!(run["stages"][0]["control"]["axes"][2]["rate_per_s"], 0.85);
    assert_eq!(run["depends_on"]["save_label"], "phi_0.6164");
    // The JSON reads back into the typed program.
    let back: Vec<jam::program::Program> = serde_json::from_str(&out).expect("round trip");
    assert_eq!(
        back[0].runs[0].record,
        jam::program::RecordRule::Strain { dstrain: 1e-4 }
    );
}

#[test]
fn set_and_sweep_from_the_command_line() {
    let (code, out, err) = jam(&[
        "check",
        "experiments/quickstart.jam",
        "--set",
        "friction=0",
        "--sweep",
        "seed=1..3",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("3 runs (seed=1; seed=2; seed=3)"), "{out}");
    assert!(out.contains("friction = 0\n"), "{out}");
    let (code, _, err) = jam(&["check", "experiments/quickstart.jam", "--set", "friction"]);
    assert_eq!(code, 2);
    assert!(err.contains("key=value"), "{err}");
    let (code, _, err) = jam(&["check", "no/such/file.jam"]);
    assert_eq!(code, 1);
    assert!(err.contains("cannot read"), "{err}");
}

#[test]
fn check_summary_gives_stop_values_with_their_units() {
    let (code, out, err) = jam(&["check", "experiments/quickstart.jam"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("until p > 2000000 Pa"), "{out}");
    assert!(out.contains("until phi = 0.55 ("), "φ has no unit: {out}");
}

#[test]
fn quiet_prints_errors_only() {
    let (code, out, err) = jam(&["check", "--quiet", "experiments/quickstart.jam"]);
    assert_eq!((code, out.as_str(), err.as_str()), (0, "", ""));
    let f = "tests/lang/errors/compress_below_phi0.jam";
    let (code, out, err) = jam(&["-q", "check", f]);
    assert_eq!((code, out.as_str()), (1, ""));
    assert!(err.contains(&format!("{f}:5:29")), "{err}");
}

#[test]
fn completions_are_scripts_for_the_shell() {
    let (code, out, err) = jam(&["completions", "bash"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("complete -F") && out.contains("jam"), "{out}");
    for sub in ["check", "run", "figures", "diagram", "table", "status"] {
        assert!(out.contains(sub), "no `{sub}` in the bash script");
    }
    let (code, out, _) = jam(&["completions", "zsh"]);
    assert!(code == 0 && out.starts_with("#compdef jam"), "{out}");
    let (code, _, err) = jam(&["completions", "tcsh"]);
    assert_eq!(code, 2, "an unknown shell is a usage error: {err}");
}

#[test]
fn status_of_a_missing_folder_is_an_error() {
    let (code, out, err) = jam(&["status", "results/no-such-folder-here"]);
    assert_eq!(code, 1, "{out}");
    assert!(err.contains("no such results folder"), "{err}");
}

#[test]
fn a_command_line_sweep_repeating_the_files_keeps_its_run_ids() {
    let ids = |extra: &[&str]| {
        let mut args = vec!["check", "--json", "tests/batch/sweep.jam"];
        args.extend_from_slice(extra);
        let (code, out, err) = jam(&args);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v[0]["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["id"].as_str().unwrap().to_string())
            .collect::<Vec<_>>()
    };
    let own = ids(&[]);
    assert_eq!(own.len(), 4, "{own:?}");
    assert_eq!(ids(&["--sweep", "friction=[0, 0.2]"]), own);
    assert_eq!(ids(&["--sweep", "seed=1..2"]), own);
    let changed = ids(&["--sweep", "friction=[0, 0.5]"]);
    assert_eq!(changed.len(), 4);
    assert!(
        changed[0].starts_with("friction=0,") && changed[2].starts_with("friction=0.5,"),
        "{changed:?}"
    );
}
