//! Scoring runs against known answers: L1 norms against reference solutions and analytic
//! fields (SPEC.md 7), convergence orders.
pub mod alfven;
pub mod reference;

/// order p = log(e1/e2) / log(dx1/dx2)
pub fn order(e1: f64, e2: f64, dx1: f64, dx2: f64) -> f64 {
    (e1 / e2).ln() / (dx1 / dx2).ln()
}
