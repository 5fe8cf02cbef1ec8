//! The items of a file sorted by kind, each declared at most once, and the keys of a block
//! set at most once.

use super::*;

/// The items of a file, sorted by kind.
#[derive(Default)]
pub(super) struct Items<'f> {
    pub(super) experiment: Option<&'f ast::Str>,
    pub(super) lets: Vec<&'f ast::Entry>,
    pub(super) sample: Option<(&'f ast::SampleSource, Span)>,
    pub(super) material: Option<&'f ast::Block>,
    pub(super) path: Option<(&'f [ast::Statement], Span)>,
    pub(super) record: Option<&'f ast::RecordDecl>,
    pub(super) dump: Option<&'f ast::DumpDecl>,
    pub(super) detect: Option<&'f ast::Block>,
    pub(super) sweeps: Vec<(bool, &'f ast::Block)>,
}

impl Compiler {
    pub(super) fn items<'f>(&mut self, file: &'f ast::File) -> Items<'f> {
        let mut it = Items::default();
        for item in &file.items {
            let (dup, span, what) = match item {
                Item::Experiment(s, span) => {
                    (it.experiment.replace(s).is_some(), *span, "experiment")
                }
                Item::Let(e) => {
                    let dup = it.lets.iter().any(|l| l.key.name == e.key.name);
                    it.lets.push(e);
                    (dup, e.key.span, "let")
                }
                Item::Sample(s, span) => (it.sample.replace((s, *span)).is_some(), *span, "sample"),
                Item::Material(b) => (it.material.replace(b).is_some(), b.span, "material"),
                Item::Path(st, span) => (it.path.replace((st, *span)).is_some(), *span, "path"),
                Item::Record(r) => (it.record.replace(r).is_some(), r.span, "record"),
                Item::Dump(d) => (it.dump.replace(d).is_some(), d.span, "dump"),
                Item::Detect(b) => (it.detect.replace(b).is_some(), b.span, "detect"),
                Item::Sweep { zip, block, .. } => {
                    it.sweeps.push((*zip, block));
                    (false, block.span, "sweep")
                }
            };
            if dup {
                if what == "let" {
                    self.err_main(span, "this variable is defined twice").hint =
                        Some("give each 'let' its own name".into());
                } else {
                    self.err_main(span, format!("a second '{what}': an experiment has one"))
                        .hint = Some(format!("merge the two '{what}' declarations"));
                }
            }
        }
        it
    }

    pub(super) fn check_duplicate_keys(&mut self, block: &ast::Block) {
        for (i, e) in block.entries.iter().enumerate() {
            if block.entries[..i].iter().any(|f| f.key.name == e.key.name) {
                self.err_main(
                    e.key.span,
                    format!("'{}' is set twice in this block", e.key.name),
                )
                .hint = Some("keep one of the two lines".into());
            }
        }
    }
}
