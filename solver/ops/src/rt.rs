//! Runtime support that generated loops refer to (`::spmhd::rt`): the kernel interface,
//! boundaries, neighbour lists and error types. Nothing physical lives here.
pub use crate::lanes::{
    baseline_lanes, fmax, fmin, BaselineLanes, BaselineSet, LaneBody, LaneIsa, LaneMask, LaneSet, LaneVec, Lanes, Mask,
    LANES,
};
#[cfg(target_arch = "x86_64")]
pub use crate::lanes::{Avx2Lanes, Avx2Mask, Avx2Set, Avx512Lanes, Avx512Mask, Avx512Set, Sse2Lanes, Sse2Mask};
pub use rayon;

/// A smoothing kernel W(r, h) = C_d h^-d w(r/h), with compact support of radius `RADIUS` (in h).
pub trait Kernel: Copy + Send + Sync + 'static {
    const NAME: &'static str;
    /// Which built-in kernel this is (`crate::variants` compiles its loops); none for a
    /// kernel of one's own, which runs a loop instantiated for it by its caller.
    const KIND: Option<crate::kernels::KernelKind> = None;
    const RADIUS: f64;
    /// h_fact giving this kernel the same standard deviation as M4 at 1.2 (SPEC.md 1.3).
    const DEFAULT_HFACT: f64;
    /// Normalisation C_d.
    fn norm(dim: usize) -> f64;
    /// (w(q), dw/dq); zero for q >= RADIUS.
    fn w_dw(q: f64, dim: usize) -> (f64, f64);
    /// `w_dw` for a lane group (the lane form of the pair loops). Override it with a
    /// branch-free form that gives the same bits, so that the lanes vectorise.
    #[inline(always)]
    fn w_dw_lanes<V: LaneVec>(q: V, dim: usize) -> (V, V) {
        let (qs, mut w, mut dw) = (q.to_array(), V::Arr::default(), V::Arr::default());
        for l in 0..V::WIDTH {
            (w.as_mut()[l], dw.as_mut()[l]) = Self::w_dw(qs.as_ref()[l], dim);
        }
        (q.from_array(w), q.from_array(dw))
    }
}

/// 1.5 2^52: adding and subtracting it rounds a float of magnitude below 2^51 to an integer
/// (`Boundary::wrap` and `wrap_lanes`, one constant for both forms).
const WRAP_ROUND: f64 = 6755399441055744.0;

/// Periodic wrap per axis: `period[k]` = box length, `inv_period[k]` its inverse; both 0 for an
/// open axis, so that the minimum-image shift in the pair loop is branch-free.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Boundary {
    pub period: [f64; 3],
    pub inv_period: [f64; 3],
}

impl Boundary {
    pub fn open() -> Self {
        Self::default()
    }
    /// `lengths[k] = Some(L)` for a periodic axis.
    pub fn new(lengths: [Option<f64>; 3]) -> Self {
        let mut b = Self::default();
        for (k, l) in lengths.into_iter().enumerate() {
            if let Some(l) = l {
                b.period[k] = l;
                b.inv_period[k] = 1.0 / l;
            }
        }
        b
    }
    /// Minimum-image separation, as the generated loops compute it: s - L round(s / L)
    /// on a periodic axis (inv_period = 1/L), s on an open one (inv_period = 0). The rounding
    /// adds and subtracts 1.5 2^52 instead of an integer conversion: plain float arithmetic,
    /// which vectorises, where a saturating `as i32` does not.
    #[inline(always)]
    pub fn wrap(&self, k: usize, s: f64) -> f64 {
        let r = (s * self.inv_period[k] + WRAP_ROUND) - WRAP_ROUND;
        s - self.period[k] * r
    }
    /// Squared minimum-image distance between two positions in D dimensions.
    #[inline(always)]
    pub fn r2<const D: usize>(&self, a: &[f64; 3], b: &[f64; 3]) -> f64 {
        let mut r2 = 0.0;
        for k in 0..D {
            let s = self.wrap(k, a[k] - b[k]);
            r2 += s * s;
        }
        r2
    }
    /// `wrap` for a lane group.
    #[inline(always)]
    pub fn wrap_lanes<V: LaneVec>(&self, k: usize, s: V) -> V {
        let (ip, p) = (s.splat(self.inv_period[k]), s.splat(self.period[k]));
        let r = (s * ip + s.splat(WRAP_ROUND)) - s.splat(WRAP_ROUND);
        s - p * r
    }
}

/// Neighbours of every particle: `of(a)` lists the b != a within range, in increasing index in
/// 1D and 2D, and in the order of the cell search in 3D (`neighbours::cells::sorts_lists`).
/// The lists are stored in blocks (a parallel build writes one block per work item, so no
/// serial pass copies them into one array); `at[a]` says where a's list is.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    blocks: Vec<Vec<u32>>,
    /// (block, start, end) of each particle's list
    at: Vec<(u32, u32, u32)>,
    pairs: usize,
}

impl NeighbourList {
    pub fn from_lists(lists: &[Vec<u32>]) -> Self {
        let mut at = Vec::with_capacity(lists.len());
        let mut idx = Vec::with_capacity(lists.iter().map(|l| l.len()).sum());
        for l in lists {
            let s = idx.len() as u32;
            idx.extend_from_slice(l);
            at.push((0, s, idx.len() as u32));
        }
        Self::from_blocks(vec![idx], at)
    }
    /// Lists already in blocks: particle a's list is `blocks[at[a].0][at[a].1..at[a].2]`.
    pub fn from_blocks(blocks: Vec<Vec<u32>>, at: Vec<(u32, u32, u32)>) -> Self {
        let pairs = at.iter().map(|&(_, s, e)| (e - s) as usize).sum();
        NeighbourList { blocks, at, pairs }
    }
    #[inline]
    pub fn of(&self, a: usize) -> &[u32] {
        let (b, s, e) = self.at[a];
        &self.blocks[b as usize][s as usize..e as usize]
    }
    pub fn len(&self) -> usize {
        self.at.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn pairs(&self) -> usize {
        self.pairs
    }
    /// Bytes held by the lists (a figure for the memory table).
    pub fn bytes(&self) -> usize {
        self.blocks.iter().map(|b| b.capacity() * 4).sum::<usize>() + self.at.capacity() * 12
    }
}

/// Two lists are equal when every particle has the same neighbours, however they are stored.
impl PartialEq for NeighbourList {
    fn eq(&self, o: &Self) -> bool {
        self.len() == o.len() && (0..self.len()).all(|a| self.of(a) == o.of(a))
    }
}

/// A loop was asked for an impossible variant (bad effect combination, dimension, lengths).
#[derive(Clone, Debug, PartialEq)]
pub struct EffectError(pub String);

impl std::fmt::Display for EffectError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for EffectError {}

/// Metadata of one operator inside a generated loop.
#[derive(Clone, Copy, Debug)]
pub struct Operator {
    pub name: &'static str,
    /// the effect condition, or "always"
    pub when: &'static str,
    /// the formula from the operator's doc comment
    pub formula: &'static str,
}
