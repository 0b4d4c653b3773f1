//! Particle order along a space-filling curve (Hilbert). A neighbour loop reads the fields of
//! every neighbour b of a; when particles close in space sit close in memory, those reads hit
//! lines already in cache. A lattice set up row by row starts well ordered, but particles mix
//! as they move, and a scene read from a file may come in any order: in the 3D Orszag-Tang
//! slab, a shuffled order makes a step about three times slower (`bench_steps --shuffle
//! --reorder 0`). Every `Numerics::reorder_every` steps the simulation checks the order, and
//! re-sorts (`Simulation::reorder`) when more than `SCATTERED_LIMIT` of the particles are not
//! neighbours of the next one in memory. It does not re-sort a lattice still in its rows: from
//! the set-up lattice, the 2D Orszag-Tang step is about 20% slower in Hilbert order than in
//! row order, though cachegrind counts fewer cache misses (`bench_steps --only 2d --warm T
//! --reorder 1`, which re-sorts after the warm-up, against `--reorder 0`).
use crate::rt::Boundary;
use rayon::prelude::*;

/// Re-sort when more than this share of the particles are scattered (`scattered_share`). A
/// lattice in rows has only its row ends (1-2%), a shuffled set nearly all.
pub const SCATTERED_LIMIT: f64 = 0.1;

/// The share of particles whose successor in memory lies beyond R max(h_a, h_b) of them. An
/// exact count, so the same with any thread count, and a function of the state alone: a run
/// restarted from a snapshot decides as the run that wrote it did.
pub fn scattered_share<const D: usize>(x: &[[f64; 3]], h: &[f64], radius: f64, bnd: &Boundary) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let apart = (0..x.len() - 1)
        .into_par_iter()
        .with_min_len(4096)
        .filter(|&a| {
            let r2 = bnd.r2::<D>(&x[a + 1], &x[a]);
            let reach = radius * h[a].max(h[a + 1]);
            // a NaN distance counts as apart
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let apart = !(r2 <= reach * reach);
            apart
        })
        .count();
    apart as f64 / (x.len() - 1) as f64
}

/// The permutation that puts particles in Hilbert order: `order[i]` is the old index of the
/// particle that goes to place i. Keys are the positions quantised on cubic cells over the
/// particles' bounding box, 63 / D bits per axis (at most 31, which f64 holds exactly). Ties
/// (coincident particles) keep their old order, so the result depends only on the positions
/// and their order, never on the thread count.
pub fn hilbert_order<const D: usize>(x: &[[f64; 3]]) -> Vec<u32> {
    let bits = (63 / D as u32).min(31);
    let (lo, hi) = x
        .par_iter()
        .with_min_len(4096)
        .fold(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(mut lo, mut hi), p| {
                for k in 0..D {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
                (lo, hi)
            },
        )
        .reduce(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(l1, h1), (l2, h2)| {
                let mut r = (l1, h1);
                for k in 0..3 {
                    r.0[k] = l1[k].min(l2[k]);
                    r.1[k] = h1[k].max(h2[k]);
                }
                r
            },
        );
    // cubic cells, 2^bits - 1 across the widest axis (a thin slab's short axis then spends
    // few bits, and the curve runs through columns rather than splitting them finely)
    let top = ((1u64 << bits) - 1) as f64;
    let wmax = (0..D).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let s = if wmax > 0.0 { top / wmax } else { 0.0 };
    let scale = [s; 3];
    let mut keyed: Vec<(u64, u32)> = x
        .par_iter()
        .with_min_len(4096)
        .enumerate()
        .map(|(i, p)| {
            let mut q = [0u64; 3];
            for k in 0..D {
                // NaN positions (a failed run) go to cell 0 rather than panic
                q[k] = ((p[k] - lo[k]) * scale[k]).clamp(0.0, top) as u64;
            }
            (interleave::<D>(hilbert_transpose::<D>(q, bits), bits), i as u32)
        })
        .collect();
    // (key, index) pairs are distinct: an unstable sort has one result
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Skilling's transform (AIP Conf. Proc. 707, 381, 2004): the cell's coordinates, `bits`
/// bits each, become the "transposed" Hilbert index, whose bits interleaved as in Morton
/// order give the distance along the Hilbert curve. Consecutive cells along that curve
/// always share a face, where Morton order jumps across the box at every quadrant's end.
fn hilbert_transpose<const D: usize>(mut q: [u64; 3], bits: u32) -> [u64; 3] {
    let top = 1u64 << (bits - 1);
    // inverse undo of the excess work
    let mut b = top;
    while b > 1 {
        let low = b - 1;
        for i in 0..D {
            if q[i] & b != 0 {
                q[0] ^= low;
            } else {
                let t = (q[0] ^ q[i]) & low;
                q[0] ^= t;
                q[i] ^= t;
            }
        }
        b >>= 1;
    }
    // Gray encode
    for i in 1..D {
        q[i] ^= q[i - 1];
    }
    let mut t = 0;
    let mut b = top;
    while b > 1 {
        if q[D - 1] & b != 0 {
            t ^= b - 1;
        }
        b >>= 1;
    }
    for qi in q.iter_mut().take(D) {
        *qi ^= t;
    }
    q
}

/// Bit b of axis k goes to bit D b + (D - 1 - k) of the key: x is the most significant axis.
fn interleave<const D: usize>(q: [u64; 3], bits: u32) -> u64 {
    let mut key = 0u64;
    for b in (0..bits).rev() {
        for qk in q.iter().take(D) {
            key = (key << 1) | ((qk >> b) & 1);
        }
    }
    key
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_order_is_a_permutation_along_the_hilbert_curve() {
        // a 4 x 4 lattice given in reverse row order
        let mut x = Vec::new();
        for j in (0..4).rev() {
            for i in 0..4 {
                x.push([i as f64, j as f64, 0.0]);
            }
        }
        let ord = hilbert_order::<2>(&x);
        let mut seen = ord.clone();
        seen.sort();
        assert_eq!(seen, (0..16).collect::<Vec<u32>>());
        // Z-order: each 2 x 2 quadrant's four particles come together, in the quadrants'
        // own Z-order (x is the more significant axis)
        let cells: Vec<(usize, usize)> = ord
            .iter()
            .map(|&i| (x[i as usize][0] as usize, x[i as usize][1] as usize))
            .collect();
        for q in 0..4 {
            let quad: Vec<(usize, usize)> = cells[4 * q..4 * q + 4].iter().map(|&(i, j)| (i / 2, j / 2)).collect();
            assert!(quad.iter().all(|&c| c == quad[0]), "quadrant {q}: {quad:?}");
        }
        // and along the Hilbert curve each particle is a lattice neighbour of the one before
        for w in cells.windows(2) {
            assert_eq!(w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1), 1, "{cells:?}");
        }
    }

    /// Every cell of a 2^b grid once, and each after the one before across a shared face.
    fn curve_is_hilbert<const D: usize>(bits: u32) {
        let side = 1u64 << bits;
        let cells: Vec<[u64; 3]> = (0..side.pow(D as u32))
            .map(|c| {
                let mut q = [0; 3];
                for k in 0..D {
                    q[k] = (c / side.pow(k as u32)) % side;
                }
                q
            })
            .collect();
        let mut by_key: Vec<(u64, [u64; 3])> = cells
            .iter()
            .map(|&q| (interleave::<D>(hilbert_transpose::<D>(q, bits), bits), q))
            .collect();
        by_key.sort();
        let keys: Vec<u64> = by_key.iter().map(|k| k.0).collect();
        assert_eq!(
            keys,
            (0..cells.len() as u64).collect::<Vec<_>>(),
            "{D}D: not a bijection onto 0..{}",
            cells.len()
        );
        for w in by_key.windows(2) {
            let step: u64 = (0..D).map(|k| w[0].1[k].abs_diff(w[1].1[k])).sum();
            assert_eq!(
                step, 1,
                "{D}D: {:?} -> {:?} is not a step to a face neighbour",
                w[0].1, w[1].1
            );
        }
    }

    #[test]
    fn consecutive_cells_on_the_curve_share_a_face() {
        curve_is_hilbert::<1>(4);
        curve_is_hilbert::<2>(3);
        curve_is_hilbert::<3>(2);
        curve_is_hilbert::<3>(3);
    }

    #[test]
    fn a_lattice_in_rows_is_not_scattered_and_a_shuffled_one_is() {
        let bnd = Boundary::open();
        let rows: Vec<[f64; 3]> = (0..256)
            .map(|i| [(i % 16) as f64 + 0.5, (i / 16) as f64 + 0.5, 0.0])
            .collect();
        let h = vec![1.2; 256];
        // (open box) each row end jumps back to the next row's start: 15 of 255 successors are apart
        let s = scattered_share::<2>(&rows, &h, 2.0, &bnd);
        assert!((s - 15.0 / 255.0).abs() < 1e-12, "{s}");
        let shuffled: Vec<[f64; 3]> = (0..256).map(|i| rows[(i * 37) % 256]).collect();
        assert!(scattered_share::<2>(&shuffled, &h, 2.0, &bnd) > 0.9);
        let sorted: Vec<[f64; 3]> = hilbert_order::<2>(&shuffled)
            .iter()
            .map(|&i| shuffled[i as usize])
            .collect();
        assert_eq!(scattered_share::<2>(&sorted, &h, 2.0, &bnd), 0.0);
    }

    #[test]
    fn coincident_particles_keep_their_order() {
        let x = vec![[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
        assert_eq!(hilbert_order::<1>(&x), vec![1, 3, 0, 2]);
    }
}
