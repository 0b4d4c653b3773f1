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

use crate::rt::{Boundary, NeighbourList};
use rayon::prelude::*;

/// The pairs of `list` within R max(h_a, h_b) for the current h (a list built with a margin
/// on older h serves the force loop once h is known; deterministic order kept).
pub fn filter_max_h<const D: usize>(
    list: &NeighbourList,
    x: &[[f64; 3]],
    h: &[f64],
    radius: f64,
    bnd: &Boundary,
) -> NeighbourList {
    let lists: Vec<Vec<u32>> = (0..list.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|a| {
            let ha = h[a];
            list.of(a)
                .iter()
                .copied()
                .filter(|&b| {
                    let b = b as usize;
                    let r2 = bnd.r2::<D>(&x[a], &x[b]);
                    let hh = radius * ha.max(h[b]);
                    r2 < hh * hh
                })
                .collect()
        })
        .collect();
    NeighbourList::from_lists(&lists)
}
