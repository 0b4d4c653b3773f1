//! The general variant's pair block, in segments. In the general variant the effects are
//! values read once per particle, so the compiler cannot remove the terms of an effect that
//! is off. Each pair-level statement is live in some of the loop's valid variants (its live
//! set); statements with the same live set are grouped, in an order that respects their
//! dependencies, and each group that is not live everywhere becomes one branch on a value
//! computed before the pair loop:
//!
//! ```text
//! let (q_a, vsig) = if live_2 { ...; (q_a, vsig) } else { (0f64, 0f64) };
//! ```
//!
//! Where a group is off, its values are placeholders that nothing reads: a statement that is
//! on reads another group's values only where that group is on too, or under the condition
//! of an effect gate that is then off. Every value is computed by the same expression as in
//! a specialised variant, so the two give the same bits.
use crate::ast::{Loop, LoopKind};
use crate::emit::{reach, Mode};
use crate::ir::{CondExpr, Dag, Id, Level, Node};
use crate::lower::LoopIr;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use std::collections::BTreeMap;

/// A set of valid variants, one bit each (in the order of `valid_effect_sets`).
type Live = Vec<u64>;

/// Where each statement is live: its set of valid variants.
fn live_sets(lp: &Loop, ir: &LoopIr, valid: &[Vec<bool>]) -> Vec<Live> {
    let words = valid.len().div_ceil(64);
    let mut live = vec![vec![0u64; words]; ir.dag.nodes.len()];
    for (vi, on) in valid.iter().enumerate() {
        let seen = reach(ir, &Mode::Fixed(on.clone()));
        for (i, s) in seen.iter().enumerate() {
            if *s {
                live[i][vi / 64] |= 1 << (vi % 64);
            }
        }
    }
    let _ = lp;
    live
}

/// The statements that node `id`'s own statement reads: its children, seen through the
/// nodes that are emitted inline (constants, `dx`, the kernel's tuple fields, ...).
fn reads(g: &Dag, stmts: &BTreeMap<Id, TokenStream>, id: Id, out: &mut Vec<Id>) {
    for c in g.children(&g.nodes[id as usize]) {
        if g.levels[c as usize] != Level::Pair {
            continue;
        }
        if stmts.contains_key(&c) {
            out.push(c);
        }
        // a gate's statement, and a subtraction of a gated term, read the gated value too; a
        // product with a reciprocal folded into a quotient reads the denominator
        if !stmts.contains_key(&c) || matches!(g.nodes[c as usize], Node::Gate(..) | Node::Div(..)) {
            reads(g, stmts, c, out);
        }
    }
}

/// The placeholder of a value in a group that is off.
fn placeholder(g: &Dag, id: Id, lanes: bool) -> TokenStream {
    let n = &g.nodes[id as usize];
    let boolean = matches!(n, Node::Cmp(..) | Node::And(..) | Node::Or(..) | Node::Not(_));
    match (n, boolean, lanes) {
        (Node::KCall(_), _, false) => quote!((0.0f64, 0.0f64)),
        (Node::KCall(_), _, true) => quote!((lz.splat(0.0f64), lz.splat(0.0f64))),
        (_, true, false) => quote!(false),
        (_, true, true) => quote!(lz.mask_splat(false)),
        (_, false, false) => quote!(0.0f64),
        (_, false, true) => quote!(lz.splat(0.0f64)),
    }
}

/// The condition that is true exactly in the variants of `live`: one of the loop's own
/// conditions where one matches (readable), else a lookup in a table of the variants' keys.
fn live_condition(
    lp: &Loop,
    g: &Dag,
    valid: &[Vec<bool>],
    live: &Live,
    atoms: &[TokenStream],
    k: usize,
    tables: &mut TokenStream,
) -> TokenStream {
    let in_live = |vi: usize| live[vi / 64] >> (vi % 64) & 1 == 1;
    let matches = |c: &CondExpr| valid.iter().enumerate().all(|(vi, on)| c.eval(on) == in_live(vi));
    if let Some(c) = g.conds.iter().find(|c| matches(c)) {
        return crate::emit::cond_tokens(atoms, c);
    }
    let n = lp.atoms().len();
    let mut bits = vec![0u64; (1usize << n).div_ceil(64)];
    for (vi, on) in valid.iter().enumerate() {
        if in_live(vi) {
            let key: usize = on.iter().enumerate().map(|(i, &b)| (b as usize) << i).sum();
            bits[key / 64] |= 1 << (key % 64);
        }
    }
    let t = format_ident!("LIVE_{}", k);
    let w = bits.len();
    tables.extend(quote!(const #t: [u64; #w] = [#(#bits),*];));
    quote!((#t[key / 64] >> (key % 64) & 1 == 1))
}

/// The pair block of the general variant: (what runs once per particle before the pair
/// loop, the pair statements). `stmts` holds every pair-level `let`; `roots` the values used
/// after the pair statements; `expr` each node's name; `arrange` orders one group's
/// statements (the scalar form's branches on per-pair conditions).
#[allow(clippy::too_many_arguments)]
pub fn runtime_segments(
    lp: &Loop,
    ir: &LoopIr,
    stmts: &BTreeMap<Id, TokenStream>,
    roots: &[Id],
    expr: &[Option<TokenStream>],
    lanes: bool,
    atoms: &[TokenStream],
    arrange: impl Fn(&BTreeMap<Id, TokenStream>, &[Id]) -> TokenStream,
) -> (TokenStream, TokenStream) {
    if lp.kind == LoopKind::Local || stmts.is_empty() {
        return (TokenStream::new(), stmts.values().cloned().collect());
    }
    let g = &ir.dag;
    let valid = crate::valid_effect_sets(lp);
    let live = live_sets(lp, ir, &valid);
    let full: Live = {
        let mut f = vec![0u64; valid.len().div_ceil(64)];
        for vi in 0..valid.len() {
            f[vi / 64] |= 1 << (vi % 64);
        }
        f
    };
    let ids: Vec<Id> = stmts.keys().copied().collect();
    let mut direct: BTreeMap<Id, Vec<Id>> = BTreeMap::new();
    for &id in &ids {
        let mut r = Vec::new();
        reads(g, stmts, id, &mut r);
        r.sort();
        r.dedup();
        direct.insert(id, r);
    }
    // greedy schedule: the largest live sets first, each group as long as it can run
    let mut done: std::collections::HashSet<Id> = Default::default();
    let mut order: Vec<(Live, Vec<Id>)> = Vec::new();
    let popcount = |l: &Live| l.iter().map(|w| w.count_ones()).sum::<u32>();
    while done.len() < ids.len() {
        let ready = |id: &Id, done: &std::collections::HashSet<Id>| {
            !done.contains(id) && direct[id].iter().all(|r| done.contains(r))
        };
        let first = ids
            .iter()
            .filter(|id| ready(id, &done))
            .max_by_key(|id| (popcount(&live[**id as usize]), std::cmp::Reverse(**id)))
            .copied()
            .expect("the statements form a DAG");
        let set = live[first as usize].clone();
        let mut members = Vec::new();
        loop {
            let next = ids
                .iter()
                .find(|id| live[**id as usize] == set && ready(id, &done))
                .copied();
            match next {
                Some(id) => {
                    done.insert(id);
                    members.push(id);
                }
                None => break,
            }
        }
        order.push((set, members));
    }
    // which statements each group hands on
    let mut group_of: BTreeMap<Id, usize> = BTreeMap::new();
    for (gi, (_, m)) in order.iter().enumerate() {
        for id in m {
            group_of.insert(*id, gi);
        }
    }
    let mut exported: std::collections::HashSet<Id> = Default::default();
    for (&id, r) in &direct {
        for x in r {
            if group_of[x] != group_of[&id] {
                exported.insert(*x);
            }
        }
    }
    for &r in roots {
        if stmts.contains_key(&r) {
            exported.insert(r);
        } else if g.levels[r as usize] == Level::Pair {
            let mut rr = Vec::new();
            reads(g, stmts, r, &mut rr);
            exported.extend(rr);
        }
    }
    let mut prelude = TokenStream::new();
    let mut tables = TokenStream::new();
    let mut conds: Vec<(Live, proc_macro2::Ident)> = Vec::new();
    let mut out = TokenStream::new();
    for (set, members) in &order {
        let part: BTreeMap<Id, TokenStream> = members.iter().map(|id| (*id, stmts[id].clone())).collect();
        let outs: Vec<Id> = members.iter().copied().filter(|id| exported.contains(id)).collect();
        let body = arrange(&part, &outs);
        if *set == full {
            out.extend(body);
            continue;
        }
        let flag = match conds.iter().find(|(l, _)| l == set) {
            Some((_, f)) => f.clone(),
            None => {
                let k = conds.len();
                let f = format_ident!("live_{}", k);
                let c = live_condition(lp, g, &valid, set, atoms, k, &mut tables);
                prelude.extend(quote!(let #f: bool = #c;));
                conds.push((set.clone(), f.clone()));
                f
            }
        };
        let vars: Vec<TokenStream> = outs
            .iter()
            .map(|id| expr[*id as usize].clone().expect("a named value"))
            .collect();
        let holes: Vec<TokenStream> = outs.iter().map(|id| placeholder(g, *id, lanes)).collect();
        out.extend(quote! {
            let (#(#vars,)*) = if #flag { #body (#(#vars,)*) } else { (#(#holes,)*) };
        });
    }
    if !tables.is_empty() {
        prelude = quote!(#tables let key = eff.key() as usize; #prelude);
    }
    (prelude, out)
}
