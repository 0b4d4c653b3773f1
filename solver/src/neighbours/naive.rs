use super::PairRule;
use crate::rt::{Boundary, NeighbourList};

/// All pairs by brute force, the oracle for the cell list in tests. `radius` is the kernel
/// radius in units of h.
pub fn naive_list<const D: usize>(
    x: &[[f64; 3]],
    h: &[f64],
    radius: f64,
    bnd: &Boundary,
    rule: PairRule,
) -> NeighbourList {
    let n = x.len();
    let lists: Vec<Vec<u32>> = (0..n)
        .map(|a| {
            (0..n)
                .filter(|&b| b != a)
                .filter(|&b| {
                    let r2 = bnd.r2::<D>(&x[a], &x[b]);
                    let hh = match rule {
                        PairRule::OwnH => h[a],
                        PairRule::MaxH => h[a].max(h[b]),
                    };
                    r2 < (radius * hh) * (radius * hh)
                })
                .map(|b| b as u32)
                .collect()
        })
        .collect();
    NeighbourList::from_lists(&lists)
}
