//! Four neighbours at a time: the value type of the generated pair loops' lane form.
//!
//! A generated loop evaluates its pair terms for `LANES` neighbours at once, on `Lanes`
//! (one f64 per neighbour) and `Mask` (one bool per neighbour). Every operation is
//! element-wise IEEE arithmetic, written as plain loops over the lanes that the compiler
//! turns into vector instructions (SSE2, the baseline x86-64 target, or AVX2 where the CPU has
//! it: `LaneIsa`). No operation is fused or reassociated, so a lane computes exactly the bits
//! the scalar form computes for the same pair; only the order of the final sum over neighbours
//! differs (four partial sums, added pairwise at the end). The DSL generates this form for
//! pair bodies of at least `sphdsl::LANE_FORM_MIN_FLOPS` (`select_lanes`: the force and
//! density loops); the solver runs it for M4 in 2D and 3D and the scalar form elsewhere
//! (`variants.rs`).
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};
use std::sync::atomic::{AtomicU8, Ordering};

/// Neighbours per lane group.
pub const LANES: usize = 4;

/// One f64 per neighbour of a lane group.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes(pub [f64; LANES]);

/// One condition per neighbour of a lane group.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mask(pub [bool; LANES]);

macro_rules! lanewise {
    ($a:expr, |$x:ident| $e:expr) => {{
        let a = $a;
        Lanes([
            {
                let $x = a.0[0];
                $e
            },
            {
                let $x = a.0[1];
                $e
            },
            {
                let $x = a.0[2];
                $e
            },
            {
                let $x = a.0[3];
                $e
            },
        ])
    }};
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a, $b);
        Lanes([
            {
                let ($x, $y) = (a.0[0], b.0[0]);
                $e
            },
            {
                let ($x, $y) = (a.0[1], b.0[1]);
                $e
            },
            {
                let ($x, $y) = (a.0[2], b.0[2]);
                $e
            },
            {
                let ($x, $y) = (a.0[3], b.0[3]);
                $e
            },
        ])
    }};
}

impl Lanes {
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        Lanes([v; LANES])
    }
    /// `f(b)` for each neighbour index of the group.
    #[inline(always)]
    pub fn load(bs: &[usize; LANES], f: impl Fn(usize) -> f64) -> Self {
        Lanes([f(bs[0]), f(bs[1]), f(bs[2]), f(bs[3])])
    }
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        lanewise!(self, |x| x.sqrt())
    }
    #[inline(always)]
    pub fn abs(self) -> Self {
        lanewise!(self, |x| x.abs())
    }
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| x.min(y))
    }
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| x.max(y))
    }
    #[inline(always)]
    pub fn powi(self, k: i32) -> Self {
        lanewise!(self, |x| x.powi(k))
    }
    #[inline(always)]
    pub fn lt(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] < o.0[l]))
    }
    #[inline(always)]
    pub fn le(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] <= o.0[l]))
    }
    #[inline(always)]
    pub fn gt(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] > o.0[l]))
    }
    #[inline(always)]
    pub fn ge(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] >= o.0[l]))
    }
    /// `a` where the mask holds, else `b`.
    #[inline(always)]
    pub fn select(m: Mask, a: Self, b: Self) -> Self {
        Lanes(std::array::from_fn(|l| if m.0[l] { a.0[l] } else { b.0[l] }))
    }
    /// The lanes' sum, in a fixed order: (l0 + l1) + (l2 + l3).
    #[inline(always)]
    pub fn sum(self) -> f64 {
        (self.0[0] + self.0[1]) + (self.0[2] + self.0[3])
    }
    /// The largest lane (f64::max semantics).
    #[inline(always)]
    pub fn max_lane(self) -> f64 {
        self.0[0].max(self.0[1]).max(self.0[2].max(self.0[3]))
    }
}

impl Mask {
    #[inline(always)]
    pub fn splat(v: bool) -> Self {
        Mask([v; LANES])
    }
    /// The first `k` lanes hold.
    #[inline(always)]
    pub fn first(k: usize) -> Self {
        Mask(std::array::from_fn(|l| l < k))
    }
    #[inline(always)]
    pub fn and(self, o: Self) -> Self {
        Mask(std::array::from_fn(|l| self.0[l] & o.0[l]))
    }
    #[inline(always)]
    pub fn or(self, o: Self) -> Self {
        Mask(std::array::from_fn(|l| self.0[l] | o.0[l]))
    }
    #[inline(always)]
    #[allow(clippy::should_implement_trait)]
    pub fn not(self) -> Self {
        Mask(std::array::from_fn(|l| !self.0[l]))
    }
    #[inline(always)]
    pub fn any(self) -> bool {
        (self.0[0] | self.0[1]) | (self.0[2] | self.0[3])
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: Lanes) -> Lanes {
                lanewise!(self, o, |x, y| x $op y)
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);
binop!(Mul, mul, *);
binop!(Div, div, /);

impl Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        lanewise!(self, |x| -x)
    }
}

impl AddAssign for Lanes {
    #[inline(always)]
    fn add_assign(&mut self, o: Lanes) {
        *self = *self + o;
    }
}

impl SubAssign for Lanes {
    #[inline(always)]
    fn sub_assign(&mut self, o: Lanes) {
        *self = *self - o;
    }
}

/// The instruction set a lane-form loop runs in. Both run the same IEEE operations in the same
/// order (no fused multiply-add: Rust never contracts `a * b + c`), so they give the same
/// bits (one caveat: IEEE leaves max(+0, -0) and min(+0, -0) free to return either zero, and
/// `f64::max` compiles to the same operand order in both sets, which the twins test checks).
/// AVX2 holds a whole lane group in one register where the x86-64 baseline (SSE2) needs two.
/// The solver takes the widest the CPU has (`LaneIsa::best`), checked at run time, so one
/// binary runs on any x86-64.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum LaneIsa {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// 256-bit AVX2 (x86-64 only).
    Avx2,
}

/// The widest `LaneIsa` (as u8) that `LaneIsa::best` may pick.
static WIDEST_ALLOWED: AtomicU8 = AtomicU8::new(u8::MAX);

impl LaneIsa {
    /// Every instruction set, narrowest first.
    pub const ALL: [LaneIsa; 2] = [LaneIsa::Baseline, LaneIsa::Avx2];

    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        match self {
            LaneIsa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            LaneIsa::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            LaneIsa::Avx2 => false,
        }
    }

    /// The widest instruction set this CPU has, up to the limit `limit_to` set.
    pub fn best() -> Self {
        let cap = WIDEST_ALLOWED.load(Ordering::Relaxed);
        LaneIsa::ALL
            .into_iter()
            .rev()
            .find(|i| *i as u8 <= cap && i.available())
            .unwrap_or(LaneIsa::Baseline)
    }

    /// From now on, let `best` pick nothing wider than `isa` (benchmarks compare the
    /// instruction sets in one process this way; the bits are the same in each).
    pub fn limit_to(isa: LaneIsa) -> Result<(), String> {
        if !isa.available() {
            return Err(format!("this CPU cannot run {}", isa.name()));
        }
        WIDEST_ALLOWED.store(isa as u8, Ordering::Relaxed);
        Ok(())
    }

    /// The instruction set named `s` (`baseline` or `avx2`), or an error listing them.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            _ if s.eq_ignore_ascii_case("baseline") || s.eq_ignore_ascii_case("sse2") => Ok(LaneIsa::Baseline),
            _ if s.eq_ignore_ascii_case("avx2") => Ok(LaneIsa::Avx2),
            _ => Err(format!(
                "unknown instruction set `{s}`: use `baseline` (also `sse2`) or `avx2`"
            )),
        }
    }

    /// f64 values per vector register (the width of one add or multiply).
    pub fn f64_width(self) -> usize {
        match self {
            #[cfg(target_arch = "x86_64")]
            LaneIsa::Baseline => 2,
            #[cfg(not(target_arch = "x86_64"))]
            LaneIsa::Baseline => 1,
            LaneIsa::Avx2 => 4,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            #[cfg(target_arch = "x86_64")]
            LaneIsa::Baseline => "baseline (SSE2)",
            #[cfg(not(target_arch = "x86_64"))]
            LaneIsa::Baseline => "baseline",
            LaneIsa::Avx2 => "AVX2",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_compute_what_scalars_compute_lane_by_lane() {
        let a = Lanes([1.5, -2.0, 0.0, 3.25]);
        let b = Lanes([0.5, 4.0, -1.0, f64::NAN]);
        let s = (a * b + a) / (b - Lanes::splat(7.0));
        for l in 0..LANES {
            let want = (a.0[l] * b.0[l] + a.0[l]) / (b.0[l] - 7.0);
            assert!(s.0[l].to_bits() == want.to_bits() || (s.0[l].is_nan() && want.is_nan()));
        }
        assert_eq!(a.max(b).0[3], 3.25, "max follows f64::max: NaN loses");
        let m = a.lt(b);
        assert_eq!(m, Mask([false, true, false, false]));
        assert_eq!(Lanes::select(m, a, b).0[..3], [0.5, -2.0, -1.0]);
        assert_eq!(Mask::first(2), Mask([true, true, false, false]));
        assert_eq!(Lanes([1.0, 2.0, 3.0, 4.0]).sum(), 10.0);
        assert_eq!(Lanes([1.0, 5.0, 3.0, 4.0]).max_lane(), 5.0);
    }
}
