//! Surface syntax of the pair-sum DSL, with spans kept for error messages.
//!
//! ```text
//! fields { x: vecd, v: vec3, m: scalar, h: scalar, ... }
//! params { sigma, beta }
//! /// loop doc
//! loop force(dims = [1, 2, 3]) {
//!     effect mhd;
//!     effect cleaning requires mhd;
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

#[derive(Clone, Debug)]
pub struct EffectDecl {
    pub doc: Vec<String>,
    pub name: Ident,
    pub requires: Vec<Ident>,
    pub conflicts: Vec<Ident>,
}

/// A condition on effects: `if mhd && cleaning`.
#[derive(Clone, Debug)]
pub enum Cond {
    Always,
    Effect(Ident),
    And(Box<Cond>, Box<Cond>),
    Or(Box<Cond>, Box<Cond>),
    Not(Box<Cond>),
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
