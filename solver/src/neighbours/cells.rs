use super::PairRule;
use crate::rt::{Boundary, LaneIsa, NeighbourList};
use rayon::prelude::*;

/// Particles binned into cells (counting sort), for gathering neighbours within a radius.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    lo: [f64; 3],
    /// cell size by axis: each periodic axis holds a whole number of cells, each at least the
    /// minimum, chosen on its own (one size for all axes would be set by the axis whose period
    /// divides worst: in the 3D slab's 24 layers, cells 12% wider than needed on every axis, so
    /// more candidates per search)
    cell: [f64; 3],
    nc: [usize; 3],
    periodic: [bool; 3],
    period: [f64; 3],
    /// particle indices ordered by cell; cell c holds `order[start[c]..start[c + 1]]`
    order: Vec<u32>,
    /// positions in the same order: a cell's candidates are read contiguously
    xs: Vec<[f64; 3]>,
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
        let mut cell = [min_cell; 3];
        for k in 0..D {
            if bnd.period[k] > 0.0 {
                periodic[k] = true;
                lo[k] = box_lo[k];
                // the most cells that are each at least min_cell wide
                nc[k] = ((bnd.period[k] / min_cell).floor() as usize).max(1);
                cell[k] = bnd.period[k] / nc[k] as f64;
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
                nc[k] = (((b - a) / min_cell).floor() as usize + 1).clamp(1, 1 << 20);
            }
        }
        let ncell = nc[0] * nc[1] * nc[2];
        let mut grid = CellGrid {
            lo,
            cell,
            nc,
            periodic,
            period: bnd.period,
            order: Vec::new(),
            xs: Vec::new(),
            start: vec![0; ncell + 1],
        };
        // in parallel: the serial parts of a build are what 2 threads cannot speed up
        let cells: Vec<usize> = x.par_iter().with_min_len(4096).map(|p| grid.cell_of(p)).collect();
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
        grid.xs = grid
            .order
            .par_iter()
            .with_min_len(4096)
            .map(|&i| x[i as usize])
            .collect();
        grid
    }

    /// The cell size on axis k.
    pub fn cell_size(&self, k: usize) -> f64 {
        self.cell[k]
    }

    fn coord(&self, p: &[f64; 3], k: usize) -> usize {
        let c = (p[k] - self.lo[k]) / self.cell[k];
        let n = self.nc[k] as i64;
        // positions on periodic axes are kept inside the box by the integrator; truncation
        // then the clamp give floor's cell (below 0 both give 0) without a call to libm's
        // floor, which baseline x86-64 lacks as an instruction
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
            let span = (reach / self.cell[k]).ceil() as i64;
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
            let (lo, hi) = (self.start[cell], self.start[cell + 1]);
            for (&b, xb) in self.order[lo..hi].iter().zip(&self.xs[lo..hi]) {
                let b = b as usize;
                if b == a {
                    continue;
                }
                let r2 = bnd.r2::<D>(p, xb);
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

    /// The cells within `span[k]` cells of cell coordinates `c` on axis k (wrapped on
    /// periodic axes, clipped on open ones), each once, in a fixed order, with the shift that
    /// puts a wrapped cell's positions beside cell `c` (its periodic image). Returns false when
    /// an axis spans the whole box: there a shift cannot give the minimum image, and
    /// distances must be wrapped.
    fn cells_around(&self, c: [i64; 3], span: [i64; 3], out: &mut Vec<(usize, [f64; 3])>) -> bool {
        out.clear();
        let mut range = [(0i64, 0i64); 3];
        let mut shiftable = true;
        for k in 0..D {
            let n = self.nc[k] as i64;
            range[k] = if self.periodic[k] {
                if 2 * span[k] + 1 >= n {
                    shiftable = false;
                    (0, n - 1)
                } else {
                    (c[k] - span[k], c[k] + span[k])
                }
            } else {
                ((c[k] - span[k]).max(0), (c[k] + span[k]).min(n - 1))
            };
        }
        // the ranges reach less than one box length outside (a wider span takes the whole
        // axis): wrap by one add or subtract, as `gather` does (an integer remainder per axis
        // and cell cost more than a small cell's distance tests)
        let wrap = |k: usize, v: i64| -> (usize, f64) {
            let n = self.nc[k] as i64;
            if v < 0 {
                // below the box: the image sits one period lower
                ((v + n) as usize, -self.period_of(k))
            } else if v >= n {
                ((v - n) as usize, self.period_of(k))
            } else {
                (v as usize, 0.0)
            }
        };
        for cz in range[2].0..=range[2].1 {
            for cy in range[1].0..=range[1].1 {
                for cx in range[0].0..=range[0].1 {
                    let ((ix, sx), (iy, sy), (iz, sz)) = (wrap(0, cx), wrap(1, cy), wrap(2, cz));
                    out.push((ix + self.nc[0] * (iy + self.nc[1] * iz), [sx, sy, sz]));
                }
            }
        }
        shiftable
    }

    /// The period of axis k (0 on an open axis).
    fn period_of(&self, k: usize) -> f64 {
        if self.periodic[k] {
            self.period[k]
        } else {
            0.0
        }
    }

    /// Neighbour lists for every particle under the pair rule (parallel, deterministic order),
    /// at the positions the grid was built from, with smoothing lengths `h`.
    /// Work goes by cell: the candidates around a cell are copied once into a contiguous
    /// buffer that each of its particles scans. Each particle keeps only pairs within its
    /// own reach R h_a, so one large h does not widen every search; under `MaxH`, a pair that
    /// only b's larger h reaches (r_ab >= R h_a) is found by b and handed to a.
    pub fn list(&self, h: &[f64], radius: f64, bnd: &Boundary, rule: PairRule) -> NeighbourList {
        self.list_in(h, radius, bnd, rule, LaneIsa::best())
    }

    /// `list`, searched in the instruction set `isa` (the same lists in each; `list` takes the
    /// widest the CPU has). An `isa` this CPU lacks runs the baseline.
    pub fn list_in(&self, h: &[f64], radius: f64, bnd: &Boundary, rule: PairRule, isa: LaneIsa) -> NeighbourList {
        let n = self.xs.len();
        assert_eq!(h.len(), n, "one h per particle of the grid");
        // (AVX-512 searches with AVX2's masks: the list build is not wider there)
        let wide = matches!(isa, LaneIsa::Avx2 | LaneIsa::Avx512) && isa.available();
        // h in cell order, read contiguously as the positions are (a load from `h` per
        // candidate and cell would be a cache miss each)
        let hs: Vec<f64> = self
            .order
            .par_iter()
            .with_min_len(4096)
            .map(|&i| h[i as usize])
            .collect();
        // and each particle's squared reach (R h)^2, once per build rather than once per
        // cell that has it among its candidates
        let reach2: Vec<f64> = hs
            .par_iter()
            .with_min_len(4096)
            .map(|&h| (radius * h) * (radius * h))
            .collect();
        let q = Query {
            hs: &hs,
            reach2: &reach2,
            radius,
            bnd,
            rule,
            wide,
        };
        let ncell = self.start.len() - 1;
        let chunks: Vec<Chunk> = (0..ncell)
            .into_par_iter()
            .step_by(CELL_CHUNK)
            .map(|first| self.list_cells(first..(first + CELL_CHUNK).min(ncell), &q))
            .collect();
        // the handed pairs, by recipient then giver: distinct pairs, so the order is the same
        // whatever the thread count
        let mut handed: Vec<(u32, u32)> = Vec::with_capacity(chunks.iter().map(|c| c.handed.len()).sum());
        for ch in &chunks {
            handed.extend_from_slice(&ch.handed);
        }
        handed.par_sort_unstable();
        // where the pairs handed to each particle start in `handed`
        let mut first = vec![0u32; n + 1];
        for &(r, _) in &handed {
            first[r as usize + 1] += 1;
        }
        for a in 0..n {
            first[a + 1] += first[a];
        }
        let handed_to = |a: u32| &handed[first[a as usize] as usize..first[a as usize + 1] as usize];
        // each chunk's final block, its own hits merged with the pairs handed to its particles
        // (disjoint sets, both in index order), trimmed to its exact size: a list is about a
        // quarter of the solver's memory, and a block grown by doubling holds up to twice it
        #[allow(clippy::type_complexity)] // (the block, its (particle, start, length) index)
        let finals: Vec<(Vec<u32>, Vec<(u32, u32, u32)>)> = chunks
            .into_par_iter()
            .map(|ch| {
                let Chunk { mut idx, mut who, .. } = ch;
                let extra: usize = if handed.is_empty() {
                    0
                } else {
                    who.iter().map(|&(a, _, _)| handed_to(a).len()).sum()
                };
                if extra == 0 {
                    idx.shrink_to_fit();
                    return (idx, who);
                }
                // merged in place from the back: a particle's list only moves towards the end,
                // so every entry is read before it is overwritten (a new block per work item
                // cost an allocation, its page faults and a copy of every list)
                let len0 = idx.len();
                // at most one reallocation, to the exact size
                idx.reserve_exact(extra);
                idx.resize(len0 + extra, 0);
                let mut end = idx.len();
                for w in who.iter_mut().rev() {
                    let (a, s, e) = (w.0, w.1 as usize, w.2 as usize);
                    let g = handed_to(a);
                    let start = end - (e - s) - g.len();
                    if g.is_empty() {
                        idx.copy_within(s..e, start);
                    } else if !sorts_lists::<D>() {
                        // the search's order, then the handed pairs in index order
                        idx.copy_within(s..e, start);
                        for (k, &(_, giver)) in g.iter().enumerate() {
                            idx[start + (e - s) + k] = giver;
                        }
                    } else {
                        merge_from_back(&mut idx, s..e, g, end);
                    }
                    *w = (a, start as u32, end as u32);
                    end = start;
                }
                idx.shrink_to_fit();
                (idx, who)
            })
            .collect();
        let mut at = vec![(0u32, 0u32, 0u32); n];
        let mut blocks = Vec::with_capacity(finals.len());
        for (ci, (idx, who)) in finals.into_iter().enumerate() {
            for &(a, s, e) in &who {
                at[a as usize] = (ci as u32, s, e);
            }
            blocks.push(idx);
        }
        NeighbourList::from_blocks(blocks, at)
    }

    /// The lists of the particles in a run of cells (one work item of `list`), in the widest
    /// instruction set this CPU has: the distance pass and the hit test take 4 candidates per
    /// AVX2 instruction. Comparisons of the same IEEE distances, so the same lists in each.
    fn list_cells(&self, cells: std::ops::Range<usize>, q: &Query) -> Chunk {
        #[cfg(target_arch = "x86_64")]
        if q.wide {
            // SAFETY: `list_in` sets `wide` only where the CPU has AVX2
            return unsafe { self.list_cells_avx2(cells, q) };
        }
        self.list_cells_in::<false>(cells, q)
    }

    /// `list_cells_in` compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn list_cells_avx2(&self, cells: std::ops::Range<usize>, q: &Query) -> Chunk {
        self.list_cells_in::<true>(cells, q)
    }

    /// The body of `list_cells`, always inlined so that each instruction set compiles it whole.
    /// `AVX2`: the hit masks are taken with AVX2 instructions; only `list_cells_avx2`, which
    /// runs where the CPU has them, sets it.
    #[inline(always)]
    fn list_cells_in<const AVX2: bool>(&self, cells: std::ops::Range<usize>, q: &Query) -> Chunk {
        let Query {
            hs,
            reach2,
            radius,
            bnd,
            rule,
            ..
        } = *q;
        let mut ch = Chunk {
            idx: Vec::new(),
            who: Vec::new(),
            handed: Vec::new(),
        };
        let mut around = Vec::new();
        let mut buf_b: Vec<u32> = Vec::new();
        // candidate positions by axis, so that the distance pass vectorises
        let mut buf_x: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        let mut r2s: Vec<f64> = Vec::new();
        // the candidates' squared reaches (R h_b)^2, for the MaxH rule's handed pairs
        let mut buf_rb2: Vec<f64> = Vec::new();
        let chunk_members = self.start[cells.end] - self.start[cells.start];
        for c in cells {
            let (lo, hi) = (self.start[c], self.start[c + 1]);
            if lo == hi {
                continue;
            }
            let members = &self.order[lo..hi];
            let (members_x, members_h, members_r2) = (&self.xs[lo..hi], &hs[lo..hi], &reach2[lo..hi]);
            let mut cc = [0i64; 3];
            let mut rest = c;
            for (k, v) in cc.iter_mut().enumerate().take(D) {
                *v = (rest % self.nc[k]) as i64;
                rest /= self.nc[k];
            }
            let hmax = members_h.iter().copied().fold(0.0, f64::max);
            let mut span = [0i64; 3];
            for k in 0..D {
                span[k] = ((radius * hmax / self.cell[k]).ceil() as i64).max(1);
            }
            // candidates at their periodic image beside this cell: the distance pass then
            // needs no minimum-image wrap
            let shifted = self.cells_around(cc, span, &mut around);
            buf_b.clear();
            buf_rb2.clear();
            for b in buf_x.iter_mut() {
                b.clear();
            }
            // where this cell's own members start among the candidates: each particle finds
            // itself there, so it drops one bit rather than testing every hit against itself
            let mut own_at = usize::MAX;
            for &(o, shift) in &around {
                let (l, r) = (self.start[o], self.start[o + 1]);
                if o == c {
                    own_at = buf_b.len();
                }
                buf_b.extend_from_slice(&self.order[l..r]);
                for k in 0..D {
                    buf_x[k].extend(self.xs[l..r].iter().map(|p| p[k] + shift[k]));
                }
                if rule == PairRule::MaxH {
                    // each candidate's own reach, once per cell rather than once per hit
                    buf_rb2.extend_from_slice(&reach2[l..r]);
                }
            }
            debug_assert!(own_at != usize::MAX, "a cell is among the cells around it");
            let m = buf_b.len();
            // the distances in whole groups of four, the padding at an infinite distance (never
            // a hit), and the candidates in whole blocks of 64 (a block's index 0..64 then
            // needs no bounds check)
            let m4 = m.div_ceil(4) * 4;
            buf_b.resize(m.div_ceil(BITS) * BITS, 0);
            r2s.clear();
            r2s.resize(m4, f64::INFINITY);
            if rule == PairRule::MaxH {
                buf_rb2.resize(m4, 0.0);
            }
            for (j, ((&a, xa), &r2max)) in members.iter().zip(members_x).zip(members_r2).enumerate() {
                // pass 1: distances (branch-free, vectorised)
                if shifted {
                    distances::<D, false>(xa, &buf_x, bnd, &mut r2s[..m]);
                } else {
                    distances::<D, true>(xa, &buf_x, bnd, &mut r2s[..m]);
                }
                // pass 2: the hits, as one bit per candidate (four compares per instruction in
                // AVX2), then read off the set bits: work per hit, not per candidate (a box of
                // cells holds 3-6 candidates per hit)
                let s = ch.idx.len() as u32;
                let me = own_at + j;
                for (c0, (bs, rs)) in buf_b.chunks_exact(BITS).zip(r2s.chunks(BITS)).enumerate() {
                    let bs: &[u32; BITS] = bs.try_into().unwrap();
                    // a within R h_a of b, and under MaxH, b beyond R h_b of a: b's own
                    // search misses a, so a hands itself over
                    let (mut bits, mut give) = if rule == PairRule::MaxH {
                        hit_bits::<AVX2, true>(rs, r2max, &buf_rb2[c0 * BITS..c0 * BITS + rs.len()])
                    } else {
                        hit_bits::<AVX2, false>(rs, r2max, &[])
                    };
                    if me / BITS == c0 {
                        // a itself
                        bits &= !(1u64 << (me % BITS));
                    }
                    give &= bits;
                    while give != 0 {
                        let i = give.trailing_zeros() as usize % BITS;
                        give &= give - 1;
                        ch.handed.push((bs[i], a));
                    }
                    push_hits(&mut ch.idx, bits, bs);
                }
                if sorts_lists::<D>() {
                    ch.idx[s as usize..].sort_unstable();
                }
                ch.who.push((a, s, ch.idx.len() as u32));
                if ch.who.len() == 1 {
                    // the block sized once, from the first list, for the whole work item and
                    // the pairs handed to it: grown by doubling, its reallocations cost about 1%
                    // of a 2D evaluation's instructions (callgrind on `bench_steps --only 2d`)
                    let hits = ch.idx.len();
                    ch.idx.reserve(chunk_members * (hits + hits / 4 + 8));
                    ch.who.reserve(chunk_members);
                }
            }
        }
        ch
    }
}

impl<const D: usize> CellGrid<D> {
    /// For every particle a (by index): a bound on |v_a - v_b| over every particle b within
    /// `reach(a)` of a at the grid's positions, from the box that holds the values of the
    /// cells around a's cell. With v the displacement since a neighbour list was built, it
    /// bounds how far any candidate neighbour has moved relative to a: in a flow that
    /// carries neighbours along together that is far less than twice the largest
    /// displacement, the bound a plain Verlet test uses. Deterministic: maxima and minima.
    pub fn spread_bounds(
        &self,
        value: impl Fn(usize) -> [f64; 3] + Sync,
        reach: impl Fn(usize) -> f64 + Sync,
        out: &mut Vec<f64>,
    ) {
        let ncell = self.start.len() - 1;
        // each cell's box of values (an empty cell's is inverted: it widens no union)
        let boxes: Vec<([f64; 3], [f64; 3])> = (0..ncell)
            .into_par_iter()
            .with_min_len(256)
            .map(|c| {
                let mut b = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
                for &i in &self.order[self.start[c]..self.start[c + 1]] {
                    let v = value(i as usize);
                    for k in 0..D {
                        b.0[k] = b.0[k].min(v[k]);
                        b.1[k] = b.1[k].max(v[k]);
                    }
                }
                b
            })
            .collect();
        // the bounds in the grid's order, a run of cells per work item
        let in_order: Vec<Vec<f64>> = (0..ncell)
            .into_par_iter()
            .step_by(CELL_CHUNK)
            .map(|first| {
                let mut around = Vec::new();
                let mut bounds = Vec::new();
                for c in first..(first + CELL_CHUNK).min(ncell) {
                    let members = &self.order[self.start[c]..self.start[c + 1]];
                    if members.is_empty() {
                        continue;
                    }
                    let far = members.iter().map(|&i| reach(i as usize)).fold(0.0, f64::max);
                    let (mut cc, mut rest, mut span) = ([0i64; 3], c, [0i64; 3]);
                    for k in 0..D {
                        cc[k] = (rest % self.nc[k]) as i64;
                        rest /= self.nc[k];
                        // a particle anywhere in cell c: every point within `far` of it lies
                        // in the cells within `span` of c
                        span[k] = ((far / self.cell[k]).ceil() as i64).max(1);
                    }
                    self.cells_around(cc, span, &mut around);
                    let mut u = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
                    for &(o, _) in &around {
                        for k in 0..D {
                            u.0[k] = u.0[k].min(boxes[o].0[k]);
                            u.1[k] = u.1[k].max(boxes[o].1[k]);
                        }
                    }
                    for &i in members {
                        let v = value(i as usize);
                        let mut s = 0.0;
                        for k in 0..D {
                            let d = (v[k] - u.0[k]).max(u.1[k] - v[k]);
                            s += d * d;
                        }
                        bounds.push(s.sqrt());
                    }
                }
                bounds
            })
            .collect();
        out.clear();
        out.resize(self.order.len(), 0.0);
        for (&i, b) in self.order.iter().zip(in_order.into_iter().flatten()) {
            out[i as usize] = b;
        }
    }
}

/// What `list` searches for: every pair within `radius` h under `rule`.
#[derive(Clone, Copy)]
struct Query<'a> {
    /// h in the grid's order (as `xs` holds the positions)
    hs: &'a [f64],
    /// (radius h)^2 in the same order
    reach2: &'a [f64],
    radius: f64,
    bnd: &'a Boundary,
    rule: PairRule,
    /// search in AVX2 (checked available)
    wide: bool,
}

/// One work item's lists: one block, where each particle's list is in it, and the pairs
/// handed over (recipient, giver).
struct Chunk {
    idx: Vec<u32>,
    who: Vec<(u32, u32, u32)>,
    handed: Vec<(u32, u32)>,
}

/// Squared distances from `pa` to the candidates (positions by axis), minimum-image
/// wrapped if WRAP (else the candidates already sit at their nearest image).
#[inline(always)]
fn distances<const D: usize, const WRAP: bool>(pa: &[f64; 3], bx: &[Vec<f64>; 3], bnd: &Boundary, r2: &mut [f64]) {
    let m = r2.len();
    let d = |k: usize, s: f64| if WRAP { bnd.wrap(k, s) } else { s };
    match D {
        1 => {
            for (r, &x) in r2.iter_mut().zip(&bx[0][..m]) {
                let s = d(0, pa[0] - x);
                *r = s * s;
            }
        }
        2 => {
            for ((r, &x), &y) in r2.iter_mut().zip(&bx[0][..m]).zip(&bx[1][..m]) {
                let (sx, sy) = (d(0, pa[0] - x), d(1, pa[1] - y));
                *r = sx * sx + sy * sy;
            }
        }
        _ => {
            for (((r, &x), &y), &z) in r2.iter_mut().zip(&bx[0][..m]).zip(&bx[1][..m]).zip(&bx[2][..m]) {
                let (sx, sy, sz) = (d(0, pa[0] - x), d(1, pa[1] - y), d(2, pa[2] - z));
                *r = sx * sx + sy * sy + sz * sz;
            }
        }
    }
}

/// Candidates per block of the hit test: one bit each in a u64.
const BITS: usize = 64;

/// For a group of at most 64 squared distances in whole fours: bit i of the first mask set
/// where `r2[i] < t` (a hit), and if `GIVE`, of the second where `r2[i] >= rb2[i]` (b does not
/// reach a). Without a branch per value.
#[inline(always)]
fn hit_bits<const AVX2: bool, const GIVE: bool>(r2: &[f64], t: f64, rb2: &[f64]) -> (u64, u64) {
    debug_assert!(r2.len() <= BITS && r2.len().is_multiple_of(4) && (!GIVE || rb2.len() == r2.len()));
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        use std::arch::x86_64::*;
        let (mut hit, mut give) = (0u64, 0u64);
        // SAFETY: AVX2 is set only by `list_cells_avx2`, which runs where the CPU has AVX2;
        // each load reads four values of a whole group of four
        unsafe {
            let tv = _mm256_set1_pd(t);
            for q in 0..r2.len() / 4 {
                let v = _mm256_loadu_pd(r2[4 * q..4 * q + 4].as_ptr());
                let lt = _mm256_cmp_pd::<_CMP_LT_OQ>(v, tv);
                hit |= (_mm256_movemask_pd(lt) as u64) << (4 * q);
                if GIVE {
                    let ge = _mm256_cmp_pd::<_CMP_GE_OQ>(v, _mm256_loadu_pd(rb2[4 * q..4 * q + 4].as_ptr()));
                    give |= (_mm256_movemask_pd(ge) as u64) << (4 * q);
                }
            }
        }
        return (hit, give);
    }
    let (mut hit, mut give) = (0u64, 0u64);
    for (i, &v) in r2.iter().enumerate() {
        hit |= ((v < t) as u64) << i;
        if GIVE {
            give |= ((v >= rb2[i]) as u64) << i;
        }
    }
    (hit, give)
}

/// Append `block[i]` for each set bit i, lowest first. Gathered in a local buffer first: pushed
/// one by one, the list's length would go through memory at every hit.
#[inline(always)]
fn push_hits(out: &mut Vec<u32>, bits: u64, block: &[u32; BITS]) {
    let mut hits = [0u32; BITS];
    let (mut k, mut b) = (0, bits);
    while b != 0 {
        hits[k % BITS] = block[b.trailing_zeros() as usize % BITS];
        k += 1;
        b &= b - 1;
    }
    out.extend_from_slice(&hits[..k]);
}

/// Merge the sorted list at `own` with the givers of handed pairs (recipient, giver),
/// sorted and disjoint from it, into `idx[end - own.len() - handed.len()..end]`, a range
/// that starts at or after `own.start`.
fn merge_from_back(idx: &mut [u32], own: std::ops::Range<usize>, handed: &[(u32, u32)], end: usize) {
    let (s, mut i, mut j, mut k) = (own.start, own.end, handed.len(), end);
    while j > 0 {
        k -= 1;
        if i > s && idx[i - 1] > handed[j - 1].1 {
            idx[k] = idx[i - 1];
            i -= 1;
        } else {
            idx[k] = handed[j - 1].1;
            j -= 1;
        }
    }
    // k - i - j stays at (start - own.start) >= 0: a write never reaches an own entry not yet
    // read, and the rest of the own list goes to the start of the range
    idx.copy_within(s..i, k - (i - s));
}

/// Does a list build sort each particle's list by index (1D, 2D), or leave it in the order of
/// its search (3D: the cells around the particle's cell in a fixed order, each cell's members
/// in index order, then the pairs handed to it in index order)? Either order is a function of
/// the positions and h the list is built from, so the sums over it are the same with any
/// thread count, and a restart that rebuilds the list from its origin gets the same order.
///
/// In 3D a particle's ~65 hits come from 27 cells, far from sorted: sorting them is a large
/// part of the list build, and the loops over the list run no faster for it. In 2D the force
/// and density loops read their neighbours' fields in memory order from a sorted list and gain
/// more than the sort costs (1D follows 2D). Sorting makes 3D steps about 25% longer, and not
/// sorting makes 2D steps about 2% longer (`bench_steps --threads 1`, `sorts_lists` changed).
#[inline(always)]
pub const fn sorts_lists<const D: usize>() -> bool {
    D < 3
}

/// Cells per parallel work item of a list build.
const CELL_CHUNK: usize = 64;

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

    /// n points uniform in the unit box of D dimensions.
    fn random_points<const D: usize>(n: usize, seed: &mut u64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| {
                let mut p = [0.0; 3];
                for k in 0..D {
                    p[k] = rng(seed);
                }
                p
            })
            .collect()
    }

    /// The unit box, periodic on every axis or open.
    fn unit_box(periodic: bool) -> Boundary {
        if periodic {
            Boundary::new([Some(1.0), Some(1.0), Some(1.0)])
        } else {
            Boundary::open()
        }
    }

    fn compare<const D: usize>(periodic: bool, rule: PairRule, min_cell: f64) {
        let mut s = 0x1234_5678_9abc_def1u64;
        let n = 400;
        let x = random_points::<D>(n, &mut s);
        let h: Vec<f64> = (0..n).map(|_| 0.03 + 0.05 * rng(&mut s)).collect();
        let bnd = unit_box(periodic);
        let grid = CellGrid::<D>::build(&x, &bnd, [0.0; 3], min_cell);
        let nv = naive_list::<D>(&x, &h, 2.0, &bnd, rule);
        let cl = grid.list(&h, 2.0, &bnd, rule);
        // every instruction set the CPU has finds the same lists, in the same order; in
        // index order in 1D and 2D, and in 3D the naive list's entries in the search's order
        for isa in LaneIsa::ALL.into_iter().filter(|i| i.available()) {
            let li = grid.list_in(&h, 2.0, &bnd, rule, isa);
            let what = format!("{D}D periodic={periodic} {rule:?} cells >= {min_cell}, {}", isa.name());
            assert_eq!(li, cl, "{what}: another list than the widest set's");
            if sorts_lists::<D>() {
                assert_eq!(li, nv, "{what}");
            }
            for a in 0..n {
                let mut got = li.of(a).to_vec();
                got.sort_unstable();
                assert_eq!(got, nv.of(a), "{what}, particle {a}");
            }
        }
        // the blocks hold the entries and no spare room (4 bytes an entry, 12 a particle)
        assert_eq!(
            cl.bytes(),
            4 * cl.pairs() + 12 * n,
            "{D}D {rule:?}: a list with spare capacity"
        );
        assert!(nv.pairs() > n, "the test must contain pairs");
    }

    /// `spread_bounds` against brute force: the bound holds for every pair within reach, and
    /// it is zero for a uniform value (a translation moves no particle relative to another).
    fn spread_bound_check<const D: usize>(periodic: bool) {
        let mut s = 0x0bad_cafe_1234_5678u64;
        let n = 300;
        let x = random_points::<D>(n, &mut s);
        let v: Vec<[f64; 3]> = (0..n).map(|_| [rng(&mut s), rng(&mut s), rng(&mut s)]).collect();
        let reach: Vec<f64> = (0..n).map(|_| 0.05 + 0.1 * rng(&mut s)).collect();
        let bnd = unit_box(periodic);
        let far = reach.iter().copied().fold(0.0, f64::max);
        let mut bound = Vec::new();
        // cells as wide as the farthest reach (each cell's 3^D block), and narrower (blocks of
        // 5^D and 7^D cells)
        for cell in [far, 0.4 * far] {
            let grid = CellGrid::<D>::build(&x, &bnd, [0.0; 3], cell);
            grid.spread_bounds(|i| v[i], |i| reach[i], &mut bound);
            for a in 0..n {
                let mut worst: f64 = 0.0;
                for b in 0..n {
                    if bnd.r2::<D>(&x[a], &x[b]) < reach[a] * reach[a] {
                        let d2: f64 = (0..D).map(|k| (v[a][k] - v[b][k]).powi(2)).sum();
                        worst = worst.max(d2.sqrt());
                    }
                }
                assert!(
                    bound[a] >= worst,
                    "{D}D periodic={periodic} cells >= {cell}: particle {a}: bound {} < {worst}",
                    bound[a]
                );
            }
        }
        let grid = CellGrid::<D>::build(&x, &bnd, [0.0; 3], far);
        // local, not global: for a linear field g x (open box) the bound stays within the
        // field's change across a 3^D block of cells, a fraction of its change across the box
        if !periodic {
            let g = [1.0, -2.0, 0.5];
            grid.spread_bounds(
                |i| [g[0] * x[i][0], g[1] * x[i][1], g[2] * x[i][2]],
                |i| reach[i],
                &mut bound,
            );
            let cell = (0..D).map(|k| grid.cell_size(k)).fold(0.0, f64::max);
            let gn = (0..D).map(|k| g[k] * g[k]).sum::<f64>().sqrt();
            let most = bound.iter().copied().fold(0.0, f64::max);
            assert!(
                most <= 2.0 * cell * gn * 1.000001,
                "{D}D: bound {most} for a linear field, cells {cell}"
            );
            assert!(most < 0.5 * gn, "{D}D: bound {most} is not local");
        }
        let shift = [0.25, -0.5, 0.125];
        grid.spread_bounds(|_| shift, |i| reach[i], &mut bound);
        assert!(
            bound.iter().all(|&b| b == 0.0),
            "{D}D: a translation gave a nonzero bound"
        );
    }

    #[test]
    fn spread_bounds_hold_for_every_pair_within_reach_and_vanish_for_a_translation() {
        for periodic in [false, true] {
            spread_bound_check::<1>(periodic);
            spread_bound_check::<2>(periodic);
            spread_bound_check::<3>(periodic);
        }
    }

    #[test]
    fn each_periodic_axis_gets_its_own_cell_size() {
        // the 3D slab's box: 1 x 1 x 0.306 with cells of at least 0.0341 (R h_margin h in 3D)
        let bnd = Boundary::new([Some(1.0), Some(1.0), Some(0.306)]);
        let grid = CellGrid::<3>::build(&[[0.5, 0.5, 0.1]], &bnd, [0.0; 3], 0.0341);
        // x and y: 29 cells of 1/29; z: 8 cells of 0.306/8 (one common size would be 0.306/8)
        assert!((grid.cell_size(0) - 1.0 / 29.0).abs() < 1e-15, "{}", grid.cell_size(0));
        assert!((grid.cell_size(1) - 1.0 / 29.0).abs() < 1e-15, "{}", grid.cell_size(1));
        assert!((grid.cell_size(2) - 0.306 / 8.0).abs() < 1e-15, "{}", grid.cell_size(2));
    }

    #[test]
    fn cell_list_equals_brute_force_in_every_dimension_and_boundary() {
        for periodic in [false, true] {
            for rule in [PairRule::OwnH, PairRule::MaxH] {
                // cells of a quarter of the largest reach (many work items, some with
                // recipients of handed pairs and some without); of the largest reach; and so
                // wide that a search spans the whole periodic box (each cell once, distances
                // wrapped)
                for min_cell in [0.04, 2.0 * 0.08, 0.45] {
                    compare::<1>(periodic, rule, min_cell);
                    compare::<2>(periodic, rule, min_cell);
                    compare::<3>(periodic, rule, min_cell);
                }
            }
        }
    }
}
