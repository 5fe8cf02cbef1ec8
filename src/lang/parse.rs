//! Text → syntax tree: the pest grammar (`grammar/jam.pest`), one `parse_<rule>` function per
//! rule, and the translation of pest's failures into messages a user understands.
//!
//! Owns: the grammar's `Rule` enum and everything that looks at pest pairs. May not touch:
//! meaning (units, defaults, checks), which belongs to [`crate::program::compile`](mod@crate::program::compile).

use super::ast::*;
use super::diagnostic::Diagnostic;
use pest::error::{ErrorVariant, InputLocation};
use pest::iterators::Pair;
use pest::Parser;

/// The pest parser generated from `grammar/jam.pest`.
#[derive(pest_derive::Parser)]
#[grammar = "../grammar/jam.pest"]
pub struct JamParser;

/// Largest input accepted, in bytes (a `.jam` file is a page of text; this bounds the work
/// spent on junk).
pub const MAX_SOURCE_BYTES: usize = 4 << 20;

/// Parses a whole `.jam` file. `file` is the name used in diagnostics.
pub fn parse_source(file: &str, source: &str) -> Result<File, Diagnostic> {
    if source.len() > MAX_SOURCE_BYTES {
        return Err(Diagnostic::new(
            file,
            source,
            Span::new(0, 0),
            format!(
                "this file is {} bytes long; a .jam file may be at most {} bytes",
                source.len(),
                MAX_SOURCE_BYTES
            ),
        ));
    }
    if let Some(at) = source.find('\0') {
        return Err(Diagnostic::new(
            file,
            source,
            Span::new(at, at + 1),
            "this file contains a NUL byte: it is not a text file",
        )
        .with_hint("check that you passed the .jam file and not a binary"));
    }
    let mut pairs =
        JamParser::parse(Rule::file, source).map_err(|e| syntax_error(file, source, e))?;
    let file_pair = pairs.next().expect("the file rule always yields one pair");
    let parsed = parse_file(file_pair);
    check_one_setting_per_line(file, source, &parsed)?;
    Ok(parsed)
}

/// Parses a value given on the command line (`--set friction=0.1`, `--sweep seed=1..8`).
/// `label` names it in diagnostics.
pub fn parse_override_value(label: &str, text: &str) -> Result<Value, Diagnostic> {
    let mut pairs =
        JamParser::parse(Rule::override_value, text).map_err(|e| syntax_error(label, text, e))?;
    let pair = pairs.next().expect("override_value yields one pair");
    let value = pair
        .into_inner()
        .find(|p| p.as_rule() == Rule::value)
        .expect("override_value contains a value");
    Ok(parse_value(value))
}

/// The span of a pair without the whitespace and comments pest's implicit skipping leaves at
/// its end (a rule ending in `?` or `*` keeps what it skipped before the missing part).
fn span_of(pair: &Pair<Rule>) -> Span {
    let s = pair.as_span();
    Span::new(s.start(), s.start() + content_end(s.as_str()))
}

/// Byte length of `text` up to its last character that is neither whitespace nor in a comment.
fn content_end(text: &str) -> usize {
    let (mut in_string, mut in_comment, mut end) = (false, false, 0);
    for (i, c) in text.char_indices() {
        if in_comment {
            in_comment = c != '\n';
        } else if c == '#' && !in_string {
            in_comment = true;
        } else {
            if c == '"' {
                in_string = !in_string;
            }
            if !c.is_whitespace() && c != '\u{FEFF}' {
                end = i + c.len_utf8();
            }
        }
    }
    end
}

/// Inner pairs that carry meaning (keyword tokens dropped).
fn children(pair: Pair<Rule>) -> Vec<Pair<Rule>> {
    pair.into_inner()
        .filter(|p| !is_keyword(p.as_rule()))
        .collect()
}

fn is_keyword(rule: Rule) -> bool {
    format!("{rule:?}").starts_with("k_")
}

fn parse_file(pair: Pair<Rule>) -> File {
    let mut items = Vec::new();
    for p in pair.into_inner() {
        let item = match p.as_rule() {
            Rule::experiment_decl => parse_experiment_decl(p),
            Rule::let_decl => parse_let_decl(p),
            Rule::sample_block => parse_sample_block(p),
            Rule::material_block => Item::Material(parse_kv_block(only(p))),
            Rule::detect_block => Item::Detect(parse_kv_block(only(p))),
            Rule::sweep_block => parse_sweep_block(p),
            Rule::record_decl => Item::Record(parse_record_decl(p)),
            Rule::dump_decl => Item::Dump(parse_dump_decl(p)),
            Rule::path_block => parse_path_block(p),
            _ => continue, // EOI
        };
        items.push(item);
    }
    File { items }
}

/// The single meaningful child of a pair.
fn only(pair: Pair<Rule>) -> Pair<Rule> {
    children(pair)
        .into_iter()
        .next()
        .expect("rule has one child")
}

fn parse_experiment_decl(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    Item::Experiment(parse_string(only(pair)), span)
}

fn parse_let_decl(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    let mut c = children(pair).into_iter();
    let key = parse_ident(c.next().expect("let name"));
    let value = parse_value(c.next().expect("let value"));
    Item::Let(Entry { key, value, span })
}

fn parse_sample_block(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    let inner = only(pair);
    let source = match inner.as_rule() {
        Rule::sample_from_lammps => SampleSource::FromLammps(parse_string(only(inner))),
        Rule::sample_from_save => {
            let mut c = children(inner).into_iter();
            let file = parse_string(c.next().expect("file"));
            let label = parse_string(c.next().expect("label"));
            SampleSource::FromSave { file, label }
        }
        _ => SampleSource::Generate(parse_kv_block(inner)),
    };
    Item::Sample(source, span)
}

fn parse_sweep_block(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    let mut zip = false;
    let mut block = None;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::k_zip => zip = true,
            Rule::kv_block => block = Some(parse_kv_block(p)),
            _ => {}
        }
    }
    Item::Sweep {
        zip,
        block: block.expect("sweep has a block"),
        span,
    }
}

fn parse_record_decl(pair: Pair<Rule>) -> RecordDecl {
    let span = span_of(&pair);
    let mut every = None;
    let mut axis = None;
    for p in children(pair) {
        match p.as_rule() {
            Rule::scalar => every = Some(parse_scalar(p)),
            Rule::record_axis => {
                let s = span_of(&p);
                axis = Some(Ident {
                    name: p.as_str().to_string(),
                    span: s,
                })
            }
            _ => {}
        }
    }
    RecordDecl {
        every: every.expect("record has an interval"),
        axis,
        span,
    }
}

/// `dump every …`: the interval and axis as [`parse_record_decl`] reads them, then the fields.
fn parse_dump_decl(pair: Pair<Rule>) -> DumpDecl {
    let span = span_of(&pair);
    let mut every = None;
    let mut axis = None;
    let mut fields = Vec::new();
    for p in children(pair) {
        match p.as_rule() {
            Rule::scalar => every = Some(parse_scalar(p)),
            Rule::record_axis => {
                axis = Some(Ident {
                    name: p.as_str().to_string(),
                    span: span_of(&p),
                })
            }
            Rule::dump_field => fields.push(Ident {
                name: p.as_str().trim().to_string(),
                span: span_of(&p),
            }),
            _ => {}
        }
    }
    let every = every.expect("dump has an interval");
    let end = axis.as_ref().map_or(every.span(), |a| a.span);
    DumpDecl {
        every: RecordDecl {
            every,
            axis,
            span: Span::new(span.start, end.end),
        },
        fields,
        span,
    }
}

fn parse_kv_block(pair: Pair<Rule>) -> Block {
    let span = span_of(&pair);
    let entries = pair
        .into_inner()
        .filter(|p| p.as_rule() == Rule::entry)
        .map(parse_entry)
        .collect();
    Block { entries, span }
}

fn parse_entry(pair: Pair<Rule>) -> Entry {
    let span = span_of(&pair);
    let mut c = pair.into_inner();
    let key = parse_ident(c.next().expect("key"));
    let value = parse_value(c.next().expect("value"));
    Entry { key, value, span }
}

fn parse_value(pair: Pair<Rule>) -> Value {
    let inner = only(pair);
    let span = span_of(&inner);
    match inner.as_rule() {
        Rule::range => parse_range(inner),
        Rule::list => Value::List {
            items: inner.into_inner().map(parse_scalar).collect(),
            span,
        },
        Rule::call => {
            let mut c = inner.into_inner();
            let name = parse_ident(c.next().expect("call name"));
            Value::Call {
                name,
                args: c.map(parse_scalar).collect(),
                span,
            }
        }
        Rule::tagged_list => Value::Tagged {
            terms: inner.into_inner().map(parse_tagged).collect(),
            span,
        },
        Rule::word => Value::Word(parse_ident(only(inner))),
        _ => Value::Scalar(parse_scalar(inner)),
    }
}

fn parse_range(pair: Pair<Rule>) -> Value {
    let span = span_of(&pair);
    let mut c = pair.into_inner();
    // Integers too long for i64 saturate; the compiler rejects out-of-range seeds anyway.
    let mut int = || {
        let s = c.next().expect("range bound").as_str();
        s.parse::<i64>().unwrap_or(if s.starts_with('-') {
            i64::MIN
        } else {
            i64::MAX
        })
    };
    let start = int();
    let end = int();
    Value::Range { start, end, span }
}

fn parse_tagged(pair: Pair<Rule>) -> Tagged {
    let span = span_of(&pair);
    let mut c = pair.into_inner();
    let tag = parse_ident(c.next().expect("tag"));
    let value = parse_scalar(c.next().expect("tagged value"));
    Tagged { tag, value, span }
}

fn parse_scalar(pair: Pair<Rule>) -> Scalar {
    let inner = if pair.as_rule() == Rule::scalar {
        only(pair)
    } else {
        pair
    };
    match inner.as_rule() {
        Rule::reference => {
            let span = span_of(&inner);
            Scalar::Ref(Ident {
                name: inner.as_str()[1..].to_string(),
                span,
            })
        }
        Rule::string => Scalar::Str(parse_string(inner)),
        _ => Scalar::Quantity(parse_quantity(inner)),
    }
}

fn parse_quantity(pair: Pair<Rule>) -> Quantity {
    let span = span_of(&pair);
    let mut number = "1".to_string();
    let mut pi = false;
    let mut unit = None;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::number => number = p.as_str().to_string(),
            Rule::pi_suffix => pi = true,
            Rule::unit => unit = Some(parse_ident(p)),
            _ => {}
        }
    }
    Quantity {
        number,
        pi,
        unit,
        span,
    }
}

fn parse_string(pair: Pair<Rule>) -> Str {
    let span = span_of(&pair);
    let s = pair.as_str();
    Str {
        value: s[1..s.len() - 1].to_string(),
        span,
    }
}

fn parse_ident(pair: Pair<Rule>) -> Ident {
    Ident {
        span: span_of(&pair),
        name: pair.as_str().to_string(),
    }
}

fn parse_path_block(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    let statements = pair
        .into_inner()
        .filter(|p| p.as_rule() == Rule::statement)
        .map(parse_statement)
        .collect();
    Item::Path(statements, span)
}

fn parse_statement(pair: Pair<Rule>) -> Statement {
    let span = span_of(&pair);
    let inner = only(pair);
    let keyword = inner
        .clone()
        .into_inner()
        .next()
        .map_or(span, |k| span_of(&k));
    let rule = inner.as_rule();
    let max = if rule == Rule::relax_st {
        None
    } else {
        children(inner.clone())
            .into_iter()
            .find(|p| p.as_rule() == Rule::max_clause)
            .map(parse_max_clause)
    };
    let kind = match rule {
        Rule::compress_st | Rule::decompress_st => {
            let (rate, stop) = parse_rate_and_target(inner);
            if rule == Rule::compress_st {
                StatementKind::Compress { rate, stop }
            } else {
                StatementKind::Decompress { rate, stop }
            }
        }
        Rule::relax_st => parse_relax_st(inner),
        Rule::quench_st => StatementKind::Quench,
        Rule::consolidate_st => parse_consolidate_st(inner),
        Rule::triaxial_st => parse_triaxial_st(inner),
        Rule::cyclic_st => parse_cyclic_st(inner),
        Rule::shear_st => parse_shear_st(inner),
        Rule::set_st => StatementKind::Set(parse_entry(only(inner))),
        Rule::minimize_st | Rule::find_st => parse_fire_st(inner),
        _ => StatementKind::Save(parse_string(only(inner))),
    };
    Statement {
        kind,
        keyword,
        span,
        max,
    }
}

/// `max T` or `max N steps`: the value and whether it is in steps.
fn parse_max_clause(pair: Pair<Rule>) -> (Scalar, bool) {
    let mut in_steps = false;
    let mut value = None;
    for q in pair.into_inner() {
        match q.as_rule() {
            Rule::k_steps => in_steps = true,
            Rule::scalar => value = Some(parse_scalar(q)),
            _ => {}
        }
    }
    (value.expect("max value"), in_steps)
}

fn parse_rate_clause(pair: Pair<Rule>) -> Scalar {
    parse_scalar(only(pair))
}

fn parse_rate_and_target(pair: Pair<Rule>) -> (Option<Scalar>, Stop) {
    let mut rate = None;
    let mut stop = None;
    for p in children(pair) {
        match p.as_rule() {
            Rule::rate_clause => rate = Some(parse_rate_clause(p)),
            Rule::target => stop = Some(parse_stop(only(p))),
            _ => {}
        }
    }
    (rate, stop.expect("compress has a target"))
}

fn parse_relax_st(pair: Pair<Rule>) -> StatementKind {
    let mut stop = None;
    let mut max = None;
    for p in children(pair) {
        match p.as_rule() {
            Rule::stop => stop = Some(parse_stop(p)),
            Rule::max_clause => max = Some(parse_max_clause(p)),
            _ => {}
        }
    }
    StatementKind::Relax { stop, max }
}

/// `minimize …` or `find phi_J …`: the optional `key = value` clauses.
fn parse_fire_st(pair: Pair<Rule>) -> StatementKind {
    let find = pair.as_rule() == Rule::find_st;
    let (mut p, mut tol, mut ftol, mut repeated) = (None, None, None, None);
    for q in children(pair) {
        let span = span_of(&q);
        let slot = match q.as_rule() {
            Rule::find_p => &mut p,
            Rule::find_tol => &mut tol,
            Rule::ftol_clause => &mut ftol,
            _ => continue,
        };
        if slot.is_some() {
            repeated = repeated.or(Some(span));
            continue;
        }
        *slot = children(q)
            .into_iter()
            .find(|x| x.as_rule() == Rule::scalar)
            .map(parse_scalar);
    }
    if find {
        StatementKind::FindPhiJ {
            p,
            tol,
            ftol,
            repeated,
        }
    } else {
        StatementKind::Minimize { ftol, repeated }
    }
}

fn parse_consolidate_st(pair: Pair<Rule>) -> StatementKind {
    let mut target = None;
    let mut rate = None;
    for p in children(pair) {
        match p.as_rule() {
            Rule::stop => target = Some(parse_stop(p)),
            Rule::rate_clause => rate = Some(parse_rate_clause(p)),
            _ => {}
        }
    }
    StatementKind::Consolidate {
        target: target.expect("consolidate target"),
        rate,
    }
}

fn parse_lateral(pair: Pair<Rule>) -> Lateral {
    let inner = only(pair);
    let span = span_of(&inner);
    match inner.as_rule() {
        Rule::constant_volume => Lateral::ConstantVolume(span),
        Rule::mean_p_held => Lateral::MeanHeld(span),
        _ => Lateral::Pressure(parse_scalar(only(inner)), span),
    }
}

fn parse_triaxial_st(pair: Pair<Rule>) -> StatementKind {
    let mut extension = false;
    let mut rate = None;
    let mut lateral = None;
    let mut stop = None;
    for p in children(pair) {
        match p.as_rule() {
            Rule::triaxial_dir => extension = p.as_str().starts_with("extension"),
            Rule::rate_clause => rate = Some(parse_rate_clause(p)),
            Rule::lateral => lateral = Some(parse_lateral(p)),
            Rule::stop => stop = Some(parse_stop(p)),
            _ => {}
        }
    }
    StatementKind::Triaxial {
        extension,
        rate: rate.expect("triaxial rate"),
        lateral: lateral.expect("triaxial lateral"),
        stop: stop.expect("triaxial stop"),
    }
}

fn parse_cyclic_st(pair: Pair<Rule>) -> StatementKind {
    let mut scalars = Vec::new();
    let mut lateral = None;
    let mut stop = None;
    let (mut gain, mut max_rate) = (Vec::new(), Vec::new());
    for p in children(pair) {
        match p.as_rule() {
            Rule::scalar => scalars.push(parse_scalar(p)),
            Rule::gain_clause => gain.push(parse_rate_clause(p)),
            Rule::max_rate_clause => max_rate.push(parse_rate_clause(p)),
            Rule::lateral => lateral = Some(parse_lateral(p)),
            Rule::stop => stop = Some(parse_stop(p)),
            _ => {}
        }
    }
    let mut s = scalars.into_iter();
    StatementKind::Cyclic {
        q: s.next().expect("cyclic q"),
        omega: s.next().expect("cyclic omega"),
        gain,
        max_rate,
        lateral,
        stop: stop.expect("cyclic stop"),
    }
}

fn parse_shear_st(pair: Pair<Rule>) -> StatementKind {
    let mut plane = None;
    let mut rate = None;
    let mut stop = None;
    for p in children(pair) {
        match p.as_rule() {
            Rule::ident => plane = Some(parse_ident(p)),
            Rule::rate_clause => rate = Some(parse_rate_clause(p)),
            Rule::stop => stop = Some(parse_stop(p)),
            _ => {}
        }
    }
    StatementKind::Shear {
        plane: plane.expect("shear plane"),
        rate: rate.expect("shear rate"),
        stop: stop.expect("shear stop"),
    }
}

fn parse_stop(pair: Pair<Rule>) -> Stop {
    let span = span_of(&pair);
    let atoms = pair
        .into_inner()
        .filter(|p| p.as_rule() == Rule::stop_atom)
        .map(parse_stop_atom)
        .collect();
    Stop { atoms, span }
}

fn parse_stop_atom(pair: Pair<Rule>) -> StopAtom {
    let inner = pair.into_inner().next().expect("stop atom");
    let span = span_of(&inner);
    match inner.as_rule() {
        Rule::k_jammed => StopAtom::Jammed(span),
        Rule::k_unjammed => StopAtom::Unjammed(span),
        _ => parse_comparison(inner),
    }
}

fn parse_comparison(pair: Pair<Rule>) -> StopAtom {
    let span = span_of(&pair);
    let mut c = pair.into_inner();
    let operand = only(c.next().expect("operand"));
    let (quantity, abs) = if operand.as_rule() == Rule::abs_of {
        (parse_ident(only(operand)), true)
    } else {
        (parse_ident(operand), false)
    };
    let op = match c.next().expect("operator").as_str() {
        "<" => CmpOp::Less,
        ">" => CmpOp::Greater,
        _ => CmpOp::Reach,
    };
    let value = parse_scalar(c.next().expect("threshold"));
    StopAtom::Compare {
        quantity,
        abs,
        op,
        value,
        span,
    }
}

/// Key/value lines end at a newline or `;`: two entries on one line without `;` are an error.
fn check_one_setting_per_line(file: &str, source: &str, parsed: &File) -> Result<(), Diagnostic> {
    for item in &parsed.items {
        let block = match item {
            Item::Sample(SampleSource::Generate(b), _)
            | Item::Material(b)
            | Item::Detect(b)
            | Item::Sweep { block: b, .. } => b,
            _ => continue,
        };
        for pair in block.entries.windows(2) {
            let between = &source[pair[0].span.end..pair[1].span.start];
            if !between.contains('\n') && !between.contains(';') {
                return Err(Diagnostic::new(
                    file,
                    source,
                    pair[1].key.span,
                    format!(
                        "'{}' starts on the same line as the setting before it",
                        pair[1].key.name
                    ),
                )
                .with_hint("end each setting with a new line or ';'"));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- syntax errors in words

/// What a rule stands for, in the words of an error message; `None` for rules a user never
/// needs to hear about.
fn describe(rule: Rule) -> Option<&'static str> {
    use Rule::*;
    Some(match rule {
        EOI => "the end of the file",
        experiment_decl => "'experiment \"name\"'",
        let_decl => "'let name = value'",
        sample_block => "'sample { … }'",
        material_block => "'material { … }'",
        path_block => "'path { … }'",
        record_decl => "'record every …'",
        dump_decl => "'dump every …'",
        dump_field => "a dump field such as 'position' or 'radius'",
        detect_block => "'detect { … }'",
        sweep_block => "'sweep { … }'",
        sample_from_lammps | sample_from_save | k_from => {
            "'from \"file.jam\" save \"label\"' or 'from lammps \"file.data\"'"
        }
        kv_block => "a block in braces '{ … }'",
        entry => "a setting such as 'friction = 0.25'",
        value | scalar | override_value => "a value such as '0.25', '1 kPa', '$name' or '[1, 2]'",
        range => "an integer range such as '1..4'",
        list => "a list such as '[0.1, 0.25]'",
        call => "a call such as 'mono(0.2 mm)'",
        tagged_list | tagged => "a value such as 'local 0.1'",
        word => "a word",
        reference => "a reference such as '$name'",
        quantity | number | integer | pi_suffix => "a number such as '0.5', '1e8' or '10pi'",
        unit | unit_word => "a unit such as 'kPa', 'mm' or '/s'",
        string | string_inner => "a quoted string such as \"label\"",
        ident => "a name",
        record_axis | k_phi | k_strain | k_cycles | k_steps => {
            "what the interval counts ('phi', 'strain', 'cycles' or 'steps')"
        }
        statement => {
            "a path statement such as 'compress rate 5/s until jammed', 'relax', 'quench', \
             'consolidate to p = 100 kPa', 'triaxial …', 'cyclic …', 'shear …', 'set …' or 'save \"label\"'"
        }
        compress_st | k_compress => "'compress'",
        decompress_st | k_decompress => "'decompress'",
        relax_st | k_relax => "'relax'",
        quench_st | k_quench => "'quench'",
        consolidate_st | k_consolidate => "'consolidate'",
        triaxial_st | k_triaxial => "'triaxial'",
        cyclic_st | k_cyclic => "'cyclic'",
        shear_st | k_shear => "'shear'",
        set_st | k_set => "'set'",
        save_st | k_save => "'save'",
        rate_clause | k_rate => "'rate R' (e.g. 'rate 5/s')",
        max_clause | k_max => "'max T' (e.g. 'max 0.1 s')",
        gain_clause | k_gain => "'gain G' (e.g. 'gain 0.1')",
        max_rate_clause => "'max rate R' (e.g. 'max rate 1/s')",
        target => "'to' or 'until' and a stop condition",
        stop | stop_atom | comparison | operand | abs_of | k_abs | k_jammed | k_unjammed => {
            "a stop condition such as 'phi = 0.63' or 'p < 1 Pa'"
        }
        cmp_op => "a comparison '=', '<' or '>'",
        triaxial_dir | k_compression | k_extension => "'compression' or 'extension'",
        lateral | constant_volume | lateral_p | mean_p_held | k_constant | k_lateral | k_mean => {
            "the lateral control ('constant volume', 'lateral p = P' or 'mean p held')"
        }
        k_volume => "'volume'",
        k_held => "'held'",
        k_p => "'p'",
        k_q => "'q'",
        k_omega => "'omega = W'",
        k_simple => "'simple'",
        k_to => "'to'",
        k_until => "'until'",
        k_or => "'or'",
        k_experiment => "'experiment'",
        k_let => "'let'",
        k_sample => "'sample'",
        k_lammps => "'lammps'",
        k_material => "'material'",
        k_detect => "'detect'",
        k_sweep => "'sweep'",
        k_zip => "'zip'",
        k_record => "'record'",
        k_dump => "'dump'",
        k_every => "'every'",
        k_path => "'path'",
        _ => return None,
    })
}

/// The words a user reads for what the parser expected at `pos`, with a literal the grammar
/// wants there (pest reports rules; literals like `=` or `}` appear as what follows).
fn expected_words(rules: &[Rule]) -> Vec<&'static str> {
    let top_level = [
        Rule::experiment_decl,
        Rule::let_decl,
        Rule::sample_block,
        Rule::material_block,
        Rule::path_block,
        Rule::record_decl,
        Rule::dump_decl,
        Rule::detect_block,
        Rule::sweep_block,
        Rule::k_experiment,
        Rule::k_let,
        Rule::k_sample,
        Rule::k_material,
        Rule::k_path,
        Rule::k_record,
        Rule::k_dump,
        Rule::k_detect,
        Rule::k_sweep,
    ];
    let mut words: Vec<&'static str> = Vec::new();
    if rules.iter().filter(|r| top_level.contains(r)).count() >= 3 {
        words.push(
            "a block such as 'experiment \"…\"', 'let', 'sample', 'material', 'path', \
             'record', 'dump', 'detect' or 'sweep'",
        );
    }
    for r in rules {
        if top_level.contains(r) && !words.is_empty() && words[0].starts_with("a block") {
            continue;
        }
        if let Some(w) = describe(*r) {
            if !words.contains(&w) {
                words.push(w);
            }
        }
    }
    // A unit is always optional: mention it only when nothing else is expected.
    if words.len() > 1 {
        if let Some(u) = describe(Rule::unit) {
            words.retain(|w| *w != u);
        }
    }
    words
}

fn join_or(words: &[&str]) -> String {
    match words {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {}", init.join(", "), last),
    }
}

/// What is actually at `pos`, for "found …".
fn found_at(source: &str, pos: usize) -> String {
    let rest = &source[pos..];
    match rest.chars().next() {
        None => "the end of the file".to_string(),
        Some('\n') | Some('\r') => "the end of the line".to_string(),
        Some(c) if c.is_alphanumeric() || c == '_' => {
            let w: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '.')
                .take(30)
                .collect();
            format!("'{w}'")
        }
        Some(c) if c.is_control() => format!("the control character U+{:04X}", c as u32),
        Some(c) => format!("'{c}'"),
    }
}

/// The brackets still open at `pos` (outside strings and comments), innermost last, with their
/// byte offsets.
fn open_brackets(source: &str, pos: usize) -> Vec<(usize, char)> {
    let mut stack = Vec::new();
    let (mut in_string, mut in_comment) = (false, false);
    for (i, c) in source[..pos].char_indices() {
        if in_comment {
            in_comment = c != '\n';
        } else if in_string {
            in_string = c != '"' && c != '\n';
        } else {
            match c {
                '#' => in_comment = true,
                '"' => in_string = true,
                '{' | '[' | '(' => stack.push((i, c)),
                '}' | ']' | ')' => {
                    stack.pop();
                }
                _ => {}
            }
        }
    }
    stack
}

/// A clearer message when the failure is a bracket left open: at the end of the file, or
/// closed by the wrong kind of bracket.
fn bracket_error(file: &str, source: &str, pos: usize) -> Option<Diagnostic> {
    let closer = |c: char| match c {
        '{' => '}',
        '[' => ']',
        _ => ')',
    };
    let stack = open_brackets(source, pos);
    let &(at, open) = stack.last()?;
    let next = source[pos..].chars().next();
    let opened = Diagnostic::new(file, source, Span::new(at, at + 1), "");
    match next {
        None => Some(
            Diagnostic::new(
                file,
                source,
                Span::new(at, at + 1),
                format!("this '{open}' is never closed"),
            )
            .with_hint(format!("add a '{}' where the block ends", closer(open))),
        ),
        Some(c @ ('}' | ']' | ')')) if c != closer(open) => Some(
            Diagnostic::new(
                file,
                source,
                Span::new(pos, pos + 1),
                format!(
                    "expected '{}' to close the '{open}' at {}:{}, found '{c}'",
                    closer(open),
                    opened.line,
                    opened.column
                ),
            )
            .with_hint("brackets close in the reverse order they open"),
        ),
        _ => None,
    }
}

/// The words that start a path statement.
const STATEMENT_WORDS: [&str; 10] = [
    "compress",
    "decompress",
    "relax",
    "quench",
    "consolidate",
    "triaxial",
    "cyclic",
    "shear",
    "set",
    "save",
];

/// The words that start a top-level item.
const BLOCK_WORDS: [&str; 9] = [
    "experiment",
    "let",
    "sample",
    "material",
    "path",
    "record",
    "dump",
    "detect",
    "sweep",
];

/// Turns a pest failure into a [`Diagnostic`] in a user's words.
fn syntax_error(file: &str, source: &str, e: pest::error::Error<Rule>) -> Diagnostic {
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let pos = pos.min(source.len());
    let rules = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        ErrorVariant::CustomError { .. } => Vec::new(),
    };
    let rest = &source[pos..];
    let span = Span::new(pos, pos + rest.chars().next().map_or(0, char::len_utf8));
    // Strings first: an unclosed quote is the most common cause of confusing failures.
    if rest.starts_with('"') {
        let line = rest.lines().next().unwrap_or("");
        if !line[1..].contains('"') {
            return Diagnostic::new(file, source, span, "this string is never closed")
                .with_hint("add a closing '\"' before the end of the line");
        }
    }
    let words = expected_words(&rules);
    let found = found_at(source, pos);
    let wants_stop = rules.contains(&Rule::stop) || rules.contains(&Rule::stop_atom);
    if !wants_stop {
        if let Some(d) = bracket_error(file, source, pos) {
            return d;
        }
    }
    let mut message = if words.is_empty() {
        format!("unexpected {found}")
    } else {
        format!("expected {}, found {found}", join_or(&words))
    };
    let mut hint: Option<String> = None;
    if rules.contains(&Rule::unit) || rest.starts_with("pi") {
        hint = Some("a number and its unit: '1 kPa', '0.2 mm', '5/s'; π is written '10pi'".into());
    }
    if rules.contains(&Rule::stop) || rules.contains(&Rule::stop_atom) {
        message =
            format!("expected a stop condition such as 'phi = 0.63' or 'p < 1 Pa', found {found}");
        hint = Some(
            "stop conditions are 'quantity = value', 'quantity < value', 'quantity > value', \
             'abs(quantity) > value', 'jammed' or 'unjammed', combined with 'or'"
                .into(),
        );
    } else if rules.contains(&Rule::statement)
        && !rules.contains(&Rule::EOI)
        && !source[..pos].trim_end().ends_with(['{', ';'])
    {
        hint = Some("path statements are separated by ';'".into());
    } else if rest.starts_with('{') && rules.iter().any(|r| describe(*r).is_some()) {
        hint = Some("blocks do not nest: 'sample', 'material', 'detect' and 'sweep' hold 'key = value' lines".into());
    } else if rules.contains(&Rule::k_or) || (rules.is_empty() && rest.starts_with("and")) {
        hint = Some("stop conditions combine with 'or'; path statements end with ';'".into());
    }
    // A misspelt keyword: suggest the closest one the grammar accepts here.
    let word: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect();
    let inside_path = open_brackets(source, pos)
        .last()
        .is_some_and(|&(at, c)| c == '{' && source[..at].trim_end().ends_with("path"));
    if inside_path
        && STATEMENT_WORDS.contains(&word.as_str())
        && !source[..pos].trim_end().ends_with(['{', ';'])
    {
        return Diagnostic::new(
            file,
            source,
            span,
            format!("expected ';' before '{word}': path statements are separated by ';'"),
        )
        .with_hint("end the statement before it with ';'");
    }
    if !word.is_empty() {
        let mut known: Vec<&str> = Vec::new();
        if rules.contains(&Rule::statement) {
            known.extend(STATEMENT_WORDS);
        }
        if expected_words(&rules)
            .first()
            .is_some_and(|w| w.starts_with("a block"))
        {
            known.extend(BLOCK_WORDS);
        }
        if let Some(k) = super::diagnostic::closest(&word, known.iter().copied()) {
            hint = Some(format!("did you mean '{k}'?"));
        }
    }
    let d = Diagnostic::new(file, source, span, message);
    match hint {
        Some(h) => d.with_hint(h),
        None => d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(src: &str) -> Result<File, Diagnostic> {
        parse_source("t.jam", src)
    }

    #[test]
    fn parses_every_statement_and_value_form() {
        let src = r#"
experiment "all"   # comment
let a = 10pi
sample { particles = 10; psd = bidisperse(1 mm, 1.4 mm, 0.5); phi0 = 0.5 }
material { kn = 1e8 N/m
  damping = local 0.1, background 0.01
  timestep = auto 0.2 }
path {
  compress rate 5/s until jammed or phi = 0.7;
  decompress to p < 1 Pa;
  relax until energy_ratio < 1e-8 max 1e5 steps;
  quench; consolidate to p = 100 kPa rate 1/s;
  triaxial extension rate 0.5/s lateral p = 100 kPa until abs(eps_a) > 5%;
  cyclic q = $a omega = 10pi mean p held until cycles = 2;
  shear simple xz rate 1/s until gamma = 50%;
  set friction = 0.1; save "x";
}
record every 0.01 % strain
sweep zip { seed = 1..4; friction = [0, 0.1, 0.2, 0.3,] }
"#;
        let f = parse(src).unwrap_or_else(|d| panic!("{}", d.render()));
        assert_eq!(f.items.len(), 7);
        let Item::Path(st, _) = &f.items[4] else {
            panic!("path expected")
        };
        assert_eq!(st.len(), 10);
        let StatementKind::Compress { rate, stop } = &st[0].kind else {
            panic!()
        };
        let Some(Scalar::Quantity(q)) = rate else {
            panic!()
        };
        assert_eq!(q.number, "5");
        assert_eq!(q.unit.as_ref().unwrap().name, "/s");
        assert_eq!(stop.atoms.len(), 2);
        let StatementKind::Cyclic { q, omega, .. } = &st[6].kind else {
            panic!()
        };
        assert!(matches!(q, Scalar::Ref(r) if r.name == "a"));
        assert!(matches!(omega, Scalar::Quantity(q) if q.pi && q.number == "10"));
    }

    #[test]
    fn record_axis_words_are_not_units() {
        for (src, unit, axis) in [
            ("record every 0.0005 phi", None, Some("phi")),
            ("record every 200 steps", None, Some("steps")),
            ("record every 0.01 % strain", Some("%"), Some("strain")),
            ("record every 1 ms", Some("ms"), None),
        ] {
            let f = parse(src).unwrap();
            let Item::Record(r) = &f.items[0] else {
                panic!()
            };
            let Scalar::Quantity(q) = &r.every else {
                panic!()
            };
            assert_eq!(q.unit.as_ref().map(|u| u.name.as_str()), unit, "{src}");
            assert_eq!(r.axis.as_ref().map(|u| u.name.as_str()), axis, "{src}");
        }
    }

    #[test]
    fn dump_fields_stop_at_the_next_item() {
        let f =
            parse("dump every 1 ms position, radius\nrecord every 200 steps\ndump every 5 steps")
                .unwrap();
        let Item::Dump(d) = &f.items[0] else {
            panic!("{:?}", f.items[0])
        };
        let names: Vec<&str> = d.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["position", "radius"]);
        let Scalar::Quantity(q) = &d.every.every else {
            panic!()
        };
        assert_eq!(q.unit.as_ref().map(|u| u.name.as_str()), Some("ms"));
        assert!(matches!(f.items[1], Item::Record(_)));
        let Item::Dump(d) = &f.items[2] else { panic!() };
        assert!(d.fields.is_empty());
        assert_eq!(
            d.every.axis.as_ref().map(|a| a.name.as_str()),
            Some("steps")
        );
        // A field word is never a unit.
        let f = parse("dump every 200 velocity").unwrap();
        let Item::Dump(d) = &f.items[0] else { panic!() };
        let Scalar::Quantity(q) = &d.every.every else {
            panic!()
        };
        assert!(q.unit.is_none());
        assert_eq!(d.fields[0].name, "velocity");
    }

    #[test]
    fn a_missing_stop_condition_is_said_in_words() {
        let d = parse("path {\n  compress rate 5/s until ;\n}").unwrap_err();
        assert_eq!((d.line, d.column), (2, 27));
        assert!(
            d.message.contains("expected a stop condition"),
            "{}",
            d.message
        );
        assert!(!d.message.contains("stop_atom"), "{}", d.message);
    }

    #[test]
    fn two_settings_on_one_line_need_a_semicolon() {
        let d = parse("sample {\n particles = 10 phi0 = 0.5\n}").unwrap_err();
        assert_eq!((d.line, d.column), (2, 17));
    }

    #[test]
    fn unterminated_string() {
        let d = parse("experiment \"abc\nsample {}").unwrap_err();
        assert_eq!((d.line, d.column), (1, 12));
        assert!(d.message.contains("never closed"));
    }
}
