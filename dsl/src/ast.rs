//! Surface syntax of the pair-sum DSL, with spans kept for error messages.
//!
//! ```text
//! fields { x: vecd, v: vec3, m: scalar, h: scalar, ... }
//! params { sigma, beta }
//! /// loop doc
//! loop force(dims = [1, 2, 3]) {
//!     effect mhd;
//!     effect cleaning requires mhd;
//!     effect div_b: difference | symmetric requires cleaning;
//!     /// formula
//!     op grad_psi if cleaning {
//!         out dbdt: vec3;
//!         let w(s) = psi[s] / (omega[s] * rho[s]^2);
//!         sum dbdt -= m[b] * (w(a) * gradW(h[a]) + w(b) * gradW(h[b]));
//!         post dbdt = dbdt;
//!     }
//! }
//! ```
use proc_macro2::Span;
use syn::Ident;

/// Value types of the DSL. `VecD` has the simulation's dimension d (positions, kernel
/// gradients); `Vec3` always has three components (v, B: the 1.5D/2.5D convention).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ty {
    Scalar,
    VecD,
    Vec3,
    Tensor,
    Bool,
}

impl Ty {
    pub fn name(self) -> &'static str {
        match self {
            Ty::Scalar => "scalar",
            Ty::VecD => "vecd",
            Ty::Vec3 => "vec3",
            Ty::Tensor => "tensor",
            Ty::Bool => "bool",
        }
    }
    /// Number of stored f64 components (d-vectors are stored padded to 3).
    pub fn stored_len(self) -> usize {
        match self {
            Ty::Scalar | Ty::Bool => 1,
            Ty::VecD | Ty::Vec3 => 3,
            Ty::Tensor => 9,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Module {
    pub krate: Option<syn::Path>,
    pub fields: Vec<FieldDecl>,
    pub params: Vec<Ident>,
    pub loops: Vec<Loop>,
}

#[derive(Clone, Debug)]
pub struct FieldDecl {
    pub name: Ident,
    pub ty: Ty,
    pub ty_span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopKind {
    /// A neighbour loop in gather form: each particle a sums over its neighbours b.
    Gather,
    /// A particle-local update: no neighbours.
    Local,
}

#[derive(Clone, Debug)]
pub struct Loop {
    pub doc: Vec<String>,
    pub name: Ident,
    pub kind: LoopKind,
    pub dims: Vec<usize>,
    pub dims_span: Span,
    pub effects: Vec<EffectDecl>,
    pub ops: Vec<Op>,
    /// Pairs of operators declared conjugate: `conjugate(div_b, grad_psi);`
    pub conjugates: Vec<(Ident, Ident)>,
}

/// A scene choice of a loop: a switch (`effect mhd;`, on or off) or an effect with values
/// (`effect div_b: difference | symmetric;`, the first the default). `requires` and
/// `conflicts` name switches; on an effect with values they apply to its other values.
#[derive(Clone, Debug)]
pub struct EffectDecl {
    pub doc: Vec<String>,
    pub name: Ident,
    /// the values, default first; empty for a switch
    pub values: Vec<Ident>,
    pub requires: Vec<Ident>,
    pub conflicts: Vec<Ident>,
}

/// A condition on effects: `if mhd && cleaning`, `if div_b == symmetric`.
#[derive(Clone, Debug)]
pub enum Cond {
    Always,
    /// a switch that is on
    Effect(Ident),
    /// an effect with values that has this value
    Is(Ident, Ident),
    And(Box<Cond>, Box<Cond>),
    Or(Box<Cond>, Box<Cond>),
    Not(Box<Cond>),
}

/// One bit of a loop's effects as the generated code sees them: a switch, or one
/// non-default value of an effect with values (its default is all its atoms off). A variant
/// is the set of its atoms that are on; `Effects::key` packs them, atom i in bit i.
#[derive(Clone, Debug)]
pub struct Atom {
    /// unique within the loop: the switch's name, or `<effect>_is_<value>`
    pub name: Ident,
    /// as written in messages: `mhd`, `div_b = symmetric`
    pub label: String,
    /// the declaration (index into `Loop::effects`) and, for a value, its index (>= 1)
    pub effect: usize,
    pub value: Option<usize>,
    /// atoms that must be on / off when this one is
    pub requires: Vec<usize>,
    pub conflicts: Vec<usize>,
}

impl Loop {
    /// The loop's atoms, in declaration order. `check` must have passed (names resolve).
    pub fn atoms(&self) -> Vec<Atom> {
        let mut atoms = Vec::new();
        for (ei, e) in self.effects.iter().enumerate() {
            if e.values.is_empty() {
                atoms.push((ei, None));
            } else {
                atoms.extend((1..e.values.len()).map(|v| (ei, Some(v))));
            }
        }
        let switch_atom = |name: &Ident| {
            atoms
                .iter()
                .position(|&(ei, v)| v.is_none() && self.effects[ei].name == *name)
                .expect("checked: requires and conflicts name switches")
        };
        atoms
            .iter()
            .map(|&(ei, v)| {
                let e = &self.effects[ei];
                let (name, label) = match v {
                    None => (e.name.clone(), e.name.to_string()),
                    Some(v) => (
                        quote::format_ident!("{}_is_{}", e.name, e.values[v]),
                        format!("{} = {}", e.name, e.values[v]),
                    ),
                };
                // the other values of the same effect: one value at a time
                let siblings = atoms
                    .iter()
                    .enumerate()
                    .filter(|&(_, &(ej, w))| ej == ei && w.is_some() && w != v)
                    .map(|(j, _)| j);
                Atom {
                    name,
                    label,
                    effect: ei,
                    value: v,
                    requires: e.requires.iter().map(switch_atom).collect(),
                    conflicts: e.conflicts.iter().map(switch_atom).chain(siblings).collect(),
                }
            })
            .collect()
    }
}

#[derive(Clone, Debug)]
pub struct Op {
    pub doc: Vec<String>,
    pub name: Ident,
    pub cond: Cond,
    pub stmts: Vec<Stmt>,
}

#[derive(Clone, Debug)]
pub enum Stmt {
    /// `out name: ty;` declares an output owned by this operator.
    Out { name: Ident, ty: Ty },
    /// `let name = expr;` or `let name(s) = expr;` (a side-generic helper).
    Let {
        name: Ident,
        side_param: Option<Ident>,
        value: Expr,
    },
    /// `sum out += expr;` / `sum out -= expr;` inside the neighbour loop;
    /// `max out = expr;` keeps the largest value over the neighbours (starting from 0).
    Sum {
        out: Ident,
        negate: bool,
        max: bool,
        value: Expr,
    },
    /// `post out = expr;` defines the final value; `post out += expr;` adds to it.
    Post { out: Ident, kind: PostKind, value: Expr },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PostKind {
    Assign,
    Add,
    Sub,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Lt,
    Le,
    Gt,
    Ge,
    And,
    Or,
}

#[derive(Clone, Debug)]
pub enum Expr {
    Num {
        value: f64,
        span: Span,
    },
    /// bare identifier: a parameter, a `let`, an output (in `post`), or a builtin.
    Ident(Ident),
    /// `field[side]`, side an identifier (`a`, `b`, or a helper's side parameter).
    Index {
        field: Ident,
        side: Ident,
    },
    /// `f(args)`: a builtin function or a side-generic helper.
    Call {
        func: Ident,
        args: Vec<Expr>,
        span: Span,
    },
    /// `e.x`, `e.y`, `e.z`
    Comp {
        base: Box<Expr>,
        comp: Ident,
    },
    Neg {
        value: Box<Expr>,
        span: Span,
    },
    Not {
        value: Box<Expr>,
        span: Span,
    },
    Bin {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
        span: Span,
    },
    /// `e ^ n`, n an integer literal.
    Pow {
        base: Box<Expr>,
        exp: i32,
        span: Span,
    },
    If {
        cond: Box<Expr>,
        then: Box<Expr>,
        other: Box<Expr>,
        span: Span,
    },
}

impl Expr {
    pub fn span(&self) -> Span {
        match self {
            Expr::Num { span, .. }
            | Expr::Call { span, .. }
            | Expr::Neg { span, .. }
            | Expr::Not { span, .. }
            | Expr::Bin { span, .. }
            | Expr::Pow { span, .. }
            | Expr::If { span, .. } => *span,
            Expr::Ident(i) => i.span(),
            Expr::Index { field, side } => field.span().join(side.span()).unwrap_or(field.span()),
            Expr::Comp { base, comp } => base.span().join(comp.span()).unwrap_or(comp.span()),
        }
    }
}
