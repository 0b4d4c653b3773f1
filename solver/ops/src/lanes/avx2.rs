//! The AVX2 lane set: a lane group in one 256-bit register, written with the intrinsics.
//!
//! The compiler vectorises the portable `Lanes` only in part inside the AVX2 copies of the
//! loops (half-width and single-lane operations, with shuffles between them). Here each
//! operation is one instruction or a fixed short sequence.
//!
//! Every method is `#[inline(always)]` and has no target feature of its own: it is inlined into
//! the caller, the `#[target_feature(enable = "avx2")]` copy of a loop, and compiled there.
//! Values exist only from `Avx2Lanes::new`, whose caller promises that the CPU has AVX2, so a
//! safe method never runs on a CPU without it.
use super::{LaneMask, LaneVec, LANES};
use std::arch::x86_64::*;

/// A lane group's f64s in one AVX2 register.
#[derive(Clone, Copy)]
pub struct Avx2Lanes(__m256d);

/// A lane group's conditions: all bits of a lane set where it holds.
#[derive(Clone, Copy)]
pub struct Avx2Mask(__m256d);

impl Avx2Lanes {
    /// A zero lane group, the first value from which the others are made.
    ///
    /// # Safety
    /// The CPU must have AVX2 (`LaneIsa::Avx2.available()`).
    #[inline(always)]
    pub unsafe fn new() -> Self {
        Avx2Lanes(_mm256_setzero_pd())
    }
}

impl std::fmt::Debug for Avx2Lanes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Avx2Lanes({:?})", self.to_array())
    }
}

// SAFETY (every `unsafe` block below): a value of these types exists only where the CPU has
// AVX2 (see `Avx2Lanes::new`), and the intrinsics need nothing more.
super::lane_arith!(
    Avx2Lanes,
    |a, b| Avx2Lanes(unsafe { _mm256_add_pd(a.0, b.0) }),
    Avx2Lanes(unsafe { _mm256_sub_pd(a.0, b.0) }),
    Avx2Lanes(unsafe { _mm256_mul_pd(a.0, b.0) }),
    Avx2Lanes(unsafe { _mm256_div_pd(a.0, b.0) }),
    |a| Avx2Lanes(unsafe { _mm256_xor_pd(a.0, _mm256_set1_pd(-0.0)) })
);

impl Avx2Lanes {
    /// `fmax` and `fmin`: `m` = `op(b, a)`, which returns `a` on equal values (so
    /// max(+0, -0) = +0), and `b` where `a` is NaN.
    #[inline(always)]
    fn nan_loses(self, o: Self, m: __m256d) -> Self {
        unsafe { Avx2Lanes(_mm256_blendv_pd(m, o.0, _mm256_cmp_pd::<_CMP_UNORD_Q>(self.0, self.0))) }
    }
}

impl LaneVec for Avx2Lanes {
    type Mask = Avx2Mask;
    super::four_lanes!();
    #[inline(always)]
    fn splat(self, v: f64) -> Self {
        Avx2Lanes(unsafe { _mm256_set1_pd(v) })
    }
    #[inline(always)]
    fn load(self, bs: &[usize; LANES], f: impl Fn(usize) -> f64) -> Self {
        Avx2Lanes(unsafe { _mm256_setr_pd(f(bs[0]), f(bs[1]), f(bs[2]), f(bs[3])) })
    }
    #[inline(always)]
    fn from_array(self, a: [f64; LANES]) -> Self {
        Avx2Lanes(unsafe { _mm256_loadu_pd(a.as_ptr()) })
    }
    #[inline(always)]
    fn to_array(self) -> [f64; LANES] {
        let mut a = [0.0; LANES];
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn first(self, k: usize) -> Avx2Mask {
        unsafe {
            let lane = _mm256_setr_epi64x(0, 1, 2, 3);
            Avx2Mask(_mm256_castsi256_pd(_mm256_cmpgt_epi64(
                _mm256_set1_epi64x(k as i64),
                lane,
            )))
        }
    }
    #[inline(always)]
    fn mask_splat(self, v: bool) -> Avx2Mask {
        Avx2Mask(unsafe { _mm256_castsi256_pd(_mm256_set1_epi64x(-(v as i64))) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Avx2Lanes(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Avx2Lanes(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.nan_loses(o, unsafe { _mm256_min_pd(o.0, self.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.nan_loses(o, unsafe { _mm256_max_pd(o.0, self.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Avx2Mask {
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn le(self, o: Self) -> Avx2Mask {
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Avx2Mask {
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Avx2Mask {
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn select(m: Avx2Mask, a: Self, b: Self) -> Self {
        Avx2Lanes(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
    }
}

impl LaneMask for Avx2Mask {
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        Avx2Mask(unsafe { _mm256_and_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        Avx2Mask(unsafe { _mm256_or_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn not(self) -> Self {
        Avx2Mask(unsafe { _mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
    }
    #[inline(always)]
    fn any(self) -> bool {
        unsafe { _mm256_movemask_pd(self.0) != 0 }
    }
}
