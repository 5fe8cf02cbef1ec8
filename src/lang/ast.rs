//! The syntax tree of a `.jam` file: what was written, where, before any meaning is given to it.
//!
//! Owns: the node types, each with the byte [`Span`] of the text it came from. May not touch:
//! units, defaults or checks (that is [`crate::program::compile`](mod@crate::program::compile)).

use serde::{Deserialize, Serialize};

/// A byte range `start..end` of the source text.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Span {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    /// The span `start..end`.
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }

    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

/// A name as written (a key, a `let` variable, a quantity in a stop condition).
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it was written.
    pub span: Span,
}

/// A quoted string (without its quotes).
#[derive(Clone, Debug, PartialEq)]
pub struct Str {
    /// The text between the quotes.
    pub value: String,
    /// Where it was written, quotes included.
    pub span: Span,
}

/// A number with an optional `pi` factor and an optional unit, e.g. `10pi`, `0.2 mm`, `15%`.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// The number as written (`1e8`, `-3`, `0.025`); `1` for a bare `pi`.
    pub number: String,
    /// Whether the number is multiplied by π (`10pi`).
    pub pi: bool,
    /// The unit as written, if any (`kPa`, `/s`, `%`).
    pub unit: Option<Ident>,
    /// The whole quantity.
    pub span: Span,
}

/// One value that is not a list.
#[derive(Clone, Debug, PartialEq)]
pub enum Scalar {
    /// A number with its unit.
    Quantity(Quantity),
    /// `$name`: a `let` variable or a swept key (the ident excludes the `$`; the span of the
    /// ident includes it).
    Ref(Ident),
    /// A quoted string.
    Str(Str),
}

impl Scalar {
    /// Where the value was written.
    pub fn span(&self) -> Span {
        match self {
            Scalar::Quantity(q) => q.span,
            Scalar::Ref(r) => r.span,
            Scalar::Str(s) => s.span,
        }
    }
}

/// `tag value`, one term of `local 0.1, background 0.01`, `table "file.csv"` or `auto 0.2`.
#[derive(Clone, Debug, PartialEq)]
pub struct Tagged {
    /// The word in front.
    pub tag: Ident,
    /// Its value.
    pub value: Scalar,
    /// The term.
    pub span: Span,
}

/// The right-hand side of `key = …`.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A single value.
    Scalar(Scalar),
    /// `[a, b, c]`.
    List {
        /// The elements.
        items: Vec<Scalar>,
        /// The list, brackets included.
        span: Span,
    },
    /// `1..4`, inclusive.
    Range {
        /// First integer.
        start: i64,
        /// Last integer (included).
        end: i64,
        /// The range.
        span: Span,
    },
    /// `name(args…)`, e.g. `mono(0.2 mm)`.
    Call {
        /// The function name.
        name: Ident,
        /// The arguments.
        args: Vec<Scalar>,
        /// The call.
        span: Span,
    },
    /// `tag value, tag value…`.
    Tagged {
        /// The terms.
        terms: Vec<Tagged>,
        /// All of them.
        span: Span,
    },
    /// A bare word, e.g. `auto`.
    Word(Ident),
}

impl Value {
    /// Where the value was written.
    pub fn span(&self) -> Span {
        match self {
            Value::Scalar(s) => s.span(),
            Value::List { span, .. }
            | Value::Range { span, .. }
            | Value::Call { span, .. }
            | Value::Tagged { span, .. } => *span,
            Value::Word(w) => w.span,
        }
    }
}

/// `key = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The key.
    pub key: Ident,
    /// The value.
    pub value: Value,
    /// The whole entry.
    pub span: Span,
}

/// `{ key = value … }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// The entries in written order.
    pub entries: Vec<Entry>,
    /// The block, braces included.
    pub span: Span,
}

/// What a `sample` block says.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleSource {
    /// `sample { … }`: a generated sample.
    Generate(Block),
    /// `sample from "<file>.jam" save "<label>"`.
    FromSave {
        /// The producing experiment.
        file: Str,
        /// Its save label.
        label: Str,
    },
    /// `sample from lammps "<file>"`.
    FromLammps(Str),
}

/// Comparison operator of a stop condition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CmpOp {
    /// `=`: reached from either side.
    Reach,
    /// `<`.
    Less,
    /// `>`.
    Greater,
}

/// One atom of a stop condition.
#[derive(Clone, Debug, PartialEq)]
pub enum StopAtom {
    /// `jammed`.
    Jammed(Span),
    /// `unjammed`.
    Unjammed(Span),
    /// `quantity op value` or `abs(quantity) op value`.
    Compare {
        /// The quantity name.
        quantity: Ident,
        /// Whether it was written `abs(…)`.
        abs: bool,
        /// The operator.
        op: CmpOp,
        /// The threshold.
        value: Scalar,
        /// The whole atom.
        span: Span,
    },
}

impl StopAtom {
    /// Where the atom was written.
    pub fn span(&self) -> Span {
        match self {
            StopAtom::Jammed(s) | StopAtom::Unjammed(s) => *s,
            StopAtom::Compare { span, .. } => *span,
        }
    }
}

/// `atom or atom or …`.
#[derive(Clone, Debug, PartialEq)]
pub struct Stop {
    /// The atoms; the stage stops when any fires.
    pub atoms: Vec<StopAtom>,
    /// The whole condition.
    pub span: Span,
}

/// How the lateral directions of a triaxial or cyclic stage behave.
#[derive(Clone, Debug, PartialEq)]
pub enum Lateral {
    /// `constant volume`.
    ConstantVolume(Span),
    /// `lateral p = P`.
    Pressure(Scalar, Span),
    /// `mean p held`.
    MeanHeld(Span),
}

/// One statement of the `path` block.
#[derive(Clone, Debug, PartialEq)]
pub enum StatementKind {
    /// `compress [rate R] (to|until) C`.
    Compress {
        /// The rate, if given.
        rate: Option<Scalar>,
        /// The stop condition.
        stop: Stop,
    },
    /// `decompress [rate R] (to|until) C`.
    Decompress {
        /// The rate, if given.
        rate: Option<Scalar>,
        /// The stop condition.
        stop: Stop,
    },
    /// `relax [until C] [max T]`.
    Relax {
        /// The stop condition, if given.
        stop: Option<Stop>,
        /// The bound, if given, and whether it was written in `steps`.
        max: Option<(Scalar, bool)>,
    },
    /// `quench`.
    Quench,
    /// `consolidate to p = P [rate R]`.
    Consolidate {
        /// The target, written as a stop condition.
        target: Stop,
        /// The rate cap, if given.
        rate: Option<Scalar>,
    },
    /// `triaxial [compression|extension] rate R (constant volume|lateral p = P) until C`.
    Triaxial {
        /// `true` for `extension`.
        extension: bool,
        /// The axial strain rate.
        rate: Scalar,
        /// The lateral control.
        lateral: Lateral,
        /// The stop condition.
        stop: Stop,
    },
    /// `cyclic q = Q omega = W [gain G] [max rate R] [mean p held|constant volume] until C`.
    Cyclic {
        /// Amplitude of q.
        q: Scalar,
        /// Angular frequency.
        omega: Scalar,
        /// The servo's gain g, if written (each `gain` clause, in order).
        gain: Vec<Scalar>,
        /// The cap on the servo's axial strain rate, if written (each `max rate`, in order).
        max_rate: Vec<Scalar>,
        /// The lateral control, if written.
        lateral: Option<Lateral>,
        /// The stop condition.
        stop: Stop,
    },
    /// `shear simple xz rate R until C`.
    Shear {
        /// The plane as written (`xz`).
        plane: Ident,
        /// The shear rate.
        rate: Scalar,
        /// The stop condition.
        stop: Stop,
    },
    /// `set key = value`.
    Set(Entry),
    /// `save "label"`.
    Save(Str),
    /// `minimize [ftol = X] [max N steps]`: FIRE energy minimisation at the fixed cell.
    Minimize {
        /// The force tolerance, if given.
        ftol: Option<Scalar>,
        /// A setting written a second time (an error), if any.
        repeated: Option<Span>,
    },
    /// `find phi_J [p = P] [tol = X] [ftol = F] [max N steps]`: O'Hern et al.'s bisection.
    FindPhiJ {
        /// The target pressure p⟨d⟩/k_n, if given.
        p: Option<Scalar>,
        /// The tolerance on φ_J, if given.
        tol: Option<Scalar>,
        /// FIRE's force tolerance, if given.
        ftol: Option<Scalar>,
        /// A setting written a second time (an error), if any.
        repeated: Option<Span>,
    },
}

/// A path statement with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Statement {
    /// What it says.
    pub kind: StatementKind,
    /// The keyword that starts it (for messages about the statement as a whole).
    pub keyword: Span,
    /// The whole statement.
    pub span: Span,
    /// `max T` or `max N steps` of a stage other than `relax` (which has its own): the bound
    /// that stops the stage if its condition never comes, and whether it is in steps.
    pub max: Option<(Scalar, bool)>,
}

/// `record every X [phi|strain|cycles|steps]`.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordDecl {
    /// The interval.
    pub every: Scalar,
    /// The axis word, if written.
    pub axis: Option<Ident>,
    /// The declaration.
    pub span: Span,
}

/// `dump every X [phi|strain|cycles|steps] [field …]`: particle states at their own spacing.
#[derive(Clone, Debug, PartialEq)]
pub struct DumpDecl {
    /// The spacing, written as a `record every …` interval is.
    pub every: RecordDecl,
    /// The fields as written (none: every field).
    pub fields: Vec<Ident>,
    /// The declaration.
    pub span: Span,
}

/// A top-level item.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// `experiment "name"`.
    Experiment(Str, Span),
    /// `let name = value`.
    Let(Entry),
    /// `sample …`.
    Sample(SampleSource, Span),
    /// `material { … }`.
    Material(Block),
    /// `path { … }`.
    Path(Vec<Statement>, Span),
    /// `record every …`.
    Record(RecordDecl),
    /// `dump every …`.
    Dump(DumpDecl),
    /// `detect { … }`.
    Detect(Block),
    /// `sweep [zip] { … }`.
    Sweep {
        /// Whether it is `sweep zip`.
        zip: bool,
        /// The axes.
        block: Block,
        /// The whole item.
        span: Span,
    },
}

/// A parsed `.jam` file.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    /// The items in written order.
    pub items: Vec<Item>,
}
