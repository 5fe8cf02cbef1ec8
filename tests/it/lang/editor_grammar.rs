//! The TextMate grammar of `.jam` files (`editors/jam.tmLanguage.json`), checked against the
//! language it highlights: every keyword of `grammar/jam.pest` and every unit of the unit table
//! gets its scope, and the shipped experiments tokenise with comments, strings and keywords
//! where they are. TextMate scans a line by taking, at each position, the earliest match of
//! its patterns (the first pattern on a tie); the scanner below does the same.

use crate::experiments_compile::jam_files;
use regex::Regex;
use std::path::Path;

/// One pattern: its regex and the scope of the whole match or of capture groups.
struct Rule {
    re: Regex,
    name: Option<String>,
    captures: Vec<(usize, String)>,
}

/// A scoped piece of a line: byte range and scope.
type Token = (usize, usize, String);

fn grammar() -> serde_json::Value {
    let text = std::fs::read_to_string("editors/jam.tmLanguage.json").expect("grammar file");
    serde_json::from_str(&text).expect("the grammar is JSON")
}

/// The top-level patterns in order, with `include`s resolved from the repository.
fn rules(g: &serde_json::Value) -> Vec<Rule> {
    g["patterns"]
        .as_array()
        .expect("patterns")
        .iter()
        .map(|p| {
            let key = p["include"]
                .as_str()
                .expect("include")
                .trim_start_matches('#');
            let r = &g["repository"][key];
            let re = r["match"]
                .as_str()
                .unwrap_or_else(|| panic!("{key}: no match"));
            let captures = r["captures"]
                .as_object()
                .map(|c| {
                    c.iter()
                        .map(|(i, s)| (i.parse().unwrap(), s["name"].as_str().unwrap().into()))
                        .collect()
                })
                .unwrap_or_default();
            Rule {
                re: Regex::new(re).unwrap_or_else(|e| panic!("{key}: {e}")),
                name: r["name"].as_str().map(String::from),
                captures,
            }
        })
        .collect()
}

fn scan(line: &str, rules: &[Rule]) -> Vec<Token> {
    let mut tokens = Vec::new();
    let mut pos = 0;
    while pos < line.len() {
        let best = rules
            .iter()
            .filter_map(|r| r.re.captures_at(line, pos).map(|c| (c, r)))
            .min_by_key(|(c, _)| c.get(0).unwrap().start());
        let Some((caps, rule)) = best else { break };
        let whole = caps.get(0).unwrap();
        if let Some(name) = &rule.name {
            tokens.push((whole.start(), whole.end(), name.clone()));
        }
        for (i, name) in &rule.captures {
            if let Some(m) = caps.get(*i) {
                tokens.push((m.start(), m.end(), name.clone()));
            }
        }
        pos = if whole.end() > whole.start() {
            whole.end()
        } else {
            whole.start()
                + line[whole.start()..]
                    .chars()
                    .next()
                    .map_or(1, char::len_utf8)
        };
    }
    tokens
}

/// The keywords of the language: the literals of the `k_…` rules of its pest grammar.
fn keywords() -> Vec<String> {
    let pest = std::fs::read_to_string("grammar/jam.pest").unwrap();
    let lit = Regex::new(r#""([a-z_]+)""#).unwrap();
    let mut words: Vec<String> = pest
        .lines()
        .filter(|l| l.starts_with("k_"))
        .flat_map(|l| {
            lit.captures_iter(l)
                .map(|c| c[1].to_string())
                .collect::<Vec<_>>()
        })
        .collect();
    words.sort();
    words.dedup();
    assert!(words.len() > 40, "{words:?}");
    words
}

fn is_keyword_scope(scope: &str) -> bool {
    scope.starts_with("keyword") || scope.starts_with("constant.language")
}

#[test]
fn every_keyword_of_the_language_is_highlighted() {
    let rules = rules(&grammar());
    for w in keywords().iter().map(String::as_str).chain(["pi"]) {
        let line = format!("x {w} y");
        let tokens = scan(&line, &rules);
        assert!(
            tokens
                .iter()
                .any(|(s, e, scope)| (*s, *e) == (2, 2 + w.len()) && is_keyword_scope(scope)),
            "`{w}` is not highlighted as a keyword: {tokens:?}"
        );
    }
}

#[test]
fn every_unit_follows_its_number() {
    let rules = rules(&grammar());
    for unit in jam::lang::units::UNITS.iter().map(|u| u.name) {
        let line = format!("kn = 2.5e3 {unit};");
        let tokens = scan(&line, &rules);
        let scoped = |text: &str, scope: &str| {
            tokens
                .iter()
                .any(|(s, e, sc)| &line[*s..*e] == text && sc == scope)
        };
        assert!(
            scoped("2.5e3", "constant.numeric.jam"),
            "{line}: {tokens:?}"
        );
        assert!(scoped(unit, "keyword.other.unit.jam"), "{line}: {tokens:?}");
    }
}

#[test]
fn shipped_experiments_tokenise_as_the_language_reads_them() {
    let rules = rules(&grammar());
    let words = keywords();
    let word = Regex::new(r"[A-Za-z_][A-Za-z0-9_]*").unwrap();
    let mut files = Vec::new();
    jam_files(Path::new("experiments"), &mut files);
    assert!(files.len() >= 10, "{files:?}");
    let mut keywords_seen = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let at = format!("{}:{}", f.display(), n + 1);
            let tokens = scan(line, &rules);
            let inside = |i: usize, scope: &str| {
                tokens
                    .iter()
                    .any(|(s, e, sc)| *s <= i && i < *e && sc.starts_with(scope))
            };
            let quoted = |i: usize| inside(i, "string") || inside(i, "comment");
            // A `#` outside a string starts a comment that runs to the end of the line.
            if let Some(i) = line
                .char_indices()
                .map(|(i, _)| i)
                .find(|&i| line[i..].starts_with('#') && !inside(i, "string"))
            {
                assert!(
                    tokens
                        .iter()
                        .any(|(s, e, sc)| *s == i && *e == line.len() && sc.starts_with("comment")),
                    "{at}: the comment is not scoped: {tokens:?}"
                );
            }
            // Every keyword outside strings and comments is highlighted as one.
            for m in word.find_iter(line) {
                if quoted(m.start()) || !words.iter().any(|w| w == m.as_str()) {
                    continue;
                }
                keywords_seen += 1;
                assert!(
                    tokens
                        .iter()
                        .any(|(s, e, sc)| (*s, *e) == (m.start(), m.end()) && is_keyword_scope(sc)),
                    "{at}: `{}` is not highlighted: {tokens:?}",
                    m.as_str()
                );
            }
        }
    }
    assert!(
        keywords_seen > 200,
        "only {keywords_seen} keywords in the experiments"
    );
}
