//! The physics, as DSL operators: every SPMHD term lives here and nowhere else.
//! - [`density_ops`]: summation density, grad-h terms, velocity derivatives (h iteration)
//! - [`force_ops`]: momentum, induction, energy, div B, divergence cleaning, dissipation,
//!   signal speed (the cleaning operators: `grad_psi_symmetric`, `grad_psi_difference`,
//!   `div_b_difference`, `div_b_symmetric`)
//! - [`euler_potentials_ops`]: B = grad alpha x grad beta (the Euler-potential alternative)
//! - [`local_ops`]: EOS and derived speeds, cleaning-field evolution, dissipation switches
pub mod density_ops;
pub mod euler_potentials_ops;
pub mod force_ops;
pub mod local_ops;

pub use density_ops::density;
pub use euler_potentials_ops::euler_potentials;
pub use force_ops::force;
pub use local_ops::{cleaning_rate, primitives, switches};
