//! Limits of what `jam check` and `jam run` read and compile: only regular files of bounded
//! size and of UTF-8 text are read; a long chain is reported as too deep, not as a cycle;
//! percolation thresholds are unique and few; compile time grows linearly with the file;
//! control characters from a file are escaped when `jam check` echoes them.

use jam::program::{compile, compile_file};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const HEAD: &str =
    "sample { particles = 300; psd = mono(1 mm); density = 2650 kg/m^3; phi0 = 0.5; seed = 1 }\n\
    material { kn = 1e5 N/m; friction = 0.2 }\n";

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "jam-lang-limits-limits-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn first_error(src: &str, path: &Path) -> String {
    match compile(src, path) {
        Ok(_) => panic!("compiled: {src}"),
        Err(ds) => ds[0].render(),
    }
}

/// `f` in a thread, given `secs` seconds: a read that blocks (a FIFO) fails the test instead
/// of hanging it.
fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .expect("the read blocked")
}

fn mkfifo(p: &Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(p)
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

#[test]
fn devices_fifos_and_non_utf8_input_are_refused_before_reading() {
    let d = temp("reads");
    let t = Instant::now();
    let e = compile_file(Path::new("/dev/zero")).unwrap_err()[0].render();
    assert!(e.contains("/dev/zero is a device"), "{e}");
    // A size table and a producer that are a FIFO and a device: refused at once.
    let fifo = d.join("table.csv");
    mkfifo(&fifo);
    let src = "experiment \"t\"\nsample { particles = 300; psd = table \"table.csv\"; density = 2650 kg/m^3; phi0 = 0.5; seed = 1 }\n\
         material { kn = 1e5 N/m; friction = 0.2 }\npath { compress rate 1/s to phi = 0.6; }\n";
    let jam = d.join("t.jam");
    std::fs::write(&jam, src).unwrap();
    let e = within(10, move || compile_file(&jam).unwrap_err()[0].render());
    assert!(e.contains("FIFO") && e.contains("table.csv"), "{e}");
    let src = "experiment \"c\"\nsample from \"/dev/zero\" save \"s\"\nmaterial { kn = 1e5 N/m; friction = 0.2 }\n\
               path { relax until steps = 10; }\n";
    let e = first_error(src, &d.join("c.jam"));
    assert!(e.contains("/dev/zero is a device"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    // A byte that is not UTF-8: an error at its line and column, not a U+FFFD.
    let bad = d.join("bad.jam");
    let mut bytes = b"experiment \"x\"\n# caf".to_vec();
    bytes.push(0xe9);
    bytes.extend_from_slice(b"\n");
    std::fs::write(&bad, &bytes).unwrap();
    let e = compile_file(&bad).unwrap_err()[0].render();
    assert!(
        e.contains("bad.jam:2:6:") && e.contains("not UTF-8") && e.contains("0xe9"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

fn alias_chain(n: usize) -> String {
    let mut s = String::from("experiment \"chain\"\nlet a0 = 0.2\n");
    for i in 1..=n {
        s.push_str(&format!("let a{i} = $a{}\n", i - 1));
    }
    s.push_str(&HEAD.replace("friction = 0.2", &format!("friction = $a{n}")));
    s.push_str("path { compress rate 1/s to phi = 0.6; }\n");
    s
}

#[test]
fn a_deep_chain_is_reported_as_too_deep_and_a_loop_as_a_circle() {
    let p = Path::new("t.jam");
    let ok = compile(&alias_chain(15), p).unwrap_or_else(|d| panic!("{}", d[0].render()));
    assert_eq!(ok.runs[0].material.friction, 0.2);
    let e = first_error(&alias_chain(40), p);
    assert!(
        e.contains("more than 32 variables") && !e.contains("circle"),
        "{e}"
    );
    let circle = format!(
        "experiment \"c\"\nlet a = $b\nlet b = $a\n{}path {{ compress rate 1/s to phi = 0.6; }}\n",
        HEAD.replace("friction = 0.2", "friction = $a")
    );
    assert!(first_error(&circle, p).contains("circle"));
    // Nine experiments, each sampling from the one before: more than 8 deep.
    let d = temp("depth");
    std::fs::write(
        d.join("e0.jam"),
        format!(
            "experiment \"e0\"\n{HEAD}path {{ compress rate 1/s to phi = 0.6; save \"s\"; }}\n"
        ),
    )
    .unwrap();
    for i in 1..=9 {
        std::fs::write(
            d.join(format!("e{i}.jam")),
            format!(
                "experiment \"e{i}\"\nsample from \"e{}.jam\" save \"s\"\nmaterial {{ kn = 1e5 N/m; friction = 0.2 }}\n\
                 path {{ relax until steps = 10; save \"s\"; }}\n",
                i - 1
            ),
        )
        .unwrap();
    }
    assert!(compile_file(&d.join("e8.jam")).is_ok());
    let e = compile_file(&d.join("e9.jam")).unwrap_err()[0].render();
    assert!(
        e.contains("more than 8 deep") && !e.contains("cycle"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

fn with_percolation(list: &str) -> String {
    format!(
        "experiment \"p\"\n{HEAD}path {{ compress rate 1/s to phi = 0.6; }}\ndetect {{ percolation = {list} }}\n"
    )
}

#[test]
fn percolation_thresholds_are_unique_and_at_most_eight() {
    let p = Path::new("t.jam");
    let ok = compile(&with_percolation("[1, 1.5, 2.2]"), p).unwrap();
    assert_eq!(ok.runs[0].detect.percolation_k, vec![1.0, 1.5, 2.2]);
    let e = first_error(&with_percolation("[1.0, 1.0, 1]"), p);
    assert!(e.contains("given twice") && e.contains("perc_k1_x"), "{e}");
    // The location is the second 1.0: line 4 (`detect`), its column.
    assert!(e.contains("t.jam:5:30"), "{e}");
    let nine: Vec<String> = (1..=9).map(|i| format!("{i}")).collect();
    let e = first_error(&with_percolation(&format!("[{}]", nine.join(", "))), p);
    assert!(e.contains("at most 8 percolation thresholds"), "{e}");
    assert!(compile(&with_percolation(&format!("[{}]", nine[..8].join(", "))), p).is_ok());
}

#[test]
fn jam_check_escapes_control_characters_it_echoes() {
    let d = temp("escape");
    let f = d.join("e.jam");
    std::fs::write(
        &f,
        format!("experiment \"\u{1b}[2J\u{1b}[31mred\u{7}\"\n{HEAD}path {{ compress rate 1/s to phi = 0.6; }}\n"),
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_jam"))
        .arg("check")
        .arg(&f)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(!out.contains('\u{1b}') && !out.contains('\u{7}'), "{out:?}");
    assert!(out.contains("\\u{1b}[2J\\u{1b}[31mred\\u{7}"), "{out}");
    let _ = std::fs::remove_dir_all(&d);
}

fn statements(n: usize) -> String {
    let mut s = format!("experiment \"big\"\n{HEAD}path {{\n");
    for _ in 0..n {
        s.push_str("relax until steps = 10;\n");
    }
    s + "}\n"
}

/// Compiling was quadratic in the number of statements (each stage's line was found by
/// counting the newlines before it): 20k statements took 22 s in a debug build. Ten times the
/// statements must now take about ten times as long, not a hundred.
#[test]
fn compile_time_grows_linearly_with_the_statements() {
    let p = Path::new("t.jam");
    let time = |n: usize| {
        let src = statements(n);
        let t = Instant::now();
        let prog = compile(&src, p).unwrap_or_else(|d| panic!("{}", d[0].render()));
        assert_eq!(prog.runs[0].stages.len(), n);
        t.elapsed().as_secs_f64()
    };
    let small = time(10_000).max(1e-3);
    let large = time(100_000);
    eprintln!("10k statements {small:.3} s, 100k {large:.3} s");
    assert!(
        large < 25.0 * small,
        "10k statements {small:.3} s, 100k {large:.3} s"
    );
    // Under a second optimised; a debug build (no optimisation, overflow checks) is slower.
    let limit_s = if cfg!(debug_assertions) { 10.0 } else { 1.0 };
    assert!(large < limit_s, "100k statements took {large:.3} s");
}
