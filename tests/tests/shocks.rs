//! Brio & Wu shock tube in 1D against the independent reference solution
//! (../shared/reference/briowu/, a converged 16,000-cell HLL solution), with NDSPMHD's L1
//! errors at the same particle numbers as the bar to match or beat.
use spmhd::analysis::reference::Reference1D;
use spmhd::kernels::M4;
use spmhd::setups::problems;
use spmhd_tests::{advance, sim};

fn reference() -> Reference1D {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/briowu_t0.1_grid16000.csv"); // a copy of shared/reference/briowu/ kept in the repository
    Reference1D::read(&path).expect("the Brio-Wu reference solution in tests/data")
}

#[test]
fn brio_wu_l1_errors_fall_with_resolution_and_match_or_beat_ndspmhd() {
    let r = reference();
    // NDSPMHD (1D, default dissipation) against the same file, from the reference README
    let ndspmhd: [(usize, f64, f64); 3] = [(281, 1.16e-2, 2.1e-2), (562, 7.4e-3, 1.3e-2), (1125, 5.1e-3, 8.1e-3)];
    let mut last = (f64::INFINITY, f64::INFINITY);
    for (n, nd_rho, nd_by) in ndspmhd {
        let s = problems::brio_wu(n);
        let mut sim = sim::<M4, 1>(&s);
        advance(&mut sim, 0.1);
        let e = r.l1(&sim.p, -0.5, 0.5);
        println!(
            "N = {n}: L1(rho) = {:.3e} (NDSPMHD {nd_rho:.2e}), L1(B_y) = {:.3e} (NDSPMHD {nd_by:.2e})",
            e.rho, e.by
        );
        assert!(e.n >= n - 2 && e.n <= n + 2, "{} particles scored, expected {n}", e.n);
        assert!(
            e.rho < last.0 && e.by < last.1,
            "errors must fall with resolution: {last:?} -> ({}, {})",
            e.rho,
            e.by
        );
        assert!(
            e.rho <= nd_rho,
            "N = {n}: L1(rho) {:.3e} worse than NDSPMHD's {nd_rho:.2e}",
            e.rho
        );
        assert!(
            e.by <= nd_by,
            "N = {n}: L1(B_y) {:.3e} worse than NDSPMHD's {nd_by:.2e}",
            e.by
        );
        last = (e.rho, e.by);
    }
}
