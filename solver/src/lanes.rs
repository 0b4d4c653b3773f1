//! Four neighbours at a time: the value types of the generated pair loops' lane form.
//!
//! A generated loop evaluates its pair terms for `LANES` neighbours at once, generic over a
//! lane set (`LaneVec`, with its `LaneMask`: one f64 and one condition per neighbour). Two
//! sets: the portable `Lanes`/`Mask`, element-wise loops that the compiler vectorises (SSE2,
//! the baseline x86-64 target), and on x86-64 `Avx2Lanes`/`Avx2Mask`, one AVX2 register per
//! group, written with the intrinsics (`lanes/avx2.rs`: the compiler had vectorised the
//! portable set only in part inside the AVX2 copies). `LaneIsa` says which runs. Every
//! operation is element-wise IEEE arithmetic, none fused or reassociated, so a lane computes
//! exactly the bits the scalar form computes for the same pair; only the order of the final
//! sum over neighbours differs (four partial sums, added pairwise at the end). The DSL
//! generates this form for pair bodies of at least `sphdsl::LANE_FORM_MIN_FLOPS`
//! (`select_lanes`: the force and density loops); the solver runs it for M4 in 2D and 3D and
//! the scalar form elsewhere (`variants.rs`).
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod sse2;
#[cfg(target_arch = "x86_64")]
pub use avx2::{Avx2Lanes, Avx2Mask};
#[cfg(target_arch = "x86_64")]
pub use sse2::{Sse2Lanes, Sse2Mask};

/// The lane set of the baseline build: SSE2 registers on x86-64, the portable set elsewhere.
#[cfg(target_arch = "x86_64")]
pub type BaselineLanes = Sse2Lanes;
#[cfg(not(target_arch = "x86_64"))]
pub type BaselineLanes = Lanes;

/// A value of the baseline lane set, to make the others from.
#[inline(always)]
pub fn baseline_lanes() -> BaselineLanes {
    BaselineLanes::default()
}
use std::sync::atomic::{AtomicU8, Ordering};

/// Neighbours per lane group.
pub const LANES: usize = 4;

/// The larger of `a` and `b`, with one answer where IEEE allows two: `b` where `a` is NaN,
/// and `a` on equal values, so fmax(-0, +0) = -0 and fmax(+0, -0) = +0 (`f64::max` leaves
/// both to the compiler, which may choose per call site). Every form of a generated loop
/// (scalar and each lane set) computes the DSL's max and min this way, so they make the
/// same choice for the same operands (their sums over neighbours still differ in order).
/// It is what x86-64's `maxsd(b, a)` computes, with `b` where `a` is NaN.
#[inline(always)]
pub fn fmax(a: f64, b: f64) -> f64 {
    std::hint::select_unpredictable(a.is_nan() | (b > a), b, a)
}

/// The smaller of `a` and `b`, as `fmax` chooses: `b` where `a` is NaN, `a` on equal values.
#[inline(always)]
pub fn fmin(a: f64, b: f64) -> f64 {
    std::hint::select_unpredictable(a.is_nan() | (b < a), b, a)
}

/// The arithmetic a kernel's polynomial is written in, so that one definition serves the
/// scalar form (`f64`) and every lane set: a constant like `self`, a comparison and a
/// select without a branch (a branch on q < 1 mispredicted 0.21 times per pair in the 3D
/// scalar force loop, callgrind --branch-sim). The names differ from `LaneVec`'s (`splat`,
/// `lt`, `select`) so that a lane set's methods stay unambiguous where both are in scope.
pub trait Real: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    type Cond: Copy;
    /// `v` in the form of `self` (every lane for a lane set).
    fn of(self, v: f64) -> Self;
    /// `self < o`.
    fn below(self, o: Self) -> Self::Cond;
    /// `a` where `c` holds, else `b`: for f64 with `select_unpredictable`, a hint that
    /// LLVM follows for a select on its own (the M4 kernel's: no branch left at q < 1).
    fn pick(c: Self::Cond, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    type Cond = bool;
    #[inline(always)]
    fn of(self, v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn below(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn pick(c: bool, a: f64, b: f64) -> f64 {
        std::hint::select_unpredictable(c, a, b)
    }
}

impl<V: LaneVec> Real for V {
    type Cond = V::Mask;
    #[inline(always)]
    fn of(self, v: f64) -> V {
        self.splat(v)
    }
    #[inline(always)]
    fn below(self, o: V) -> V::Mask {
        self.lt(o)
    }
    #[inline(always)]
    fn pick(c: V::Mask, a: V, b: V) -> V {
        V::select(c, a, b)
    }
}

/// One f64 per neighbour of a lane group.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// The operations of the lane form, one implementation per instruction set (`Lanes`, the
/// portable one; `Avx2Lanes` on x86-64). Each is the scalar form's IEEE operation lane by
/// lane, never fused or reassociated, so every implementation gives the scalar form's bits.
/// New values are made from one at hand (`like.splat(x)`): the first comes from the set's own
/// constructor, which for a set the CPU may lack is unsafe, so safe code cannot reach an
/// instruction the CPU does not have.
pub trait LaneVec:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    type Mask: LaneMask;
    /// `v` in every lane.
    fn splat(self, v: f64) -> Self;
    /// `f(b)` for each neighbour index of the group.
    fn load(self, bs: &[usize; LANES], f: impl Fn(usize) -> f64) -> Self;
    fn from_array(self, a: [f64; LANES]) -> Self;
    fn to_array(self) -> [f64; LANES];
    /// The first `k` lanes hold.
    fn first(self, k: usize) -> Self::Mask;
    /// `v` in every lane of a mask.
    fn mask_splat(self, v: bool) -> Self::Mask;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `fmin` lane by lane.
    fn min(self, o: Self) -> Self;
    /// `fmax` lane by lane: a NaN loses, and on equal values `self` is kept.
    fn max(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    /// `a` where the mask holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// `f64::powi` lane by lane (large powers only: the DSL writes small ones as products).
    #[inline(always)]
    fn powi(self, k: i32) -> Self {
        self.from_array(self.to_array().map(|x| x.powi(k)))
    }
    /// The lanes' sum, in a fixed order: (l0 + l1) + (l2 + l3).
    #[inline(always)]
    fn sum(self) -> f64 {
        let a = self.to_array();
        (a[0] + a[1]) + (a[2] + a[3])
    }
    /// The largest lane (`fmax`, in a fixed order).
    #[inline(always)]
    fn max_lane(self) -> f64 {
        let a = self.to_array();
        fmax(fmax(a[0], a[1]), fmax(a[2], a[3]))
    }
}

/// One condition per neighbour of a lane group, in some instruction set.
pub trait LaneMask: Copy {
    fn and(self, o: Self) -> Self;
    fn or(self, o: Self) -> Self;
    fn not(self) -> Self;
    /// Does any lane hold?
    fn any(self) -> bool;
}

impl LaneVec for Lanes {
    type Mask = Mask;
    #[inline(always)]
    fn splat(self, v: f64) -> Self {
        Lanes([v; LANES])
    }
    #[inline(always)]
    fn load(self, bs: &[usize; LANES], f: impl Fn(usize) -> f64) -> Self {
        Lanes([f(bs[0]), f(bs[1]), f(bs[2]), f(bs[3])])
    }
    #[inline(always)]
    fn from_array(self, a: [f64; LANES]) -> Self {
        Lanes(a)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; LANES] {
        self.0
    }
    #[inline(always)]
    fn first(self, k: usize) -> Mask {
        Mask(std::array::from_fn(|l| l < k))
    }
    #[inline(always)]
    fn mask_splat(self, v: bool) -> Mask {
        Mask([v; LANES])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        lanewise!(self, |x| x.sqrt())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        lanewise!(self, |x| x.abs())
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| fmin(x, y))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| fmax(x, y))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] < o.0[l]))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] <= o.0[l]))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] > o.0[l]))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] >= o.0[l]))
    }
    #[inline(always)]
    fn select(m: Mask, a: Self, b: Self) -> Self {
        Lanes(std::array::from_fn(|l| if m.0[l] { a.0[l] } else { b.0[l] }))
    }
}

impl LaneMask for Mask {
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        Mask(std::array::from_fn(|l| self.0[l] & o.0[l]))
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        Mask(std::array::from_fn(|l| self.0[l] | o.0[l]))
    }
    #[inline(always)]
    fn not(self) -> Self {
        Mask(std::array::from_fn(|l| !self.0[l]))
    }
    #[inline(always)]
    fn any(self) -> bool {
        (self.0[0] | self.0[1]) | (self.0[2] | self.0[3])
    }
}

/// The arithmetic operators of a lane set, from its lane-wise `$add` ... `$neg` forms.
macro_rules! lane_arith {
    ($t:ty, |$a:ident, $b:ident| $add:expr, $sub:expr, $mul:expr, $div:expr, |$x:ident| $neg:expr) => {
        impl std::ops::Add for $t {
            type Output = $t;
            #[inline(always)]
            fn add(self, $b: $t) -> $t {
                let $a = self;
                $add
            }
        }
        impl std::ops::Sub for $t {
            type Output = $t;
            #[inline(always)]
            fn sub(self, $b: $t) -> $t {
                let $a = self;
                $sub
            }
        }
        impl std::ops::Mul for $t {
            type Output = $t;
            #[inline(always)]
            fn mul(self, $b: $t) -> $t {
                let $a = self;
                $mul
            }
        }
        impl std::ops::Div for $t {
            type Output = $t;
            #[inline(always)]
            fn div(self, $b: $t) -> $t {
                let $a = self;
                $div
            }
        }
        impl std::ops::Neg for $t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                let $x = self;
                $neg
            }
        }
        impl std::ops::AddAssign for $t {
            #[inline(always)]
            fn add_assign(&mut self, o: $t) {
                *self = *self + o;
            }
        }
        impl std::ops::SubAssign for $t {
            #[inline(always)]
            fn sub_assign(&mut self, o: $t) {
                *self = *self - o;
            }
        }
    };
}
pub(crate) use lane_arith;

lane_arith!(
    Lanes,
    |a, b| lanewise!(a, b, |x, y| x + y),
    lanewise!(a, b, |x, y| x - y),
    lanewise!(a, b, |x, y| x * y),
    lanewise!(a, b, |x, y| x / y),
    |a| lanewise!(a, |x| -x)
);

/// The instruction set a lane-form loop runs in. Both run the same IEEE operations in the same
/// order (no fused multiply-add: Rust never contracts `a * b + c`), so they give the same
/// bits (max and min included: every set computes `fmax` and `fmin`, which fix the answers
/// IEEE leaves open, and the tests below check both zeros and NaN against them).
/// AVX2 holds a whole lane group in one register (`Avx2Lanes`) where the x86-64 baseline
/// (SSE2) needs two. The solver takes the widest the CPU has (`LaneIsa::best`), checked at run time, so one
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
        let s = (a * b + a) / (b - a.splat(7.0));
        for l in 0..LANES {
            let want = (a.0[l] * b.0[l] + a.0[l]) / (b.0[l] - 7.0);
            assert!(s.0[l].to_bits() == want.to_bits() || (s.0[l].is_nan() && want.is_nan()));
        }
        assert_eq!(a.max(b).0[3], 3.25, "max follows fmax: NaN loses");
        let m = a.lt(b);
        assert_eq!(m, Mask([false, true, false, false]));
        assert_eq!(Lanes::select(m, a, b).0[..3], [0.5, -2.0, -1.0]);
        assert_eq!(a.first(2), Mask([true, true, false, false]));
        assert_eq!(Lanes([1.0, 2.0, 3.0, 4.0]).sum(), 10.0);
        assert_eq!(Lanes([1.0, 5.0, 3.0, 4.0]).max_lane(), 5.0);
    }

    /// The answers IEEE leaves open, fixed: on equal values the first operand, and the
    /// other operand where one is NaN.
    #[test]
    fn fmax_and_fmin_choose_one_answer() {
        let (p, m, nan) = (0.0f64, -0.0f64, f64::NAN);
        for (f, name) in [(fmax as fn(f64, f64) -> f64, "fmax"), (fmin, "fmin")] {
            assert_eq!(f(m, p).to_bits(), m.to_bits(), "{name}(-0, +0)");
            assert_eq!(f(p, m).to_bits(), p.to_bits(), "{name}(+0, -0)");
            assert_eq!(f(nan, 2.0), 2.0, "{name}(NaN, 2)");
            assert_eq!(f(2.0, nan), 2.0, "{name}(2, NaN)");
            assert!(f(nan, nan).is_nan(), "{name}(NaN, NaN)");
        }
        assert_eq!((fmax(1.0, 3.0), fmax(3.0, 1.0)), (3.0, 3.0));
        assert_eq!((fmin(1.0, 3.0), fmin(3.0, 1.0)), (1.0, 1.0));
        assert_eq!(fmax(-1.0, f64::NEG_INFINITY), -1.0);
        assert_eq!(fmin(-1.0, f64::NEG_INFINITY), f64::NEG_INFINITY);
    }

    /// Every operation of a lane set against the scalar operation, bit for bit, on values
    /// that include NaN, infinities, both zeros and subnormals.
    fn same_as_scalar<V: LaneVec>(lz: V) {
        let vals = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            3.0e-310,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            7.0,
            1.0e300,
        ];
        let bits = |x: f64| if x.is_nan() { u64::MAX } else { x.to_bits() };
        let same = |what: &str, got: [f64; LANES], want: [f64; LANES]| {
            assert_eq!(got.map(bits), want.map(bits), "{what}");
        };
        for w in vals.windows(LANES) {
            for k in 0..vals.len() {
                let xa: [f64; LANES] = w.try_into().unwrap();
                let ya: [f64; LANES] = std::array::from_fn(|l| vals[(k + l) % vals.len()]);
                let (x, y) = (lz.from_array(xa), lz.from_array(ya));
                let map2 = |f: fn(f64, f64) -> f64| std::array::from_fn(|l| f(xa[l], ya[l]));
                same("add", (x + y).to_array(), map2(|a, b| a + b));
                same("sub", (x - y).to_array(), map2(|a, b| a - b));
                same("mul", (x * y).to_array(), map2(|a, b| a * b));
                same("div", (x / y).to_array(), map2(|a, b| a / b));
                // (the portable set's min and max are fmin and fmax lane by lane, so for it
                // these two checks hold by construction; the register sets compute their own)
                same("min", x.min(y).to_array(), map2(fmin));
                same("max", x.max(y).to_array(), map2(fmax));
                same("neg", (-x).to_array(), xa.map(|a| -a));
                same("sqrt", x.sqrt().to_array(), xa.map(f64::sqrt));
                same("abs", x.abs().to_array(), xa.map(f64::abs));
                same("powi", x.powi(5).to_array(), xa.map(|a| a.powi(5)));
                let one = lz.splat(1.0);
                let pick = |m: V::Mask| V::select(m, one, -one).to_array().map(|v| v > 0.0);
                let cmp = |f: fn(&f64, &f64) -> bool| std::array::from_fn(|l| f(&xa[l], &ya[l]));
                assert_eq!(pick(x.lt(y)), cmp(f64::lt), "lt");
                assert_eq!(pick(x.le(y)), cmp(f64::le), "le");
                assert_eq!(pick(x.gt(y)), cmp(f64::gt), "gt");
                assert_eq!(pick(x.ge(y)), cmp(f64::ge), "ge");
                // le and ge differ from their conjunction (equal values) and from their
                // disjunction (NaN), so an `and` or `or` that ignores an operand fails
                let (p, q) = (x.le(y), x.ge(y));
                let (le, ge) = (cmp(f64::le), cmp(f64::ge));
                assert_eq!(pick(p.and(q)), std::array::from_fn(|l| le[l] && ge[l]), "and");
                assert_eq!(pick(p.or(q)), std::array::from_fn(|l| le[l] || ge[l]), "or");
                assert_eq!(pick(p.not()), le.map(|v| !v), "not");
                assert_eq!(p.any(), le.contains(&true), "any");
                // the sign operations flip or clear the sign bit of a NaN too
                let raw = |v: [f64; LANES]| v.map(f64::to_bits);
                assert_eq!(raw((-x).to_array()), raw(xa.map(|a| -a)), "neg, raw bits");
                assert_eq!(raw(x.abs().to_array()), raw(xa.map(f64::abs)), "abs, raw bits");
                // sum, max_lane and powi: the default methods are these expressions, so these
                // checks bite only on a set that overrides them
                let s = x.sum();
                let want = (xa[0] + xa[1]) + (xa[2] + xa[3]);
                assert_eq!(bits(s), bits(want), "sum");
                let want = fmax(fmax(xa[0], xa[1]), fmax(xa[2], xa[3]));
                assert_eq!(bits(x.max_lane()), bits(want), "max_lane");
            }
        }
        for k in 0..=LANES {
            let first = |l| l < k;
            assert_eq!(
                V::select(lz.first(k), lz.splat(1.0), lz.splat(0.0)).to_array(),
                std::array::from_fn(|l| if first(l) { 1.0 } else { 0.0 }),
                "first({k})"
            );
        }
        for v in [false, true] {
            let got = V::select(lz.mask_splat(v), lz.splat(1.0), lz.splat(0.0)).to_array();
            assert_eq!(got, [if v { 1.0 } else { 0.0 }; LANES], "mask_splat({v})");
        }
        let bs = [3, 0, 2, 1];
        assert_eq!(
            lz.load(&bs, |b| b as f64 * 10.0).to_array(),
            [30.0, 0.0, 20.0, 10.0],
            "load"
        );
    }

    #[test]
    fn portable_lanes_give_the_scalar_bits() {
        same_as_scalar(Lanes::default());
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse2_lanes_give_the_scalar_bits() {
        same_as_scalar(Sse2Lanes::new());
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_lanes_give_the_scalar_bits() {
        if !LaneIsa::Avx2.available() {
            eprintln!("this CPU has no AVX2: nothing to compare");
            return;
        }
        // SAFETY: checked just above
        same_as_scalar(unsafe { Avx2Lanes::new() });
    }
}
