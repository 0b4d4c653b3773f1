//! The AVX-512 lane set: two lane groups (eight neighbours) in one 512-bit register.
//!
//! A pair body runs on eight neighbours at once. Its terms are then added to partial sums that
//! stay `LANES` (four) wide, the lower group first and then the upper one (`acc_add`), which is
//! the order in which the four-wide sets add two successive groups. So this set gives their
//! bits: a group of four that lies wholly past the support adds +0 here where they skip it, and
//! a partial sum is never -0 (it starts at +0, and IEEE addition gives -0 only from two -0s),
//! so adding +0 leaves it as it was.
//!
//! Every method is `#[inline(always)]` without a target feature of its own, and is compiled
//! inside the `#[target_feature(enable = "avx512f")]` copy of a loop. Values exist only from
//! `Avx512Lanes::new`, whose caller promises that the CPU has AVX-512F.
use super::{LaneMask, LaneVec, LANES};
use std::arch::x86_64::*;

/// Lanes in one register: two lane groups.
const WIDE: usize = 2 * LANES;

/// Eight f64s in one AVX-512 register. As a partial sum only the lower four are used.
#[derive(Clone, Copy)]
pub struct Avx512Lanes(__m512d);

/// Eight conditions, one bit each, in a mask register.
#[derive(Clone, Copy)]
pub struct Avx512Mask(__mmask8);

impl Avx512Lanes {
    /// A zero register, the first value from which the others are made.
    ///
    /// # Safety
    /// The CPU must have AVX-512F (`LaneIsa::Avx512.available()`).
    #[inline(always)]
    pub unsafe fn new() -> Self {
        Avx512Lanes(_mm512_setzero_pd())
    }

    /// The lower lane group.
    #[inline(always)]
    fn lo(self) -> __m256d {
        unsafe { _mm512_castpd512_pd256(self.0) }
    }

    /// The upper lane group.
    #[inline(always)]
    fn hi(self) -> __m256d {
        unsafe { _mm512_extractf64x4_pd::<1>(self.0) }
    }

    /// A partial sum from its four lanes (the upper four zero).
    #[inline(always)]
    fn partial(a: __m256d) -> Self {
        Avx512Lanes(unsafe { _mm512_zextpd256_pd512(a) })
    }
}

impl std::fmt::Debug for Avx512Lanes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Avx512Lanes({:?})", self.to_array())
    }
}

/// `fmax` and `fmin` on four lanes: `m` = `op(b, a)`, which returns `a` on equal values,
/// and `b` where `a` is NaN (as the AVX2 set computes them).
#[inline(always)]
fn nan_loses_256(a: __m256d, b: __m256d, m: __m256d) -> __m256d {
    unsafe { _mm256_blendv_pd(m, b, _mm256_cmp_pd::<_CMP_UNORD_Q>(a, a)) }
}

/// Flip every sign bit (AVX-512F has no f64 xor without DQ; the integer one is the same).
#[inline(always)]
fn flip_signs(a: __m512d) -> __m512d {
    unsafe { _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(a), _mm512_set1_epi64(i64::MIN))) }
}

// SAFETY (every `unsafe` block below): a value of these types exists only where the CPU has
// AVX-512F (see `Avx512Lanes::new`), which implies AVX2, and the intrinsics need nothing more.
super::lane_arith!(
    Avx512Lanes,
    |a, b| Avx512Lanes(unsafe { _mm512_add_pd(a.0, b.0) }),
    Avx512Lanes(unsafe { _mm512_sub_pd(a.0, b.0) }),
    Avx512Lanes(unsafe { _mm512_mul_pd(a.0, b.0) }),
    Avx512Lanes(unsafe { _mm512_div_pd(a.0, b.0) }),
    |a| Avx512Lanes(flip_signs(a.0))
);

impl Avx512Lanes {
    /// `m` = `op(o, self)`, with `o` where `self` is NaN.
    #[inline(always)]
    fn nan_loses(self, o: Self, m: __m512d) -> Self {
        unsafe {
            Avx512Lanes(_mm512_mask_blend_pd(
                _mm512_cmp_pd_mask::<_CMP_UNORD_Q>(self.0, self.0),
                m,
                o.0,
            ))
        }
    }
}

impl LaneVec for Avx512Lanes {
    type Mask = Avx512Mask;
    const WIDTH: usize = WIDE;
    type Idx = [usize; WIDE];
    type Arr = [f64; WIDE];
    #[inline(always)]
    fn splat(self, v: f64) -> Self {
        Avx512Lanes(unsafe { _mm512_set1_pd(v) })
    }
    #[inline(always)]
    fn load(self, bs: &[usize; WIDE], f: impl Fn(usize) -> f64) -> Self {
        Avx512Lanes(unsafe {
            _mm512_setr_pd(
                f(bs[0]),
                f(bs[1]),
                f(bs[2]),
                f(bs[3]),
                f(bs[4]),
                f(bs[5]),
                f(bs[6]),
                f(bs[7]),
            )
        })
    }
    #[inline(always)]
    fn from_array(self, a: [f64; WIDE]) -> Self {
        Avx512Lanes(unsafe { _mm512_loadu_pd(a.as_ptr()) })
    }
    #[inline(always)]
    fn to_array(self) -> [f64; WIDE] {
        let mut a = [0.0; WIDE];
        unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn first(self, k: usize) -> Avx512Mask {
        Avx512Mask(((1u32 << k.min(WIDE)) - 1) as u8)
    }
    #[inline(always)]
    fn mask_splat(self, v: bool) -> Avx512Mask {
        Avx512Mask(if v { 0xff } else { 0 })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Avx512Lanes(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Avx512Lanes(unsafe { _mm512_abs_pd(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.nan_loses(o, unsafe { _mm512_min_pd(o.0, self.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.nan_loses(o, unsafe { _mm512_max_pd(o.0, self.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Avx512Mask {
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn le(self, o: Self) -> Avx512Mask {
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Avx512Mask {
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Avx512Mask {
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn select(m: Avx512Mask, a: Self, b: Self) -> Self {
        Avx512Lanes(unsafe { _mm512_mask_blend_pd(m.0, b.0, a.0) })
    }
    // partial sums: four lanes, the lower group added first
    #[inline(always)]
    fn acc_add(self, v: Self) -> Self {
        Self::partial(unsafe { _mm256_add_pd(_mm256_add_pd(self.lo(), v.lo()), v.hi()) })
    }
    #[inline(always)]
    fn acc_sub(self, v: Self) -> Self {
        Self::partial(unsafe { _mm256_sub_pd(_mm256_sub_pd(self.lo(), v.lo()), v.hi()) })
    }
    #[inline(always)]
    fn acc_max(self, v: Self) -> Self {
        let max = |a: __m256d, b: __m256d| nan_loses_256(a, b, unsafe { _mm256_max_pd(b, a) });
        Self::partial(max(max(self.lo(), v.lo()), v.hi()))
    }
}

impl LaneMask for Avx512Mask {
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        Avx512Mask(self.0 & o.0)
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        Avx512Mask(self.0 | o.0)
    }
    #[inline(always)]
    fn not(self) -> Self {
        Avx512Mask(!self.0)
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0 != 0
    }
}
