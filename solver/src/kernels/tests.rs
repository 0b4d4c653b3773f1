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
