//! Branches for conditional pair terms. A term such as the artificial viscosity exists only
//! for approaching pairs: lowered, it is `select(v_r < 0, q, 0)`. Computing q for every pair
//! and then selecting wastes the work (divisions included) for the pairs that do not
//! approach. Here the pair-level nodes that only the selects on one condition need are moved
//! inside one `if` on that condition, which returns the selected values together:
//!
//! ```text
//! let (q_a, q_b) = if t213 { ...work...; (t226, t237) } else { (0f64, 0f64) };
//! ```
//!
//! The values and their order of evaluation are unchanged, so the results are the same bits.
use crate::ir::{Dag, Id, Level, Node};
use proc_macro2::{Ident, TokenStream};
use quote::quote;
use std::collections::BTreeMap;

/// A pair-level `select(c, a, b)` as emitted: its variable and its operands' expressions.
pub struct Select {
    pub var: Ident,
    pub cond: Id,
    pub a: Id,
    pub b: Id,
}

/// The pair-level statements, in node order, with the selects moved into branches.
/// `stmts` maps node -> its `let`; `expr` gives every node's expression; `roots` are the
/// nodes used outside the pair block (accumulated values); `off(id)` says a gate is off.
pub fn arrange(
    g: &Dag,
    seen: &[bool],
    off: impl Fn(Id) -> bool,
    stmts: &BTreeMap<Id, TokenStream>,
    selects: &BTreeMap<Id, Select>,
    expr: &[Option<TokenStream>],
    roots: &[Id],
) -> TokenStream {
    let n = g.nodes.len();
    let children = |i: usize| -> Vec<Id> {
        if off(i as Id) {
            Vec::new()
        } else {
            g.children(&g.nodes[i])
        }
    };
    // consumers of every node, with whether the use is a select's chosen operand
    let mut consumers: Vec<Vec<(Id, bool)>> = vec![Vec::new(); n];
    for i in 0..n {
        if !seen[i] {
            continue;
        }
        let via_a = |c: Id| matches!(g.nodes[i], Node::Select(_, a, _) if a == c) && selects.contains_key(&(i as Id));
        for c in children(i) {
            consumers[c as usize].push((i as Id, via_a(c)));
        }
    }
    let mut external = vec![false; n];
    for &r in roots {
        external[r as usize] = true;
    }
    // the selects grouped by their condition
    let mut groups: BTreeMap<Id, Vec<Id>> = BTreeMap::new();
    for (&s, sel) in selects {
        groups.entry(sel.cond).or_default().push(s);
    }
    // which group's branch each node moves into
    let mut branch_of: Vec<Option<Id>> = vec![None; n];
    let mut group_of_select: Vec<Option<Id>> = vec![None; n];
    for (&c, sels) in &groups {
        let is_sel = |y: Id| sels.contains(&y);
        let mut inb: Vec<bool> = (0..n)
            .map(|i| {
                seen[i]
                    && g.levels[i] == Level::Pair
                    && stmts.contains_key(&(i as Id))
                    && !is_sel(i as Id)
                    && branch_of[i].is_none()
                    && !external[i]
            })
            .collect();
        loop {
            let mut changed = false;
            for x in 0..n {
                if inb[x]
                    && consumers[x]
                        .iter()
                        .any(|&(y, via_a)| !(inb[y as usize] || (is_sel(y) && via_a)))
                {
                    inb[x] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        if inb.iter().any(|&b| b) {
            for x in 0..n {
                if inb[x] {
                    branch_of[x] = Some(c);
                }
            }
            for &s in sels {
                group_of_select[s as usize] = Some(c);
            }
        }
    }
    // emission on demand: a node's dependencies before it; a branch's outside dependencies
    // before the branch
    struct Emit<'a> {
        out: TokenStream,
        done: Vec<bool>,
        stmts: &'a BTreeMap<Id, TokenStream>,
    }
    let mut em = Emit {
        out: TokenStream::new(),
        done: vec![false; n],
        stmts,
    };
    #[allow(clippy::too_many_arguments)] // the emitter's state, passed down the recursion
    fn emit(
        x: Id,
        em: &mut Emit,
        children: &dyn Fn(usize) -> Vec<Id>,
        branch_of: &[Option<Id>],
        group_of_select: &[Option<Id>],
        groups: &BTreeMap<Id, Vec<Id>>,
        selects: &BTreeMap<Id, Select>,
        expr: &[Option<TokenStream>],
    ) {
        let xi = x as usize;
        if em.done[xi] {
            return;
        }
        if let Some(c) = group_of_select[xi] {
            // the whole branch at once
            let sels = &groups[&c];
            for &s in sels {
                em.done[s as usize] = true;
            }
            let members: Vec<usize> = (0..branch_of.len()).filter(|&i| branch_of[i] == Some(c)).collect();
            let mut deps: Vec<Id> = Vec::new();
            for &m in members
                .iter()
                .chain(sels.iter().map(|s| *s as usize).collect::<Vec<_>>().iter())
            {
                for ch in children(m) {
                    if branch_of[ch as usize] != Some(c) && !sels.contains(&ch) {
                        deps.push(ch);
                    }
                }
            }
            for d in deps {
                emit(d, em, children, branch_of, group_of_select, groups, selects, expr);
            }
            let mut inner = TokenStream::new();
            for &m in &members {
                em.done[m] = true;
                if let Some(s) = em.stmts.get(&(m as Id)) {
                    inner.extend(s.clone());
                }
            }
            let vars: Vec<&Ident> = sels.iter().map(|s| &selects[s].var).collect();
            let a: Vec<TokenStream> = sels
                .iter()
                .map(|s| expr[selects[s].a as usize].clone().unwrap())
                .collect();
            let b: Vec<TokenStream> = sels
                .iter()
                .map(|s| expr[selects[s].b as usize].clone().unwrap())
                .collect();
            let cond = expr[c as usize].clone().unwrap();
            em.out.extend(quote! {
                let (#(#vars,)*) = if #cond { #inner (#(#a,)*) } else { (#(#b,)*) };
            });
            return;
        }
        em.done[xi] = true;
        for ch in children(xi) {
            emit(ch, em, children, branch_of, group_of_select, groups, selects, expr);
        }
        if let Some(s) = em.stmts.get(&x) {
            em.out.extend(s.clone());
        }
    }
    for &x in stmts.keys() {
        if branch_of[x as usize].is_none() {
            emit(
                x,
                &mut em,
                &children,
                &branch_of,
                &group_of_select,
                &groups,
                selects,
                expr,
            );
        }
    }
    em.out
}
