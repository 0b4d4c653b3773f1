//! Smoothing kernels of SPEC.md 1.3 (forms from Phantom's kernel generator): M4, M6,
//! Wendland C2 and C4 in 1D, 2D and 3D, with their normalisations.
use crate::lanes::Real;
use crate::rt::{Kernel, LaneVec};
use std::f64::consts::PI;

/// M4 cubic spline, R = 2.
#[derive(Clone, Copy, Debug, Default)]
pub struct M4;
/// M6 quintic spline, R = 3.
#[derive(Clone, Copy, Debug, Default)]
pub struct M6;
/// Wendland C2, R = 2 (a different polynomial in 1D).
#[derive(Clone, Copy, Debug, Default)]
pub struct WendlandC2;
/// Wendland C4, R = 2 (a different polynomial in 1D).
#[derive(Clone, Copy, Debug, Default)]
pub struct WendlandC4;

impl Kernel for M4 {
    const NAME: &'static str = "M4";
    const KIND: Option<KernelKind> = Some(KernelKind::M4);
    const RADIUS: f64 = 2.0;
    const DEFAULT_HFACT: f64 = 1.2;
    #[inline(always)]
    fn norm(dim: usize) -> f64 {
        match dim {
            1 => 2.0 / 3.0,
            2 => 10.0 / (7.0 * PI),
            _ => 1.0 / PI,
        }
    }
    #[inline(always)]
    fn w_dw(q: f64, _dim: usize) -> (f64, f64) {
        m4_w_dw(q)
    }
    #[inline(always)]
    fn w_dw_lanes<V: LaneVec>(q: V, _dim: usize) -> (V, V) {
        m4_w_dw(q)
    }
}

/// M4's w and dw/dq, one definition for the scalar and lane forms: both pieces for every q,
/// then a select, without a branch. (1/4)(2-q)^3 - (1-q)^3 for q < 1, (1/4)(2-q)^3 for
/// q < 2, else 0.
#[inline(always)]
fn m4_w_dw<T: Real>(q: T) -> (T, T) {
    let (one, two) = (q.of(1.0), q.of(2.0));
    let t = two - q;
    let s = one - q;
    let w_out = q.of(0.25) * t * t * t;
    let dw_out = q.of(-0.75) * t * t;
    let w_in = w_out - s * s * s;
    let dw_in = dw_out + q.of(3.0) * s * s;
    let (inner, inside) = (q.below(one), q.below(two));
    let zero = q.of(0.0);
    (
        T::pick(inner, w_in, T::pick(inside, w_out, zero)),
        T::pick(inner, dw_in, T::pick(inside, dw_out, zero)),
    )
}

impl Kernel for M6 {
    const NAME: &'static str = "M6";
    const KIND: Option<KernelKind> = Some(KernelKind::M6);
    const RADIUS: f64 = 3.0;
    const DEFAULT_HFACT: f64 = 1.0;
    #[inline(always)]
    fn norm(dim: usize) -> f64 {
        match dim {
            1 => 1.0 / 120.0,
            2 => 7.0 / (478.0 * PI),
            _ => 1.0 / (120.0 * PI),
        }
    }
    #[inline(always)]
    fn w_dw(q: f64, _dim: usize) -> (f64, f64) {
        if q >= 3.0 {
            return (0.0, 0.0);
        }
        let t3 = 3.0 - q;
        let t3_4 = t3 * t3 * t3 * t3;
        let mut w = t3_4 * t3;
        let mut dw = -5.0 * t3_4;
        if q < 2.0 {
            let t2 = 2.0 - q;
            let t2_4 = t2 * t2 * t2 * t2;
            w -= 6.0 * t2_4 * t2;
            dw += 30.0 * t2_4;
            if q < 1.0 {
                let t1 = 1.0 - q;
                let t1_4 = t1 * t1 * t1 * t1;
                w += 15.0 * t1_4 * t1;
                dw -= 75.0 * t1_4;
            }
        }
        (w, dw)
    }
}

impl Kernel for WendlandC2 {
    const NAME: &'static str = "WendlandC2";
    const KIND: Option<KernelKind> = Some(KernelKind::WendlandC2);
    const RADIUS: f64 = 2.0;
    const DEFAULT_HFACT: f64 = 1.3;
    #[inline(always)]
    fn norm(dim: usize) -> f64 {
        match dim {
            1 => 5.0 / 8.0,
            2 => 7.0 / (4.0 * PI),
            _ => 21.0 / (16.0 * PI),
        }
    }
    #[inline(always)]
    fn w_dw(q: f64, dim: usize) -> (f64, f64) {
        if q >= 2.0 {
            return (0.0, 0.0);
        }
        let t = 1.0 - 0.5 * q;
        if dim == 1 {
            // (1 - q/2)^3 (1 + 3q/2)
            let t2 = t * t;
            (t2 * t * (1.0 + 1.5 * q), -3.0 * q * t2)
        } else {
            // (1 - q/2)^4 (1 + 2q)
            let t3 = t * t * t;
            (t3 * t * (1.0 + 2.0 * q), -5.0 * q * t3)
        }
    }
}

impl Kernel for WendlandC4 {
    const NAME: &'static str = "WendlandC4";
    const KIND: Option<KernelKind> = Some(KernelKind::WendlandC4);
    const RADIUS: f64 = 2.0;
    const DEFAULT_HFACT: f64 = 1.5;
    #[inline(always)]
    fn norm(dim: usize) -> f64 {
        match dim {
            1 => 3.0 / 4.0,
            2 => 9.0 / (4.0 * PI),
            _ => 495.0 / (256.0 * PI),
        }
    }
    #[inline(always)]
    fn w_dw(q: f64, dim: usize) -> (f64, f64) {
        if q >= 2.0 {
            return (0.0, 0.0);
        }
        let t = 1.0 - 0.5 * q;
        if dim == 1 {
            // (1 - q/2)^5 (1 + 5q/2 + 2q^2)
            let t4 = t * t * t * t;
            (t4 * t * (1.0 + 2.5 * q + 2.0 * q * q), -3.5 * q * t4 * (1.0 + 2.0 * q))
        } else {
            // (1 - q/2)^6 (1 + 3q + 35q^2/12)
            let t5 = t * t * t * t * t;
            (
                t5 * t * (1.0 + 3.0 * q + 35.0 / 12.0 * q * q),
                -(14.0 / 3.0) * q * t5 * (1.0 + 2.5 * q),
            )
        }
    }
}

/// The kernels a scene can name, dispatched once per call site (not per pair).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum KernelKind {
    M4,
    M6,
    WendlandC2,
    WendlandC4,
}

impl KernelKind {
    pub const ALL: [KernelKind; 4] = [
        KernelKind::M4,
        KernelKind::M6,
        KernelKind::WendlandC2,
        KernelKind::WendlandC4,
    ];
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::M4 => M4::NAME,
            KernelKind::M6 => M6::NAME,
            KernelKind::WendlandC2 => WendlandC2::NAME,
            KernelKind::WendlandC4 => WendlandC4::NAME,
        }
    }
    pub fn radius(self) -> f64 {
        match self {
            KernelKind::M4 => M4::RADIUS,
            KernelKind::M6 => M6::RADIUS,
            KernelKind::WendlandC2 => WendlandC2::RADIUS,
            KernelKind::WendlandC4 => WendlandC4::RADIUS,
        }
    }
    pub fn default_hfact(self) -> f64 {
        match self {
            KernelKind::M4 => M4::DEFAULT_HFACT,
            KernelKind::M6 => M6::DEFAULT_HFACT,
            KernelKind::WendlandC2 => WendlandC2::DEFAULT_HFACT,
            KernelKind::WendlandC4 => WendlandC4::DEFAULT_HFACT,
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name().eq_ignore_ascii_case(s))
    }
}

/// Call `$body` with `$K` bound to the kernel type of a `KernelKind` (monomorphises per kernel).
#[macro_export]
macro_rules! with_kernel {
    ($kind:expr, $K:ident => $body:expr) => {
        match $kind {
            $crate::kernels::KernelKind::M4 => {
                type $K = $crate::kernels::M4;
                $body
            }
            $crate::kernels::KernelKind::M6 => {
                type $K = $crate::kernels::M6;
                $body
            }
            $crate::kernels::KernelKind::WendlandC2 => {
                type $K = $crate::kernels::WendlandC2;
                $body
            }
            $crate::kernels::KernelKind::WendlandC4 => {
                type $K = $crate::kernels::WendlandC4;
                $body
            }
        }
    };
}

#[cfg(test)]
mod tests;
