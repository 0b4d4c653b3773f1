//! `spmhd-twins`: hand-written twins of the generated neighbour loops.
//!
//! These are hand-written twins that exist only to check and benchmark the generated kernels;
//! the solver never calls them. Each twin is written the way one writes an SPH loop by hand
//! (Phantom style): loop over the neighbour list, form the minimum-image separation exactly as
//! [`Boundary::wrap`](spmhd_ops::rt::Boundary::wrap) does, skip pairs outside the support,
//! evaluate the kernel once per pair and smoothing length, project every term on r̂,
//! accumulate in locals and finish after the loop.
//!
//! Only tests and benchmarks depend on this crate; the solver does not link it.
//! They take the generated modules' own `Inputs`, `A`, `Params` and `Out` types, so that a
//! test can feed both the same data and compare component by component
//! (`solver/tests/twins.rs`), and a benchmark can time both on the same neighbour lists.
//!
//! - [`density`]: the density loop with div v and curl v on;
//! - [`force`]: the force loop in two configurations, full MHD and pure hydro.
pub mod density;
pub mod force;
