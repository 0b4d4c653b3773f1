//! `spmhd`: smoothed particle magnetohydrodynamics with constrained hyperbolic divergence
//! cleaning (Tricco & Price 2012; the psi/c_h form of Tricco, Price & Bate 2016), assembled
//! from kernels that the `sph_ops!` DSL generates.
extern crate self as spmhd;

pub mod analysis;
pub mod config;
pub mod conjugacy;
pub mod derivs;
pub mod diagnostics;
pub mod handwritten;
pub mod integrate;
pub mod io;
pub mod kernels;
pub mod lanes;
pub mod memory;
pub mod neighbours;
pub mod ops;
pub mod ordering;
pub mod particles;
pub mod progress;
pub mod rt;
pub mod run;
pub mod scene;
pub mod setups;
pub mod study;
pub mod variants;
