//! The SSE2 lane set: a lane group in two 128-bit registers, written with the intrinsics.
//!
//! SSE2 is the x86-64 baseline, so these run on any x86-64 CPU and need no check. The compiler
//! vectorises the portable `Lanes` only in part: with these the baseline force loop runs in
//! 0.88x (2D) and 0.77x (3D) its hand-written twin's time, with `Lanes` in 1.10x and 0.94x
//! (`bench_kernels`). SSE2 has no blend, so a select is and / and-not / or.
use super::{LaneMask, LaneVec, LANES};
use std::arch::x86_64::*;

/// A lane group's f64s in two SSE2 registers (lanes 0-1, 2-3).
#[derive(Clone, Copy)]
pub struct Sse2Lanes([__m128d; 2]);

/// A lane group's conditions: all bits of a lane set where it holds.
#[derive(Clone, Copy)]
pub struct Sse2Mask([__m128d; 2]);

// SAFETY (every `unsafe` block below that calls an intrinsic): SSE2 is part of the x86-64
// baseline, so every x86-64 CPU has it.

/// `f` on both halves.
macro_rules! halves {
    ($t:ident, |$x:ident| $e:expr) => {
        $t([
            {
                let $x = 0;
                unsafe { $e }
            },
            {
                let $x = 1;
                unsafe { $e }
            },
        ])
    };
}

impl Sse2Lanes {
    /// A zero lane group, the first value from which the others are made.
    #[inline(always)]
    pub fn new() -> Self {
        Sse2Lanes([unsafe { _mm_setzero_pd() }; 2])
    }
}

impl Default for Sse2Lanes {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for Sse2Lanes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Sse2Lanes({:?})", self.to_array())
    }
}

/// `a` where `m` holds, else `b`.
#[inline(always)]
fn blend(m: __m128d, a: __m128d, b: __m128d) -> __m128d {
    unsafe { _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b)) }
}

impl Sse2Lanes {
    /// `m` (an `op(b, a)` of `fmax` or `fmin`), with `b` where `a` is NaN.
    #[inline(always)]
    fn nan_loses(self, o: Self, m: Self) -> Self {
        halves!(Sse2Lanes, |i| blend(
            _mm_cmpunord_pd(self.0[i], self.0[i]),
            o.0[i],
            m.0[i]
        ))
    }
}

super::lane_arith!(
    Sse2Lanes,
    |a, b| halves!(Sse2Lanes, |i| _mm_add_pd(a.0[i], b.0[i])),
    halves!(Sse2Lanes, |i| _mm_sub_pd(a.0[i], b.0[i])),
    halves!(Sse2Lanes, |i| _mm_mul_pd(a.0[i], b.0[i])),
    halves!(Sse2Lanes, |i| _mm_div_pd(a.0[i], b.0[i])),
    |a| halves!(Sse2Lanes, |i| _mm_xor_pd(a.0[i], _mm_set1_pd(-0.0)))
);

impl LaneVec for Sse2Lanes {
    type Mask = Sse2Mask;
    super::four_lanes!();
    #[inline(always)]
    fn splat(self, v: f64) -> Self {
        Sse2Lanes([unsafe { _mm_set1_pd(v) }; 2])
    }
    #[inline(always)]
    fn load(self, bs: &[usize; LANES], f: impl Fn(usize) -> f64) -> Self {
        let (l0, l1, l2, l3) = (f(bs[0]), f(bs[1]), f(bs[2]), f(bs[3]));
        Sse2Lanes(unsafe { [_mm_setr_pd(l0, l1), _mm_setr_pd(l2, l3)] })
    }
    #[inline(always)]
    fn from_array(self, a: [f64; LANES]) -> Self {
        Sse2Lanes(unsafe { [_mm_setr_pd(a[0], a[1]), _mm_setr_pd(a[2], a[3])] })
    }
    #[inline(always)]
    fn to_array(self) -> [f64; LANES] {
        let mut a = [0.0; LANES];
        // SAFETY: two stores of two f64 each into a's four; SSE2 is baseline
        unsafe {
            _mm_storeu_pd(a.as_mut_ptr(), self.0[0]);
            _mm_storeu_pd(a.as_mut_ptr().add(2), self.0[1]);
        }
        a
    }
    #[inline(always)]
    fn first(self, k: usize) -> Sse2Mask {
        let on = |l: usize| -((l < k) as i64);
        Sse2Mask(unsafe {
            [
                _mm_castsi128_pd(_mm_set_epi64x(on(1), on(0))),
                _mm_castsi128_pd(_mm_set_epi64x(on(3), on(2))),
            ]
        })
    }
    #[inline(always)]
    fn mask_splat(self, v: bool) -> Sse2Mask {
        Sse2Mask([unsafe { _mm_castsi128_pd(_mm_set1_epi64x(-(v as i64))) }; 2])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        halves!(Sse2Lanes, |i| _mm_sqrt_pd(self.0[i]))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        halves!(Sse2Lanes, |i| _mm_andnot_pd(_mm_set1_pd(-0.0), self.0[i]))
    }
    /// `fmin`: `b` where `a` is NaN, else min(b, a), which returns `a` on equal values.
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.nan_loses(o, halves!(Sse2Lanes, |i| _mm_min_pd(o.0[i], self.0[i])))
    }
    /// `fmax` (see `min`).
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.nan_loses(o, halves!(Sse2Lanes, |i| _mm_max_pd(o.0[i], self.0[i])))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Sse2Mask {
        halves!(Sse2Mask, |i| _mm_cmplt_pd(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Sse2Mask {
        halves!(Sse2Mask, |i| _mm_cmple_pd(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Sse2Mask {
        halves!(Sse2Mask, |i| _mm_cmpgt_pd(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Sse2Mask {
        halves!(Sse2Mask, |i| _mm_cmpge_pd(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn select(m: Sse2Mask, a: Self, b: Self) -> Self {
        Sse2Lanes([blend(m.0[0], a.0[0], b.0[0]), blend(m.0[1], a.0[1], b.0[1])])
    }
}

impl LaneMask for Sse2Mask {
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        halves!(Sse2Mask, |i| _mm_and_pd(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        halves!(Sse2Mask, |i| _mm_or_pd(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn not(self) -> Self {
        halves!(Sse2Mask, |i| _mm_xor_pd(
            self.0[i],
            _mm_castsi128_pd(_mm_set1_epi64x(-1))
        ))
    }
    #[inline(always)]
    fn any(self) -> bool {
        unsafe { (_mm_movemask_pd(self.0[0]) | _mm_movemask_pd(self.0[1])) != 0 }
    }
}
