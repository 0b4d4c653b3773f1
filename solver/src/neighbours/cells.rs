use super::PairRule;
use crate::rt::{Boundary, NeighbourList};
use rayon::prelude::*;

/// Particles binned into cubic cells (counting sort), for gathering neighbours within a radius.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    lo: [f64; 3],
    cell: f64,
    nc: [usize; 3],
    periodic: [bool; 3],
    /// particle indices ordered by cell; cell c holds `order[start[c]..start[c + 1]]`
    order: Vec<u32>,
    start: Vec<usize>,
}

impl<const D: usize> CellGrid<D> {
    /// Bin particles into cells of side at least `min_cell`. Periodic axes span their box
    /// (`box_lo`, period from `bnd`); open axes span the particles' extent.
    pub fn build(x: &[[f64; 3]], bnd: &Boundary, box_lo: [f64; 3], min_cell: f64) -> Self {
        let mut lo = [0.0; 3];
        let mut nc = [1usize; 3];
        let mut periodic = [false; 3];
        let min_cell = min_cell.max(1e-300);
        let mut cell = min_cell;
        // a common cell size for all axes: the smallest that is >= min_cell on every periodic axis
        for k in 0..D {
            if bnd.period[k] > 0.0 {
                periodic[k] = true;
                let n = ((bnd.period[k] / min_cell).floor() as usize).max(1);
                cell = cell.max(bnd.period[k] / n as f64);
            }
        }
        for k in 0..D {
            if periodic[k] {
                lo[k] = box_lo[k];
                // floor: every cell is at least `cell` wide (the last one may be wider)
                nc[k] = ((bnd.period[k] / cell).floor() as usize).max(1);
            } else {
                let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
                for p in x {
                    a = a.min(p[k]);
                    b = b.max(p[k]);
                }
                if !a.is_finite() {
                    a = 0.0;
                    b = 0.0;
                }
                lo[k] = a;
                nc[k] = (((b - a) / cell).floor() as usize + 1).clamp(1, 1 << 20);
            }
        }
        let ncell = nc[0] * nc[1] * nc[2];
        let mut grid = CellGrid {
            lo,
            cell,
            nc,
            periodic,
            order: Vec::new(),
            start: vec![0; ncell + 1],
        };
        let cells: Vec<usize> = x.iter().map(|p| grid.cell_of(p)).collect();
        for &c in &cells {
            grid.start[c + 1] += 1;
        }
        for c in 0..ncell {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        grid.order = vec![0; x.len()];
        for (i, &c) in cells.iter().enumerate() {
            grid.order[fill[c]] = i as u32;
            fill[c] += 1;
        }
        grid
    }

    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    fn coord(&self, p: &[f64; 3], k: usize) -> usize {
        let c = ((p[k] - self.lo[k]) / self.cell).floor();
        let n = self.nc[k] as i64;
        // positions on periodic axes are kept inside the box by the integrator
        (c as i64).clamp(0, n - 1) as usize
    }

    fn cell_of(&self, p: &[f64; 3]) -> usize {
        let mut idx = 0;
        for k in (0..D).rev() {
            idx = idx * self.nc[k] + self.coord(p, k);
        }
        idx
    }

    /// Particles b != a with r_ab < radius_of(b), searching cells within `reach` of a.
    pub fn gather(
        &self,
        x: &[[f64; 3]],
        bnd: &Boundary,
        a: usize,
        reach: f64,
        mut keep: impl FnMut(usize, f64) -> bool,
        out: &mut Vec<u32>,
    ) {
        let p = &x[a];
        let mut range = [(0i64, 0i64); 3];
        for k in 0..D {
            let n = self.nc[k] as i64;
            let c = self.coord(p, k) as i64;
            let span = (reach / self.cell).ceil() as i64;
            if self.periodic[k] {
                if 2 * span + 1 >= n {
                    range[k] = (0, n - 1);
                } else {
                    range[k] = (c - span, c + span);
                }
            } else {
                range[k] = ((c - span).max(0), (c + span).min(n - 1));
            }
        }
        // ranges reach at most one box length outside: wrap by adding or subtracting (an integer
        // remainder per cell visited costs more than the distance tests it guards)
        let wrap = |k: usize, c: i64| -> usize {
            let n = self.nc[k] as i64;
            (if c < 0 {
                c + n
            } else if c >= n {
                c - n
            } else {
                c
            }) as usize
        };
        let mut visit = |cell: usize, out: &mut Vec<u32>| {
            for &b in &self.order[self.start[cell]..self.start[cell + 1]] {
                let b = b as usize;
                if b == a {
                    continue;
                }
                let mut r2 = 0.0;
                for k in 0..D {
                    let s = bnd.wrap(k, p[k] - x[b][k]);
                    r2 += s * s;
                }
                if keep(b, r2) {
                    out.push(b as u32);
                }
            }
        };
        let (z0, z1) = if D > 2 { range[2] } else { (0, 0) };
        let (y0, y1) = if D > 1 { range[1] } else { (0, 0) };
        for cz in z0..=z1 {
            for cy in y0..=y1 {
                for cx in range[0].0..=range[0].1 {
                    let mut idx = wrap(0, cx);
                    if D > 1 {
                        idx += self.nc[0] * wrap(1, cy);
                    }
                    if D > 2 {
                        idx += self.nc[0] * self.nc[1] * wrap(2, cz);
                    }
                    visit(idx, out);
                }
            }
        }
    }

    /// Neighbour lists for every particle under the pair rule (parallel, deterministic order).
    /// Each particle searches only its own reach R h_a; the pairs that only b's larger h
    /// reaches come from transposing the lists, so one large h does not widen every search.
    pub fn list(&self, x: &[[f64; 3]], h: &[f64], radius: f64, bnd: &Boundary, rule: PairRule) -> NeighbourList {
        let own: Vec<Vec<u32>> = (0..x.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|a| {
                let mut out = Vec::new();
                let ha = h[a];
                let r2max = (radius * ha) * (radius * ha);
                self.gather(x, bnd, a, radius * ha, |_, r2| r2 < r2max, &mut out);
                out.sort_unstable();
                out
            })
            .collect();
        if rule == PairRule::OwnH {
            return NeighbourList::from_lists(&own);
        }
        // transpose: a appears in b's list => b is a neighbour of a under max(h_a, h_b)
        let n = x.len();
        let mut start = vec![0usize; n + 1];
        for l in &own {
            for &a in l {
                start[a as usize + 1] += 1;
            }
        }
        for a in 0..n {
            start[a + 1] += start[a];
        }
        let mut fill = start.clone();
        let mut trans = vec![0u32; start[n]];
        for (b, l) in own.iter().enumerate() {
            for &a in l {
                trans[fill[a as usize]] = b as u32;
                fill[a as usize] += 1;
            }
        }
        let merged: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|a| {
                let (p, q) = (&own[a], &trans[start[a]..start[a + 1]]);
                let mut out = Vec::with_capacity(p.len() + q.len());
                let (mut i, mut j) = (0, 0);
                while i < p.len() || j < q.len() {
                    let next = if j >= q.len() || (i < p.len() && p[i] <= q[j]) {
                        i += 1;
                        p[i - 1]
                    } else {
                        j += 1;
                        q[j - 1]
                    };
                    if out.last() != Some(&next) {
                        out.push(next);
                    }
                }
                out
            })
            .collect();
        NeighbourList::from_lists(&merged)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::naive_list;

    fn rng(seed: &mut u64) -> f64 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn compare<const D: usize>(periodic: bool, rule: PairRule) {
        let mut s = 0x1234_5678_9abc_def1u64;
        let n = 400;
        let x: Vec<[f64; 3]> = (0..n)
            .map(|_| {
                let mut p = [0.0; 3];
                for k in 0..D {
                    p[k] = rng(&mut s);
                }
                p
            })
            .collect();
        let h: Vec<f64> = (0..n).map(|_| 0.03 + 0.05 * rng(&mut s)).collect();
        let bnd = if periodic {
            Boundary::new([Some(1.0), Some(1.0), Some(1.0)])
        } else {
            Boundary::open()
        };
        let grid = CellGrid::<D>::build(&x, &bnd, [0.0; 3], 2.0 * 0.08);
        let cl = grid.list(&x, &h, 2.0, &bnd, rule);
        let nv = naive_list::<D>(&x, &h, 2.0, &bnd, rule);
        assert_eq!(cl, nv, "{D}D periodic={periodic} {rule:?}");
        assert!(nv.pairs() > n, "the test must contain pairs");
    }

    #[test]
    fn cell_list_equals_brute_force_in_every_dimension_and_boundary() {
        for periodic in [false, true] {
            for rule in [PairRule::OwnH, PairRule::MaxH] {
                compare::<1>(periodic, rule);
                compare::<2>(periodic, rule);
                compare::<3>(periodic, rule);
            }
        }
    }
}
