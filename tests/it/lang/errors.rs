//! Walks the corpus of malformed and invalid `.jam` files in `tests/lang/errors/`. The first
//! line of each is `# expect: LINE:COLUMN key words…`: compiling the file must fail with a
//! diagnostic at exactly that line and column whose message (and help) contain every key word,
//! rendered with `file:line:col`, the line and a caret, and without grammar rule names.

use jam::program::compile_file;
use std::path::Path;

#[test]
fn every_corpus_file_fails_where_and_how_it_says() {
    let dir = Path::new("tests/lang/errors");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("corpus folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "jam"))
        .collect();
    files.sort();
    assert!(files.len() >= 40, "only {} corpus files", files.len());
    let mut failures = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).expect("read");
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| {
                panic!(
                    "{}: first line must be '# expect: L:C words'",
                    path.display()
                )
            });
        let (pos, words) = expect.split_once(' ').unwrap_or((expect, ""));
        let (line, col) = pos.split_once(':').expect("L:C");
        let (line, col): (usize, usize) = (line.parse().unwrap(), col.parse().unwrap());
        let diags = match compile_file(path) {
            Ok(_) => {
                failures.push(format!("{}: compiled, but should fail", path.display()));
                continue;
            }
            Err(d) => d,
        };
        let found = diags.iter().find(|d| {
            let text =
                format!("{} {}", d.message, d.hint.clone().unwrap_or_default()).to_lowercase();
            d.line == line
                && d.column == col
                && words
                    .split_whitespace()
                    .all(|w| text.contains(w.to_lowercase().trim_matches('\'')))
        });
        match found {
            Some(d) => {
                let r = d.render();
                let loc = format!("{}:{line}:{col}", path.display());
                assert!(r.contains(&loc), "{r}");
                assert!(r.contains('^'), "{r}");
                for rule_name in ["_st", "stop_atom", "kv_block", "Rule", "EOI", "k_"] {
                    assert!(!d.message.contains(rule_name), "grammar words in: {r}");
                }
            }
            None => failures.push(format!(
                "{}: expected {line}:{col} '{words}', got:\n{}",
                path.display(),
                diags.iter().map(|d| d.render()).collect::<String>()
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} failed:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}
