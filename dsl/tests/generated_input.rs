//! The DSL compiler on input nobody chose by hand: the solver's own operator modules with
//! random token-level mutations, generated and shrunk by proptest (a token deleted, repeated, swapped with its neighbour, or
//! replaced by another token of the module). Every mutant either compiles or gets errors;
//! the compiler never panics, and every error carries a message.
use proc_macro2::{TokenStream, TokenTree};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;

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

#[derive(Clone, Debug)]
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

/// One token-level edit: which leaf, and what is done to it (a replacement is another leaf of
/// the same module). proptest draws them, and shrinks a failing one.
fn edit(leaves: Vec<TokenTree>) -> impl Strategy<Value = (usize, Edit)> {
    let n = leaves.len();
    let replace = any::<Index>().prop_map(move |r| Edit::Replace(leaves[r.index(n)].clone()));
    (
        0..n,
        prop_oneof![Just(Edit::Delete), Just(Edit::Repeat), Just(Edit::SwapNext), replace],
    )
}

fn fuzz(file: &str, mutants: u32) {
    let module = module_of(file);
    sphdsl::compile(module.clone()).unwrap_or_else(|e| panic!("{file} as written: {e}"));
    let mut all = Vec::new();
    leaves(&module, &mut all);
    let (compiled, refused) = (Cell::new(0u32), Cell::new(0u32));
    let config = Config {
        cases: mutants,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    // a panic inside is proptest's failure too: it shrinks it to the smallest edit
    let outcome = runner.run(&edit(all), |(target, edit)| {
        let m = mutate(&module, target, &edit, &mut 0);
        let text = m.to_string();
        match sphdsl::compile(m) {
            Ok(_) => compiled.set(compiled.get() + 1),
            Err(e) => {
                prop_assert!(
                    !e.to_string().trim().is_empty(),
                    "an error without a message for\n{text}"
                );
                refused.set(refused.get() + 1);
            }
        }
        Ok(())
    });
    if let Err(e) = outcome {
        panic!("{file}: {e}");
    }
    let (compiled, refused) = (compiled.get(), refused.get());
    eprintln!("{file}: {mutants} mutants (proptest), {compiled} compile, {refused} refused with errors");
    assert!(
        refused > mutants / 10,
        "{file}: the mutations should mostly break it ({refused} refused)"
    );
}

/// SPMHD_FUZZ_SCALE=k runs k times as many mutants (by hand; CI runs 10,000 a target)
fn scale() -> u32 {
    std::env::var("SPMHD_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

#[test]
fn mutated_density_and_local_operators_never_panic_the_compiler() {
    fuzz("density_ops.rs", 5000 * scale());
    fuzz("local_ops.rs", 5000 * scale());
}

#[test]
fn mutated_force_operators_never_panic_the_compiler() {
    fuzz("force_ops.rs", 10_000 * scale());
}
