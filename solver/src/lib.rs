//! `spmhd`: smoothed particle magnetohydrodynamics with constrained hyperbolic divergence
//! cleaning (Tricco & Price 2012; the psi/c_h form of Tricco, Price & Bate 2016), assembled
//! from kernels that the `sph_ops!` DSL generates.
//! (clippy's needless_range_loop is allowed: component loops index several arrays by the
//! same k, as the formulas do)
#![allow(clippy::needless_range_loop)]
extern crate self as spmhd;

pub mod analysis;
pub mod blocks;
pub mod config;
pub mod conjugacy;
pub mod derivs;
pub mod diagnostics;
pub mod gravity;
pub mod integrate;
pub mod io;
pub mod memory;
pub mod neighbours;
pub mod ordering;
pub mod pair_kicks;
pub mod particles;
pub mod plan;
pub mod progress;
pub mod run;
pub mod scene;
pub mod setups;
pub mod study;

// The generated neighbour loops and what they run on live in their own crate, `spmhd-ops`
// (solver/ops/), compiled once: see its crate doc for why.
pub use spmhd_ops::{kernels, lanes, ops, rt, variants, with_kernel};
