//! `spmhd-ops`: the physics of `spmhd` as DSL operators ([`ops`]), the variants of the
//! neighbour loops generated from them that are compiled and the choice among them
//! ([`variants`]), and what those loops run on: the runtime types ([`rt`]), the smoothing
//! kernels ([`kernels`]) and the lane sets ([`lanes`]). The solver (`spmhd`) re-exports all
//! five under the same names.
//!
//! A crate of its own so that the generated loops are compiled once: a crate's unit-test
//! harness recompiles the crate, and this crate's unit tests (lane sets, kernels) leave the
//! loops out; the loops are tested through the solver (`solver/tests/`).
//! (clippy's needless_range_loop is allowed: component loops index several arrays by the
//! same k, as the formulas do)
#![allow(clippy::needless_range_loop)]
pub mod kernels;
pub mod lanes;
#[cfg(not(test))]
pub mod ops;
pub mod rt;
#[cfg(not(test))]
pub mod variants;
