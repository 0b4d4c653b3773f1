//! `spmhd-ops`: the physics of `spmhd` as DSL operators ([`ops`]), every variant of the
//! neighbour loops generated from them ([`variants`]), and what those loops run on: the
//! runtime types ([`rt`]), the smoothing kernels ([`kernels`]) and the lane sets ([`lanes`]).
//! The solver (`spmhd`) re-exports all five under the same names.
//!
//! Why a crate of its own: the generated variants (about 300 of the force loop, each in scalar
//! form per kernel and dimension and in lane form where `variants::LANE_FORMS` lists it) make
//! this the heaviest compile of the workspace: about 17 GB resident and 14 minutes in the test
//! profile (12 GB before the other kernels' 3D lane forms, session 22).
//! Inside the solver it was compiled twice by `cargo test`, as the library and again as the
//! library's unit-test harness, and the two compiles ran at once: 21.5 GB together on a
//! 24 GiB machine. Here it is compiled once, and the solver's own compiles are light.
//!
//! For the same reason this crate's unit-test build leaves out the generated loops: its unit
//! tests (lane sets, kernels) do not need them, and the loops are tested through the solver
//! (`solver/tests/twins.rs`, `conjugacy.rs`, `derivs.rs` and the physics tests).
pub mod kernels;
pub mod lanes;
#[cfg(not(test))]
pub mod ops;
pub mod rt;
#[cfg(not(test))]
pub mod variants;
