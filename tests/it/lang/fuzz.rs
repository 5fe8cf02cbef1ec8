//! No input makes the front end panic: arbitrary strings, strings built from the grammar's own
//! characters and words, mutations of the valid experiment files, and the classic hostile
//! inputs (empty, binary junk, 1 MB of nesting, an unterminated string). Each must give either
//! a program or diagnostics whose position lies inside the text.

use jam::program::{compile, compile_with_overrides, Overrides};
use proptest::prelude::*;
use std::path::Path;

/// Compiles and checks that every diagnostic points inside the text and renders.
fn never_panics(src: &str) {
    let path = Path::new("experiments/paper/fuzz.jam");
    if let Err(ds) = compile(src, path) {
        assert!(!ds.is_empty());
        for d in ds {
            if d.file == path.display().to_string() {
                assert!(d.span.start <= src.len() && d.span.end <= src.len());
                assert!(d.line >= 1 && d.line <= src.matches('\n').count() + 1);
            }
            let r = d.render();
            assert!(r.contains("error: "));
        }
    }
}

fn valid_files() -> Vec<String> {
    let mut v: Vec<String> = [
        "experiments/paper/g1_frictionless_isotropic.jam",
        "experiments/paper/g2_frictional_isotropic.jam",
        "experiments/paper/g3_shear_jamming.jam",
        "experiments/paper/g4_cyclic_liquefaction.jam",
        "experiments/paper/g5_static_liquefaction.jam",
        "experiments/quickstart.jam",
    ]
    .iter()
    .map(|p| std::fs::read_to_string(p).expect("experiment file"))
    .collect();
    v.push(std::fs::read_to_string("tests/lang/spec/sweep_example.jam").unwrap());
    v
}

const WORDS: &[&str] = &[
    "experiment",
    "\"x\"",
    "sample",
    "material",
    "path",
    "record",
    "every",
    "detect",
    "sweep",
    "zip",
    "let",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ";",
    ",",
    "=",
    "<",
    ">",
    "$",
    "$a",
    "..",
    "1..4",
    "compress",
    "decompress",
    "relax",
    "quench",
    "consolidate",
    "triaxial",
    "cyclic",
    "shear",
    "simple",
    "xz",
    "set",
    "save",
    "rate",
    "to",
    "until",
    "or",
    "abs",
    "max",
    "jammed",
    "unjammed",
    "phi",
    "p",
    "q",
    "eps_a",
    "cycles",
    "steps",
    "strain",
    "omega",
    "constant",
    "volume",
    "lateral",
    "mean",
    "held",
    "from",
    "lammps",
    "mono",
    "table",
    "local",
    "auto",
    "10pi",
    "pi",
    "0.5",
    "-3",
    "1e8",
    "1e999",
    "5/s",
    "kPa",
    "N/m",
    "kg/m^3",
    "%",
    "m/s",
    "Hz",
    "mm",
    "#",
    "\n",
    " ",
    "\"",
    "µ",
    "\u{0}",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, .. ProptestConfig::default() })]

    #[test]
    fn arbitrary_strings(s in any::<String>()) {
        never_panics(&s);
    }

    #[test]
    fn token_soup(tokens in prop::collection::vec(prop::sample::select(WORDS), 0..60)) {
        never_panics(&tokens.join(" "));
        never_panics(&tokens.concat());
    }

    #[test]
    fn mutated_valid_files(
        which in 0usize..7,
        edits in prop::collection::vec((any::<prop::sample::Index>(), 0u8..3, prop::sample::select(WORDS)), 1..6),
    ) {
        let mut s = valid_files()[which].clone();
        for (at, kind, word) in edits {
            let mut i = at.index(s.len() + 1);
            while !s.is_char_boundary(i) {
                i -= 1;
            }
            match kind {
                0 => s.insert_str(i, word),
                1 => {
                    let mut j = (i + word.len()).min(s.len());
                    while !s.is_char_boundary(j) {
                        j -= 1;
                    }
                    s.replace_range(i..j, "");
                }
                _ => {
                    let mut j = (i + 1).min(s.len());
                    while !s.is_char_boundary(j) {
                        j += 1;
                    }
                    s.replace_range(i..j, word);
                }
            }
        }
        never_panics(&s);
    }

    #[test]
    fn arbitrary_overrides(key in "[a-z_]{1,12}", value in any::<String>()) {
        let src = &valid_files()[3];
        let o = Overrides { set: vec![(key.clone(), value.clone())], sweep: vec![(key, value)] };
        let _ = compile_with_overrides(src, Path::new("experiments/paper/g4.jam"), &o);
    }
}

#[test]
fn hostile_inputs() {
    never_panics("");
    never_panics("\n\n\n");
    never_panics("experiment \"never closed\nsample {");
    never_panics("experiment \"x");
    let junk: String = (0..4096u32)
        .map(|i| char::from_u32((i * 7919) % 0xD7FF).unwrap_or('x'))
        .collect();
    never_panics(&junk);
    let bytes: Vec<u8> = (0..65536u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
        .collect();
    never_panics(&String::from_utf8_lossy(&bytes));
    // 1 MB of nested braces, brackets, parentheses: the grammar is not recursive.
    never_panics(&"{".repeat(1 << 20));
    never_panics(&format!("experiment \"x\"\nsample {}", "{".repeat(1 << 20)));
    never_panics(&format!(
        "experiment \"x\"\nlet a = {}",
        "[".repeat(1 << 20)
    ));
    never_panics(&format!(
        "experiment \"x\"\nlet a = mono{}",
        "(".repeat(1 << 20)
    ));
    never_panics(&format!(
        "path {{ compress until {} }}",
        "abs(".repeat(1 << 18)
    ));
    // A long chain of references, and references in a circle.
    let mut chain = String::from("experiment \"x\"\nlet v0 = 0.1\n");
    for i in 1..200 {
        chain.push_str(&format!("let v{i} = $v{}\n", i - 1));
    }
    chain.push_str("sample { particles = 10; psd = mono(1 mm); phi0 = 0.5 }\nmaterial { kn = 1e8 N/m; friction = $v199 }\npath { relax; }\n");
    never_panics(&chain);
    never_panics("experiment \"x\"\nlet a = $b\nlet b = $a\nsample { particles = 10; psd = mono(1 mm); phi0 = $a }\nmaterial { kn = 1e8 N/m }\npath { relax; }\n");
    // Huge numbers and ranges.
    never_panics("experiment \"x\"\nsample { particles = 99999999999999999999999; psd = mono(1e-999 mm); phi0 = 0.5 }\nmaterial { kn = 1e8 N/m }\npath { relax; }\nsweep { seed = 0..99999999999999999999 }\n");
    // Too large a file is refused, not parsed.
    let big = "#".repeat(5 << 20);
    let e = compile(&big, Path::new("big.jam")).unwrap_err();
    assert!(e[0].message.contains("at most"), "{}", e[0].render());
}
