//! Hard cases that must stay numerically stable at the default Courant number 0.3 (issue 5,
//! TP12's claim that the constrained scheme is stable where PM05's was not). Each checks:
//! no non-finite value and no failed step; no particle pairing (the smallest neighbour
//! separation r_ab / max(h_a, h_b) stays above 0.2, against about 1/hfact = 0.83 on the
//! initial lattice); and the total energy bounded (within the stated fraction of its start).
use spmhd::config::*;
use spmhd::setups::problems;
use spmhd::study::{trace, Trace, TraceOptions};

const MIN_SEPARATION: f64 = 0.2;

fn check_stable(tr: &Trace, energy_tolerance: f64) {
    assert!(
        tr.failure.is_none(),
        "{}: {}",
        tr.label,
        tr.failure.as_deref().unwrap_or("")
    );
    for d in &tr.diags {
        for v in [d.e_kin, d.e_th, d.e_mag, d.e_psi, d.e_tot, d.div_b_mean, d.div_b_max] {
            assert!(v.is_finite(), "{}: non-finite diagnostics at t = {}", tr.label, d.t);
        }
    }
    assert!(
        tr.min_separation > MIN_SEPARATION,
        "{}: particles paired, min r_ab/h = {:.3}",
        tr.label,
        tr.min_separation
    );
    let e0 = tr.diags[0].e_tot;
    let worst = tr.diags.iter().map(|d| ((d.e_tot - e0) / e0).abs()).fold(0.0, f64::max);
    let (a, b) = (tr.diags[0], tr.last());
    assert!(
        worst < energy_tolerance,
        "{}: total energy moved by {worst:.3e} (allowed {energy_tolerance}); kinetic {:.4e} -> {:.4e}, thermal {:.4e} -> {:.4e}, magnetic {:.4e} -> {:.4e}, psi {:.4e} -> {:.4e}",
        tr.label, a.e_kin, b.e_kin, a.e_th, b.e_th, a.e_mag, b.e_mag, a.e_psi, b.e_psi
    );
    println!(
        "{}: {} steps, min separation {:.3} h, |dE/E| <= {worst:.2e}, final mean h|div B|/|B| {:.3e}",
        tr.label,
        tr.steps,
        tr.min_separation,
        tr.last().div_b_mean
    );
}

#[test]
fn orszag_tang_to_t_1_with_cleaning_and_no_resistivity() {
    let mut s = problems::orszag_tang_2d(64);
    s.physics.resistivity = None;
    s.physics.cleaning = Some(Cleaning {
        sigma: 0.2,
        ..Default::default()
    });
    let tr = trace::<2>("Orszag-Tang 64 to t = 1, no resistivity", s, &TraceOptions::to(1.0));
    // shocks turn kinetic into thermal energy; the total is conserved up to the cleaning's
    // damping and the Borve term
    check_stable(&tr, 0.02);
    assert!((tr.last().t - 1.0).abs() < 1e-12);
}

#[test]
fn low_beta_blast_stays_stable() {
    // plasma beta = 2 P / B^2 = 2 * 0.1 / 25 = 0.008 outside the blast
    let s = problems::mhd_blast_2d(48, 5.0);
    let beta = 2.0 * 0.1 / 25.0;
    assert!(beta <= 0.01);
    let tr = trace::<2>("MHD blast 48, beta 0.008", s, &TraceOptions::to(0.05));
    check_stable(&tr, 0.02);
}

#[test]
fn magnetised_blob_with_a_free_surface_stays_stable() {
    let s = problems::magnetised_blob_2d(64, 0.5);
    let tr = trace::<2>("magnetised blob, free surface", s, &TraceOptions::to(0.1));
    check_stable(&tr, 0.02);
    // it expands into vacuum: the kinetic energy has grown from zero
    assert!(tr.last().e_kin > 0.01 * tr.diags[0].e_tot);
}

#[test]
fn ten_thousand_steps_of_divergence_advection() {
    // with the usual dissipation (Morris-Monaghan switch): with none at all, particle noise
    // grows unchecked over this many steps
    let mut s = problems::divergence_advection(16, true, false);
    s.physics.viscosity = Some(Viscosity::morris_monaghan());
    let mut to = TraceOptions::to(f64::INFINITY);
    to.max_steps = Some(10_000);
    let tr = trace::<2>("divergence advection, 10 000 steps", s, &to);
    assert_eq!(tr.steps, 10_000);
    check_stable(&tr, 0.01);
}
