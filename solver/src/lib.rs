//! `spmhd`: smoothed particle magnetohydrodynamics with constrained hyperbolic divergence
//! cleaning (Tricco & Price 2012; the psi/c_h form of Tricco, Price & Bate 2016), assembled
//! from kernels that the `sph_ops!` DSL generates.
extern crate self as spmhd;

pub mod kernels;
pub mod ops;
pub mod rt;
