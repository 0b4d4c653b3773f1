//! Neighbour search: a cell list with periodic wrap (O(N) per build), and an O(N^2) search
//! kept only as the oracle for tests.
mod cells;
mod naive;

pub use cells::CellGrid;
pub use naive::naive_list;

/// Which pairs a list holds: within R h_a (gather with a's own h: the density loop) or
/// within R max(h_a, h_b) (the force loop, where both kernel gradients are used).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairRule {
    OwnH,
    MaxH,
}
