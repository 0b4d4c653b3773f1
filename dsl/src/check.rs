//! Structural checks that do not need types: names, effects, outputs, stage order.
//! Every violation is a spanned `syn::Error`; all of them are collected, not just the first.
use crate::ast::*;
use std::collections::{HashMap, HashSet};
use syn::Ident;

#[derive(Default)]
pub struct Errors(Vec<syn::Error>);

impl Errors {
    pub fn push(&mut self, span: proc_macro2::Span, msg: impl std::fmt::Display) {
        self.0.push(syn::Error::new(span, msg));
    }
    pub fn add(&mut self, e: syn::Error) {
        self.0.push(e);
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    pub fn into_result(self) -> syn::Result<()> {
        let mut it = self.0.into_iter();
        match it.next() {
            None => Ok(()),
            Some(mut first) => {
                for e in it {
                    first.combine(e);
                }
                Err(first)
            }
        }
    }
}

fn dup_check<'a>(errs: &mut Errors, what: &str, names: impl IntoIterator<Item = &'a Ident>) {
    let mut seen: HashMap<String, &Ident> = HashMap::new();
    for n in names {
        if let std::collections::hash_map::Entry::Vacant(e) = seen.entry(n.to_string()) {
            e.insert(n);
        } else {
            errs.push(
                n.span(),
                format!("duplicate {what} `{n}`: each {what} must have its own name"),
            );
        }
    }
}

/// The effects a condition names: (effect, the value it compares with).
fn cond_effects<'a>(c: &'a Cond, out: &mut Vec<(&'a Ident, Option<&'a Ident>)>) {
    match c {
        Cond::Always => {}
        Cond::Effect(i) => out.push((i, None)),
        Cond::Is(i, v) => out.push((i, Some(v))),
        Cond::And(a, b) | Cond::Or(a, b) => {
            cond_effects(a, out);
            cond_effects(b, out);
        }
        Cond::Not(a) => cond_effects(a, out),
    }
}

/// Names used bare in an expression (for the post dependency order).
pub fn bare_idents(e: &Expr, out: &mut Vec<Ident>) {
    match e {
        Expr::Ident(i) => out.push(i.clone()),
        Expr::Num { .. } | Expr::Index { .. } => {}
        Expr::Call { args, func, .. } => {
            out.push(func.clone());
            for a in args {
                bare_idents(a, out);
            }
        }
        Expr::Comp { base, .. } | Expr::Neg { value: base, .. } | Expr::Not { value: base, .. } => {
            bare_idents(base, out)
        }
        Expr::Pow { base, .. } => bare_idents(base, out),
        Expr::Bin { lhs, rhs, .. } => {
            bare_idents(lhs, out);
            bare_idents(rhs, out);
        }
        Expr::If { cond, then, other, .. } => {
            bare_idents(cond, out);
            bare_idents(then, out);
            bare_idents(other, out);
        }
    }
}

pub fn check_module(m: &Module) -> syn::Result<()> {
    let mut errs = Errors::default();
    dup_check(&mut errs, "field", m.fields.iter().map(|f| &f.name));
    dup_check(&mut errs, "parameter", m.params.iter());
    dup_check(&mut errs, "loop", m.loops.iter().map(|l| &l.name));
    for f in &m.fields {
        if m.params.contains(&f.name) {
            errs.push(
                f.name.span(),
                format!("`{}` is declared both as a field and as a parameter", f.name),
            );
        }
    }
    let has_x = m.fields.iter().find(|f| f.name == "x");
    let has_h = m.fields.iter().find(|f| f.name == "h");
    if m.loops.iter().any(|l| l.kind == LoopKind::Gather) {
        match has_x {
            Some(f) if f.ty != Ty::VecD => errs.push(f.ty_span, "the position field `x` must have type `vecd`"),
            None => errs.push(
                m.loops[0].name.span(),
                "a neighbour loop needs the positions: declare `x: vecd` in `fields { .. }`",
            ),
            _ => {}
        }
        match has_h {
            Some(f) if f.ty != Ty::Scalar => errs.push(f.ty_span, "the smoothing length `h` must be a `scalar`"),
            None => errs.push(
                m.loops[0].name.span(),
                "a neighbour loop needs the smoothing length: declare `h: scalar` in `fields { .. }`",
            ),
            _ => {}
        }
    }
    for l in &m.loops {
        check_loop(m, l, &mut errs);
    }
    errs.into_result()
}

fn check_loop(_m: &Module, l: &Loop, errs: &mut Errors) {
    dup_check(errs, "effect", l.effects.iter().map(|e| &e.name));
    dup_check(errs, "operator", l.ops.iter().map(|o| &o.name));
    let effects: HashMap<String, &EffectDecl> = l.effects.iter().map(|e| (e.name.to_string(), e)).collect();
    let check_effect = |errs: &mut Errors, i: &Ident| {
        if !effects.contains_key(&i.to_string()) {
            let known: Vec<_> = l.effects.iter().map(|e| e.name.to_string()).collect();
            errs.push(
                i.span(),
                format!(
                    "unknown effect `{i}`: declare it in this loop with `effect {i};` (declared: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ),
            );
        }
    };
    for e in &l.effects {
        for r in e.requires.iter().chain(&e.conflicts) {
            check_effect(errs, r);
            if *r == e.name {
                errs.push(r.span(), format!("effect `{r}` cannot require or conflict with itself"));
            } else if effects.get(&r.to_string()).is_some_and(|x| !x.values.is_empty()) {
                errs.push(
                    r.span(),
                    format!("`requires` and `conflicts` name switches; `{r}` is an effect with values"),
                );
            }
        }
        if e.values.len() == 1 {
            errs.push(
                e.values[0].span(),
                format!(
                    "effect `{}` has one value: give it two or more (`effect {}: {} | OTHER;`), or make it a switch (`effect {};`)",
                    e.name, e.name, e.values[0], e.name
                ),
            );
        }
        dup_check(errs, &format!("value of `{}`", e.name), &e.values);
    }
    // atoms are named `<effect>_is_<value>`: one must not take a switch's name
    for e in l.effects.iter().filter(|e| !e.values.is_empty()) {
        for v in &e.values {
            let atom = format!("{}_is_{}", e.name, v);
            if effects.contains_key(&atom) {
                errs.push(
                    v.span(),
                    format!(
                        "value `{v}` of `{}` clashes with the effect `{atom}`: rename one",
                        e.name
                    ),
                );
            }
        }
    }
    let check_cond_use = |errs: &mut Errors, i: &Ident, v: Option<&Ident>| {
        let Some(e) = effects.get(&i.to_string()) else {
            return;
        };
        match (e.values.is_empty(), v) {
            (true, Some(v)) => errs.push(
                v.span(),
                format!("`{i}` is a switch (on or off): write `{i}` or `!{i}`, not `{i} == {v}`"),
            ),
            (false, None) => errs.push(
                i.span(),
                format!(
                    "`{i}` has values ({}): write `{i} == VALUE` or `{i} != VALUE`",
                    e.values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ")
                ),
            ),
            (false, Some(v)) if !e.values.contains(v) => errs.push(
                v.span(),
                format!(
                    "effect `{i}` has no value `{v}` (its values: {})",
                    e.values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ")
                ),
            ),
            _ => {}
        }
    };
    // outputs and their owners
    // an output may be declared by several operators only as alternatives (same type,
    // conditions never on together; the latter is checked in `lower`)
    let mut owner: HashMap<String, Vec<usize>> = HashMap::new();
    let mut out_ty: HashMap<String, Ty> = HashMap::new();
    for (oi, op) in l.ops.iter().enumerate() {
        let mut ce = Vec::new();
        cond_effects(&op.cond, &mut ce);
        for (e, v) in ce {
            check_effect(errs, e);
            check_cond_use(errs, e, v);
        }
        let mut mine = Vec::new();
        for s in &op.stmts {
            if let Stmt::Out { name, ty } = s {
                if mine.contains(&name) {
                    // declared twice by this operator: reported once, by `dup_check` below
                    mine.push(name);
                    continue;
                }
                mine.push(name);
                let owners = owner.entry(name.to_string()).or_default();
                if let Some(t) = out_ty.get(&name.to_string()) {
                    if t != ty {
                        errs.push(name.span(), format!("duplicate output `{name}` with another type ({} here, {} before): alternative definitions must agree", ty.name(), t.name()));
                    }
                    if matches!(op.cond, Cond::Always) {
                        errs.push(name.span(), format!("duplicate output `{name}`: a second definition must be an alternative under an effect condition (`op NAME if EFFECT`)"));
                    }
                }
                out_ty.insert(name.to_string(), *ty);
                owners.push(oi);
                if *ty == Ty::Bool {
                    errs.push(name.span(), "an output cannot be a boolean");
                }
            }
        }
        dup_check(errs, "output", mine);
    }
    let mut assigned: HashSet<(String, usize)> = HashSet::new();
    for (oi, op) in l.ops.iter().enumerate() {
        let mut lets = Vec::new();
        for s in &op.stmts {
            match s {
                Stmt::Let { name, side_param, .. } => {
                    lets.push(name);
                    if let Some(p) = side_param {
                        if p == "a" || p == "b" {
                            errs.push(
                                p.span(),
                                "a helper's side parameter needs its own name (as `s` in `let w(s) = ..`), not `a` or `b`",
                            );
                        }
                    }
                }
                Stmt::Sum { out, .. } => {
                    if l.kind == LoopKind::Local {
                        errs.push(
                            out.span(),
                            format!(
                                "`{}` is a `local` loop and has no neighbours: `sum` is not allowed; use `post {out} = ..`",
                                l.name
                            ),
                        );
                    } else if !owner.contains_key(&out.to_string()) {
                        errs.push(
                            out.span(),
                            format!("unknown output `{out}`: declare it with `out {out}: TYPE;`"),
                        );
                    }
                }
                Stmt::Post { out, kind, .. } => match owner.get(&out.to_string()) {
                    None => errs.push(
                        out.span(),
                        format!("unknown output `{out}`: declare it with `out {out}: TYPE;`"),
                    ),
                    Some(own) => {
                        if *kind == PostKind::Assign {
                            if !own.contains(&oi) {
                                errs.push(
                                    out.span(),
                                    format!(
                                        "only the operator that declares `{out}` (`{}`) may define it with `post {out} = ..`; add to it with `post {out} += ..`",
                                        l.ops[own[0]].name
                                    ),
                                );
                            } else if !assigned.insert((out.to_string(), oi)) {
                                errs.push(
                                    out.span(),
                                    format!("duplicate `post {out} = ..`: an output has one final definition"),
                                );
                            }
                        }
                    }
                },
                Stmt::Out { .. } => {}
            }
        }
        dup_check(errs, "let binding", lets);
    }
    let op_names: HashSet<String> = l.ops.iter().map(|o| o.name.to_string()).collect();
    for (a, b) in &l.conjugates {
        for x in [a, b] {
            if !op_names.contains(&x.to_string()) {
                errs.push(x.span(), format!("`conjugate` names an unknown operator `{x}`"));
            }
        }
    }
}

/// Order outputs so that each one's post is built after the outputs it reads.
/// Returns the order as indices into `names`, or the output on a cycle.
pub fn post_order(names: &[String], deps: &[Vec<usize>]) -> Result<Vec<usize>, usize> {
    let n = names.len();
    let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
    let mut order = Vec::with_capacity(n);
    fn visit(i: usize, deps: &[Vec<usize>], state: &mut [u8], order: &mut Vec<usize>) -> Result<(), usize> {
        match state[i] {
            2 => return Ok(()),
            1 => return Err(i),
            _ => {}
        }
        state[i] = 1;
        for &d in &deps[i] {
            visit(d, deps, state, order)?;
        }
        state[i] = 2;
        order.push(i);
        Ok(())
    }
    for i in 0..n {
        visit(i, deps, &mut state, &mut order)?;
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(src: proc_macro2::TokenStream) -> Result<(), String> {
        let m = crate::parse::parse_module(src).map_err(|e| e.to_string())?;
        check_module(&m).map_err(|e| e.to_string())
    }

    #[test]
    fn duplicate_operator_names_are_rejected() {
        let e = check(quote::quote! {
            fields { x: vecd, h: scalar, m: scalar }
            loop l { op a { out s: scalar; } op a { out t: scalar; } }
        })
        .unwrap_err();
        assert!(e.contains("duplicate operator `a`"), "{e}");
    }

    #[test]
    fn unknown_effects_and_outputs_are_named() {
        let e = check(quote::quote! {
            fields { x: vecd, h: scalar, m: scalar }
            loop l { op a if mhd { sum s += m[b]; } }
        })
        .unwrap_err();
        assert!(e.contains("unknown effect `mhd`"), "{e}");
    }

    #[test]
    fn post_order_finds_cycles() {
        let names = vec!["a".to_string(), "b".to_string()];
        assert_eq!(post_order(&names, &[vec![1], vec![]]), Ok(vec![1, 0]));
        assert!(post_order(&names, &[vec![1], vec![0]]).is_err());
    }
}
