//! The circularly polarised Alfven wave (Toth 2000) in 2D: a travelling wave with a known
//! answer at every time; the L1 error of B_perp after one period converges at order >= 1.5
//! (second order expected without dissipation, SPEC.md 6.6).
use spmhd::kernels::M6;
use spmhd::rt::Kernel;
use spmhd::setups::problems;
use spmhd_tests::{advance, sim};

/// L1 error of the B component perpendicular to the wave vector at t = 1.
fn alfven_l1<K: Kernel>(nx: usize) -> f64 {
    let mut s = problems::alfven_wave_2d(nx);
    let hf = K::DEFAULT_HFACT;
    s.particles.h.iter_mut().for_each(|h| *h *= hf / s.numerics.hfact);
    s.numerics.hfact = hf;
    let mut sim = sim::<K, 2>(&s);
    advance(&mut sim, 1.0);
    spmhd::analysis::alfven::alfven_l1(&sim.p, 2, 1.0)
}

#[test]
fn alfven_wave_converges_at_second_order_with_m6() {
    let (e16, e32) = (alfven_l1::<M6>(16), alfven_l1::<M6>(32));
    let order = spmhd::analysis::order(e16, e32, 2.0, 1.0);
    println!("M6: L1(B_perp) = {e16:.3e} (16), {e32:.3e} (32): order {order:.2}");
    // the wave must survive the period: error well below its amplitude 0.1
    assert!(
        e32 < 0.1 * 0.1,
        "error at 32 particles across is 10% of the amplitude or more: {e32:e}"
    );
    assert!(order >= 1.5, "order {order:.2} < 1.5");
}
