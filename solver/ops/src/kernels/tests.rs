use super::*;

/// d-dimensional integral of W(r, h=1) by the radial rule, composite Simpson on [0, R].
fn integral<K: Kernel>(dim: usize) -> f64 {
    let n = 200_000;
    let h = K::RADIUS / n as f64;
    let f = |q: f64| {
        let w = K::w_dw(q, dim).0;
        K::norm(dim)
            * w
            * match dim {
                1 => 2.0,
                2 => 2.0 * PI * q,
                _ => 4.0 * PI * q * q,
            }
    };
    let mut s = f(0.0) + f(K::RADIUS);
    for i in 1..n {
        s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

#[test]
fn every_kernel_is_normalised_to_1e_10_in_1d_2d_3d() {
    // SPEC.md 1.3 unit test: the d-dimensional integral of W equals 1 to 1e-10.
    for d in 1..=3 {
        for (name, v) in [
            ("M4", integral::<M4>(d)),
            ("M6", integral::<M6>(d)),
            ("C2", integral::<WendlandC2>(d)),
            ("C4", integral::<WendlandC4>(d)),
        ] {
            assert!((v - 1.0).abs() < 1e-10, "{name} in {d}D integrates to {v}");
        }
    }
}

#[test]
fn derivatives_match_finite_differences() {
    fn check<K: Kernel>() {
        for d in 1..=3 {
            for i in 1..60 {
                let q = i as f64 * K::RADIUS / 60.0 + 1e-3;
                let e = 1e-6;
                let fd = (K::w_dw(q + e, d).0 - K::w_dw(q - e, d).0) / (2.0 * e);
                let an = K::w_dw(q, d).1;
                assert!((fd - an).abs() < 1e-7, "{} {}D q={q}: {fd} vs {an}", K::NAME, d);
            }
        }
    }
    check::<M4>();
    check::<M6>();
    check::<WendlandC2>();
    check::<WendlandC4>();
}

#[test]
fn kernels_vanish_at_and_beyond_their_radius() {
    assert_eq!(M4::w_dw(2.0, 3), (0.0, 0.0));
    assert_eq!(M6::w_dw(3.0, 2), (0.0, 0.0));
    assert_eq!(WendlandC4::w_dw(2.5, 1), (0.0, 0.0));
    assert!(M6::w_dw(2.999, 3).0 > 0.0);
}

/// M4 against its textbook form (Monaghan & Lattanzio 1985): w = 1 - (3/2)q^2 + (3/4)q^3
/// for q < 1 and (1/4)(2 - q)^3 for q < 2, to 1e-14; and the lane form gives the scalar
/// form's bits in every lane of every lane set (one definition, `m4_w_dw`, serves both).
#[test]
fn m4_is_the_cubic_spline_in_scalar_and_lane_forms() {
    use crate::lanes::{LaneVec, Lanes, LANES};
    // and the edges: both zeros, a subnormal, infinity and NaN (which fails both tests: 0);
    // 112 values in all, so that every one lands in a whole lane group below
    let edges = [1.0, 2.0, 1e-300, -0.0, 5e-324, f64::INFINITY, f64::NAN];
    let qs: Vec<f64> = (0..=104).map(|i| i as f64 * 0.025).chain(edges).collect();
    assert_eq!(qs.len() % (2 * LANES), 0);
    for &q in &qs {
        let (w, dw) = if q < 1.0 {
            (1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q)
        } else if q < 2.0 {
            (0.25 * (2.0 - q).powi(3), -0.75 * (2.0 - q).powi(2))
        } else {
            (0.0, 0.0)
        };
        let got = M4::w_dw(q, 3);
        assert!(
            (got.0 - w).abs() < 1e-14 && (got.1 - dw).abs() < 1e-14,
            "q = {q}: {got:?}, want ({w}, {dw})"
        );
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take this branch: the negated comparison is true for it
        if !(q < 2.0) {
            assert_eq!(
                (got.0.to_bits(), got.1.to_bits()),
                (0, 0),
                "q = {q}: +0 outside the support"
            );
        }
    }
    fn same_bits<V: LaneVec>(lz: V, qs: &[f64]) {
        for c in qs.chunks(V::WIDTH).filter(|c| c.len() == V::WIDTH) {
            let mut a = V::Arr::default();
            a.as_mut().copy_from_slice(c);
            let (w, dw) = M4::w_dw_lanes(lz.from_array(a), 3);
            for l in 0..V::WIDTH {
                let s = M4::w_dw(c[l], 3);
                assert_eq!(
                    (w.to_array().as_ref()[l].to_bits(), dw.to_array().as_ref()[l].to_bits()),
                    (s.0.to_bits(), s.1.to_bits()),
                    "q = {}",
                    c[l]
                );
            }
        }
    }
    // (for the portable set this holds by construction; the register sets compute it)
    same_bits(Lanes::default(), &qs);
    #[cfg(target_arch = "x86_64")]
    {
        same_bits(crate::lanes::Sse2Lanes::new(), &qs);
        if crate::lanes::LaneIsa::Avx2.available() {
            // SAFETY: checked just above
            same_bits(unsafe { crate::lanes::Avx2Lanes::new() }, &qs);
        }
        if crate::lanes::LaneIsa::Avx512.available() {
            // SAFETY: checked just above
            same_bits(unsafe { crate::lanes::Avx512Lanes::new() }, &qs);
        }
    }
}
