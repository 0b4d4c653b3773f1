//! `sph_ops!`: declarative SPH pair sums become fused, unrolled neighbour-loop kernels.
//!
//! This crate is only the entry point; the compiler is the ordinary library `sphdsl`, where
//! every stage is tested without a proc-macro. See that crate and the README for the syntax.
use proc_macro::TokenStream;

/// Compile a module of SPH operators into fused loop modules (see the `sphdsl` crate).
#[proc_macro]
pub fn sph_ops(input: TokenStream) -> TokenStream {
    sphdsl::expand(input.into()).into()
}
