//! `sphdsl`: the pair-sum DSL compiler, as an ordinary library.
//!
//! Stages, each unit-tested on its own: [`parse`] (tokens -> [`ast`]), [`check`] (names,
//! effects, stage rules), [`lower`] (typing and per-dimension expansion into the shared
//! scalar DAG of [`ir`], where common subexpressions of all fused operators merge and a-only
//! factors are marked for hoisting), [`emit`] (unrolled Rust). The proc-macro crate
//! `sphdsl-macros` is a thin wrapper over [`expand`].
//! (clippy's needless_range_loop is allowed: component loops index several arrays by the
//! same k, as the formulas do)
#![allow(clippy::needless_range_loop)]
pub mod ast;
pub mod branches;
pub mod check;
pub mod emit;
pub mod ir;
pub mod items;
pub mod lower;
pub mod parse;
pub mod segments;

use ast::*;
use emit::{emit_eval, pair_cost, variant_cost, Mode};
pub use items::loop_doc;
use lower::LoopIr;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// A checked module with every loop lowered for each of its dimensions.
pub struct Compiled {
    pub module: Module,
    /// per loop, one IR per entry of the loop's `dims`
    pub loops: Vec<Vec<LoopIr>>,
}

/// Parse, check and lower; the first failing stage's errors are returned, all of them.
pub fn compile(tokens: TokenStream) -> syn::Result<Compiled> {
    let module = parse::parse_module(tokens)?;
    check::check_module(&module)?;
    let mut loops = Vec::new();
    let mut errs: Option<syn::Error> = None;
    for lp in &module.loops {
        let mut irs = Vec::new();
        for &d in &lp.dims {
            match lower::lower_loop(&module, lp, d) {
                Ok(ir) => irs.push(ir),
                Err(e) => {
                    // the same mistake is usually reported in every dimension: keep the first
                    let text = e.to_string();
                    let dup = errs.as_ref().map(|x| x.to_string().contains(&text)).unwrap_or(false);
                    if !dup {
                        match &mut errs {
                            Some(x) => x.combine(e),
                            None => errs = Some(e),
                        }
                    }
                    break;
                }
            }
        }
        loops.push(irs);
    }
    if let Some(e) = errs {
        return Err(e);
    }
    Ok(Compiled { module, loops })
}

/// The macro's entry point: tokens in, generated items (or `compile_error!`s) out.
pub fn expand(tokens: TokenStream) -> TokenStream {
    let source = tokens.to_string();
    match compile(tokens) {
        Ok(c) => {
            let out = emit_module(&c, &source);
            // SPHDSL_DUMP=dir writes each expansion, formatted, for inspection
            if let Ok(dir) = std::env::var("SPHDSL_DUMP") {
                let names: Vec<String> = c.module.loops.iter().map(|l| l.name.to_string()).collect();
                let path = std::path::Path::new(&dir).join(format!("{}.rs", names.join("_")));
                let _ = std::fs::create_dir_all(&dir);
                let _ = std::fs::write(path, pretty(out.clone()));
            }
            out
        }
        Err(e) => e.to_compile_error(),
    }
}

/// Every combination of atoms (`Loop::atoms`) allowed by the `requires`/`conflicts`
/// declarations, as the atoms that are on.
pub fn valid_effect_sets(lp: &Loop) -> Vec<Vec<bool>> {
    let atoms = lp.atoms();
    let n = atoms.len();
    (0..1usize << n)
        .map(|bits| (0..n).map(|i| bits >> i & 1 == 1).collect::<Vec<bool>>())
        .filter(|on| {
            atoms
                .iter()
                .enumerate()
                .all(|(i, a)| !on[i] || (a.requires.iter().all(|&r| on[r]) && a.conflicts.iter().all(|&c| !on[c])))
        })
        .collect()
}

/// Flops per pair from which a neighbour loop is generated in lane form (the force loop, ~260
/// in 3D, and the density loop, ~60, both run faster in it in AVX2 on the 3D slab).
pub const LANE_FORM_MIN_FLOPS: usize = 30;

fn krate(m: &Module) -> TokenStream {
    match &m.krate {
        Some(p) => quote!(#p),
        None => quote!(::spmhd),
    }
}

fn emit_module(c: &Compiled, source: &str) -> TokenStream {
    let kr = krate(&c.module);
    let mut out = TokenStream::new();
    for (lp, irs) in c.module.loops.iter().zip(&c.loops) {
        out.extend(items::emit_loop(&c.module, lp, irs, source, &kr));
    }
    out
}

/// The generated code of one loop, specialised to one dimension and one set of effects
/// (as the specialised variant is after the compiler removes absent effects), formatted.
/// `source` is the `SOURCE` constant of a generated loop module; `effects` names the atoms
/// that are on, as `Effects::enabled` gives them (`mhd`, `div_b = symmetric`).
pub fn show_loop(source: &str, loop_name: &str, dim: usize, effects: &[&str]) -> Result<String, String> {
    show_form(source, loop_name, dim, Some(effects), false)
}

/// `show_loop` in lane form (a lane group of neighbours at once), for a loop that has one;
/// generic over the lane set `V`.
pub fn show_loop_lanes(source: &str, loop_name: &str, dim: usize, effects: &[&str]) -> Result<String, String> {
    show_form(source, loop_name, dim, Some(effects), true)
}

/// The general variant of a loop in one dimension (every valid set of effects, read at run
/// time), formatted; in lane form with `lanes`.
pub fn show_general(source: &str, loop_name: &str, dim: usize, lanes: bool) -> Result<String, String> {
    show_form(source, loop_name, dim, None, lanes)
}

fn show_form(
    source: &str,
    loop_name: &str,
    dim: usize,
    effects: Option<&[&str]>,
    lanes: bool,
) -> Result<String, String> {
    let tokens: TokenStream = source
        .parse()
        .map_err(|e| format!("cannot tokenize the DSL source: {e}"))?;
    let c = compile(tokens).map_err(|e| e.to_string())?;
    let li = c
        .module
        .loops
        .iter()
        .position(|l| l.name == loop_name)
        .ok_or_else(|| format!("no loop `{loop_name}` in this source"))?;
    let lp = &c.module.loops[li];
    let di = lp
        .dims
        .iter()
        .position(|&d| d == dim)
        .ok_or_else(|| format!("loop `{loop_name}` is not built for {dim}D"))?;
    let ir = &c.loops[li][di];
    let kr = krate(&c.module);
    if lanes && !has_lane_form(lp, &c.loops[li]) {
        return Err(format!(
            "loop `{loop_name}` has no lane form (its pair body is under {LANE_FORM_MIN_FLOPS} flops)"
        ));
    }
    let atoms = lp.atoms();
    let mut doc = loop_doc(lp, &c.loops[li]);
    let (mode, suffix) = match effects {
        None => {
            doc.push_str(&format!(
                "\nThis variant: {dim}D, the general one (any valid effects, read once per particle).\n"
            ));
            (Mode::Runtime, "_general")
        }
        Some(effects) => {
            let mut on = vec![false; atoms.len()];
            for e in effects {
                // `div_b = symmetric`, `div_b=symmetric` or the atom's name
                let plain = |x: &str| x.replace(' ', "");
                let i = atoms
                    .iter()
                    .position(|a| plain(&a.label) == plain(e) || a.name == e)
                    .ok_or_else(|| format!("loop `{loop_name}` has no effect `{e}`"))?;
                on[i] = true;
            }
            if !valid_effect_sets(lp).contains(&on) {
                return Err(format!(
                    "effects {effects:?} are not a valid combination for `{loop_name}`"
                ));
            }
            doc.push_str(&format!("\nThis variant: {dim}D, effects on: {effects:?}.\n"));
            if lp.kind == LoopKind::Gather {
                let (f, k) = variant_cost(ir, &Mode::Fixed(on.clone()));
                doc.push_str(&format!("Its cost per pair: {f} flops, {k} kernel evaluations.\n"));
            }
            (Mode::Fixed(on), "")
        }
    };
    let body = emit_eval(&c.module, lp, ir, &mode, &kr, lanes);
    let f = format_ident!("{}_d{}{}{}", lp.name, dim, suffix, if lanes { "_lanes" } else { "" });
    let eff = if matches!(mode, Mode::Runtime) {
        quote!(eff: &Effects,)
    } else {
        quote!()
    };
    let mask = if matches!(mode, Mode::Runtime) {
        quote!(, const MASK: u64, const BITS: u64)
    } else {
        quote!()
    };
    let args = if lanes {
        quote!(<K: Kernel, V: LaneVec #mask>(lz: V, #eff inp: &Inputs<'_>, par: &Params, bnd: &Boundary, ai: &A, nbrs: &[u32]))
    } else if lp.kind == LoopKind::Gather {
        quote!(<K: Kernel #mask>(#eff inp: &Inputs<'_>, par: &Params, bnd: &Boundary, ai: &A, nbrs: &[u32]))
    } else if matches!(mode, Mode::Runtime) {
        quote!(<const MASK: u64, const BITS: u64>(#eff par: &Params, ai: &A))
    } else {
        quote!((#eff par: &Params, ai: &A))
    };
    let tokens = quote! {
        #[doc = #doc]
        pub fn #f #args -> Out { #body }
    };
    Ok(pretty(tokens))
}

/// Whether the DSL generates a lane form of this loop: a neighbour loop whose costliest pair
/// body is long enough to hide its gathers (the force loop's, and in AVX2 the density loop's
/// too, at ~60 flops in 3D; its SSE2 lane form is untimed against its scalar form).
pub(crate) fn has_lane_form(lp: &Loop, irs: &[LoopIr]) -> bool {
    lp.kind == LoopKind::Gather && irs.iter().map(|ir| pair_cost(lp, ir).0).max().unwrap_or(0) >= LANE_FORM_MIN_FLOPS
}

/// Format generated tokens as Rust source.
pub fn pretty(tokens: TokenStream) -> String {
    match syn::parse2::<syn::File>(tokens.clone()) {
        Ok(f) => prettyplease::unparse(&f),
        Err(_) => tokens.to_string(),
    }
}
