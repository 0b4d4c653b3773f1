//! 2D Orszag-Tang vortex to t = 0.5 (SPEC.md 6.4) at the default Courant number 0.3.
#![allow(clippy::needless_range_loop)] // component loops index several arrays by the same k
use spmhd::config::*;
use spmhd::diagnostics::compute;
use spmhd::integrate::Simulation;
use spmhd::kernels::M4;
use spmhd::setups::problems;
use spmhd_tests::{advance, sim};

/// Smallest pair separation over the neighbour list, in units of the particle's h.
fn min_separation(s: &Simulation<2>) -> f64 {
    let p = &s.p;
    let bnd = &s.domain.bnd;
    let mut m = f64::INFINITY;
    for a in 0..p.len() {
        for &b in s.ws.force_list().of(a) {
            let b = b as usize;
            let dx = bnd.wrap(0, p.x[a][0] - p.x[b][0]);
            let dy = bnd.wrap(1, p.x[a][1] - p.x[b][1]);
            m = m.min((dx * dx + dy * dy).sqrt() / p.h[a]);
        }
    }
    m
}

fn run(cleaning: Option<Cleaning>, resistivity: bool) -> (Simulation<2>, f64) {
    let mut s = problems::orszag_tang_2d(64);
    s.physics.cleaning = cleaning;
    s.physics.resistivity = resistivity.then_some(Resistivity {
        alpha_b: 1.0,
        switch: ResistivitySwitch::Constant,
        signal: ResistivitySignal::Wave,
    });
    let mut sim = sim::<M4, 2>(&s);
    let e0 = compute(&sim.p, &sim.physics, 0.0).e_tot;
    advance(&mut sim, 0.5);
    (sim, e0)
}

#[test]
fn orszag_tang_with_constrained_cleaning_keeps_div_b_below_one_percent_and_five_times_below_no_control() {
    // TP12 abstract: average h|div B|/|B| of 0.1-1% with cleaning.
    let (clean, e0) = run(
        Some(Cleaning {
            sigma: 0.2,
            ..Default::default()
        }),
        true,
    );
    let dc = compute(&clean.p, &clean.physics, clean.t);
    let (none, _) = run(None, false);
    let dn = compute(&none.p, &none.physics, none.t);
    println!(
        "mean h|divB|/|B| at t = 0.5: cleaning {:.3e}, no control {:.3e}",
        dc.div_b_mean, dn.div_b_mean
    );
    // stays finite and ordered
    assert!(clean
        .p
        .rho
        .iter()
        .chain(clean.p.u.iter())
        .all(|v| v.is_finite() && *v > 0.0));
    let sep = min_separation(&clean);
    assert!(sep > 0.2, "particles paired: minimum separation {sep:.3} h");
    assert!(
        (dc.e_tot - e0).abs() / e0 < 0.01,
        "energy drifted by {:e}",
        (dc.e_tot - e0) / e0
    );
    assert!(
        dc.div_b_mean < 0.01,
        "mean h|div B|/|B| = {:.3e} with cleaning",
        dc.div_b_mean
    );
    assert!(
        dn.div_b_mean > 5.0 * dc.div_b_mean,
        "no control {:.3e} vs cleaning {:.3e}",
        dn.div_b_mean,
        dc.div_b_mean
    );
}

#[test]
fn runs_give_the_same_bits_with_one_and_two_threads() {
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let s = problems::orszag_tang_2d(32);
            let mut sim = sim::<M4, 2>(&s);
            for _ in 0..30 {
                let dt = sim.timestep();
                sim.step(dt).unwrap();
            }
            sim.into_run().p
        })
    };
    let (one, two) = (go(1), go(2));
    assert!(
        one.x == two.x
            && one.v == two.v
            && one.u == two.u
            && one.bevol == two.bevol
            && one.psi_ev == two.psi_ev
            && one.h == two.h
            && one.id == two.id,
        "the two runs differ (ids, which a re-sort along the Hilbert curve would change, equal: {})",
        one.id == two.id
    );
}

#[test]
fn euler_potentials_reproduce_the_orszag_tang_field_and_run_stably() {
    // B = grad A x z from the potential A = B0 (cos 2 pi y / 2 pi + cos 4 pi x / 4 pi): at t = 0
    // it must match the analytic field to the second-order gradient error (under 2% of B0 at
    // 64 particles across), and a run to t = 0.1 stays finite with a small divergence.
    let mut s = problems::orszag_tang_2d(64);
    s.physics.cleaning = None;
    s.physics.euler_potentials = true;
    let b0 = 1.0 / (4.0 * std::f64::consts::PI).sqrt();
    let mut sim = sim::<M4, 2>(&s);
    let mut worst: f64 = 0.0;
    for a in 0..sim.p.len() {
        let [x, y, _] = sim.p.x[a];
        let exact = [
            -b0 * (2.0 * std::f64::consts::PI * y).sin(),
            b0 * (4.0 * std::f64::consts::PI * x).sin(),
        ];
        for k in 0..2 {
            worst = worst.max((sim.p.b[a][k] - exact[k]).abs() / b0);
        }
    }
    assert!(
        worst < 0.02,
        "Euler-potential field differs from the analytic one by {worst:.3e} B0"
    );
    advance(&mut sim, 0.1);
    let d = compute(&sim.p, &sim.physics, sim.t);
    assert!(sim.p.b.iter().all(|b| b.iter().all(|c| c.is_finite())));
    assert!(
        d.div_b_mean < 1e-2,
        "mean h|div B|/|B| = {:.3e} with Euler potentials",
        d.div_b_mean
    );
}
