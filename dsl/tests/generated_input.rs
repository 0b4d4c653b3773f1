//! The DSL compiler on input nobody chose by hand: the solver's own operator modules with
//! random token-level mutations (a token deleted, repeated, swapped with its neighbour, or
//! replaced by another token of the module). Every mutant either compiles or gets errors;
//! the compiler never panics, and every error carries a message.
use proc_macro2::{TokenStream, TokenTree};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The body of the `sph_ops! { .. }` invocation in a solver source file.
fn module_of(file: &str) -> TokenStream {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../solver/ops/src/ops")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text.find("sph_ops! {").expect("an sph_ops! invocation") + "sph_ops! ".len();
    let body = &text[start..];
    let tokens: TokenStream = body.parse().unwrap();
    match tokens.into_iter().next() {
        Some(TokenTree::Group(g)) => g.stream(),
        _ => panic!("sph_ops! {{ .. }} expected in {file}"),
    }
}

/// Flatten a stream to (depth-first) leaves, and rebuild it with one leaf edited.
fn leaves(ts: &TokenStream, out: &mut Vec<TokenTree>) {
    for t in ts.clone() {
        match &t {
            TokenTree::Group(g) => leaves(&g.stream(), out),
            _ => out.push(t),
        }
    }
}

enum Edit {
    Delete,
    Repeat,
    Replace(TokenTree),
    SwapNext,
}

/// `ts` with `edit` applied to its leaf number `target` (counting depth-first).
fn mutate(ts: &TokenStream, target: usize, edit: &Edit, seen: &mut usize) -> TokenStream {
    let trees: Vec<TokenTree> = ts.clone().into_iter().collect();
    let mut out: Vec<TokenTree> = Vec::new();
    let mut i = 0;
    while i < trees.len() {
        let t = &trees[i];
        match t {
            TokenTree::Group(g) => {
                let mut ng = proc_macro2::Group::new(g.delimiter(), mutate(&g.stream(), target, edit, seen));
                ng.set_span(g.span());
                out.push(TokenTree::Group(ng));
            }
            _ => {
                if *seen == target {
                    match edit {
                        Edit::Delete => {}
                        Edit::Repeat => {
                            out.push(t.clone());
                            out.push(t.clone());
                        }
                        Edit::Replace(r) => out.push(r.clone()),
                        Edit::SwapNext => {
                            if let Some(next) = trees.get(i + 1) {
                                out.push(next.clone());
                                out.push(t.clone());
                                *seen += 1;
                                i += 2;
                                *seen += 1;
                                continue;
                            }
                            out.push(t.clone());
                        }
                    }
                } else {
                    out.push(t.clone());
                }
                *seen += 1;
            }
        }
        i += 1;
    }
    out.into_iter().collect()
}

fn fuzz(file: &str, mutants: usize, seed: u64) {
    let module = module_of(file);
    sphdsl::compile(module.clone()).unwrap_or_else(|e| panic!("{file} as written: {e}"));
    let mut all = Vec::new();
    leaves(&module, &mut all);
    let mut s = seed;
    let mut next = |n: usize| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % n as u64) as usize
    };
    let (mut compiled, mut refused) = (0, 0);
    for _ in 0..mutants {
        let target = next(all.len());
        let edit = match next(4) {
            0 => Edit::Delete,
            1 => Edit::Repeat,
            2 => Edit::Replace(all[next(all.len())].clone()),
            _ => Edit::SwapNext,
        };
        let m = mutate(&module, target, &edit, &mut 0);
        let text = m.to_string();
        let r = catch_unwind(AssertUnwindSafe(|| sphdsl::compile(m).map(|_| ())));
        match r {
            Ok(Ok(())) => compiled += 1,
            Ok(Err(e)) => {
                assert!(
                    !e.to_string().trim().is_empty(),
                    "{file}: an error without a message for\n{text}"
                );
                refused += 1;
            }
            Err(_) => panic!("{file}: the compiler panicked on this mutant:\n{text}"),
        }
    }
    eprintln!("{file}: {mutants} mutants, {compiled} compile, {refused} refused with errors");
    assert!(
        refused > mutants / 10,
        "{file}: the mutations should mostly break it ({refused} refused)"
    );
}

/// SPMHD_FUZZ_SCALE=k runs k times as many mutants (by hand; CI runs 10,000 a target)
fn scale() -> usize {
    std::env::var("SPMHD_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

#[test]
fn mutated_density_and_local_operators_never_panic_the_compiler() {
    fuzz("density_ops.rs", 5000 * scale(), 0x2545f4914f6cdd1d);
    fuzz("local_ops.rs", 5000 * scale(), 0x9e3779b97f4a7c15);
}

#[test]
fn mutated_force_operators_never_panic_the_compiler() {
    fuzz("force_ops.rs", 10_000 * scale(), 0xd1b54a32d192ed03);
}
