//! Conservation and cleaning-energy tests (SPEC.md 3.5, issue 3 item 7).
use spmhd::config::*;
use spmhd::diagnostics::compute;
use spmhd::kernels::M4;
use spmhd::setups::problems;
use spmhd_tests::sim;

/// |dE_tot| over the largest E_psi in undamped cleaning: measured 6.2e-2 (1.49e-4 of
/// 2.41e-3; the total is 40.2), asserted with a margin of 1.6
const ENERGY_OF_PSI: f64 = 0.1;

/// The Orszag-Tang vortex with particles jittered by 10% of the spacing, so that no lattice
/// symmetry cancels the momentum sums.
fn jittered_orszag_tang(nx: usize) -> spmhd::setups::Setup {
    let mut s = problems::orszag_tang_2d(nx);
    let mut r = 0x2545f4914f6cdd1du64;
    let dx = 1.0 / nx as f64;
    for x in s.particles.x.iter_mut() {
        for xk in x.iter_mut().take(2) {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            *xk += 0.1 * dx * ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
        }
    }
    s
}

#[test]
fn linear_momentum_is_conserved_to_round_off_without_the_borve_correction() {
    // Every pair force is antisymmetric: |sum m v| stays below 1e-12 of sum m |v|.
    let mut s = jittered_orszag_tang(32);
    s.physics.borve = None;
    let mut sim = sim::<M4, 2>(&s);
    for _ in 0..40 {
        let dt = sim.timestep();
        sim.step(dt).unwrap();
    }
    let d = compute(&sim.p, &sim.physics, sim.t);
    assert!(
        d.momentum < 1e-12 * d.momentum_scale,
        "|P| = {:e}, scale {:e}",
        d.momentum,
        d.momentum_scale
    );
}

#[test]
fn borve_correction_breaks_momentum_conservation_by_a_div_b_sized_amount() {
    // the control: with the correction, momentum is no longer conserved to round-off
    let s = jittered_orszag_tang(32);
    let mut sim = sim::<M4, 2>(&s);
    for _ in 0..40 {
        let dt = sim.timestep();
        sim.step(dt).unwrap();
    }
    let d = compute(&sim.p, &sim.physics, sim.t);
    assert!(d.momentum > 1e-9 * d.momentum_scale, "|P| = {:e}", d.momentum);
}

#[test]
fn undamped_cleaning_conserves_total_energy_including_psi_over_divergence_advection() {
    // sigma = 0, no dissipation: E_kin + E_th + E_mag + E_psi conserved up to the KDK
    // integrator's O(dt^2) error, measured against the energy under test: the largest
    // energy the cleaning wave carries (E_psi), not the total, which the thermal energy
    // dominates
    let mut s = problems::divergence_advection(40, true, false);
    s.physics.cleaning = Some(Cleaning {
        sigma: 0.0,
        ..Default::default()
    });
    let mut sim = sim::<M4, 2>(&s);
    let e0 = compute(&sim.p, &sim.physics, 0.0).e_tot;
    let mut worst: f64 = 0.0;
    let mut max_psi: f64 = 0.0;
    while sim.t < 1.0 {
        let dt = sim.timestep().min(1.0 - sim.t);
        sim.step(dt).unwrap();
        let d = compute(&sim.p, &sim.physics, sim.t);
        worst = worst.max((d.e_tot - e0).abs());
        max_psi = max_psi.max(d.e_psi);
    }
    println!(
        "|dE_tot| <= {worst:.3e}, max E_psi {max_psi:.3e}, E_tot {e0:.3e}: ratio {:.3e}",
        worst / max_psi
    );
    assert!(max_psi > 0.0, "the cleaning field must have been excited");
    assert!(
        worst < ENERGY_OF_PSI * max_psi,
        "energy error {worst:e} against the wave's {max_psi:e}"
    );
}

#[test]
fn damped_cleaning_never_increases_magnetic_plus_cleaning_energy() {
    // v = 0, sigma > 0, cleaning only: E_mag + E_psi decreases monotonically (SPEC.md 3.5).
    let mut s = problems::divergence_advection(40, false, false);
    s.physics.cleaning = Some(Cleaning {
        sigma: 0.5,
        ..Default::default()
    });
    let mut sim = sim::<M4, 2>(&s);
    let mut prev = {
        let d = compute(&sim.p, &sim.physics, 0.0);
        d.e_mag + d.e_psi
    };
    let e0 = prev;
    for step in 0..300 {
        let dt = sim.timestep();
        sim.cleaning_step(dt).unwrap();
        let d = compute(&sim.p, &sim.physics, sim.t);
        let e = d.e_mag + d.e_psi;
        assert!(
            e <= prev * (1.0 + 1e-12),
            "step {step}: E_mag + E_psi rose from {prev:e} to {e:e}"
        );
        prev = e;
    }
    assert!(prev < e0, "energy must have been removed");
}

#[test]
fn cleaning_alone_drives_div_b_to_round_off() {
    // TPB16: iterating only the cleaning equations takes max h|div B|/|B| below 1e-10.
    // A divergent mode B_x = 0.1 sin(2 pi x) on a uniform periodic square lattice is an exact
    // eigenvector of the discrete operators, so it decays exponentially to round-off. (On the
    // Dedner bump the near-null modes of the M4 difference operator decay algebraically: see
    // the divergence study.)
    use spmhd::derivs::Domain;
    use spmhd::setups::{lattice, particles_from, Setup};
    use std::f64::consts::PI;
    let n = 32;
    let x = lattice::cubic([0.0; 3], [1.0; 3], [n; 3], 2);
    let np = x.len();
    let mut p = particles_from(x, 1.0 / np as f64, |_| 1.0, 1.2, 2);
    for a in 0..np {
        p.u[a] = 1.5;
        p.bevol[a] = [0.1 * (2.0 * PI * p.x[a][0]).sin(), 0.0, 0.5];
    }
    let s = Setup {
        name: "mode".into(),
        dim: 2,
        particles: p,
        domain: Domain::periodic_box([0.0; 3], [1.0, 1.0, 0.0], 2),
        physics: Physics {
            mhd: true,
            cleaning: Some(Cleaning {
                sigma: 0.5,
                ..Default::default()
            }),
            ..Default::default()
        },
        numerics: Numerics {
            h_tol: 1e-10,
            ..Default::default()
        },
        t_end: 0.0,
        relax: None,
    };
    let mut sim = sim::<M4, 2>(&s);
    let start = compute(&sim.p, &sim.physics, 0.0).div_b_max;
    let mut d = start;
    for _ in 0..5000 {
        let dt = sim.timestep();
        sim.cleaning_step(dt).unwrap();
        d = compute(&sim.p, &sim.physics, sim.t).div_b_max;
        if d < 1e-10 {
            break;
        }
    }
    assert!(start > 1e-3, "the test starts with a real divergence: {start:e}");
    assert!(d < 1e-10, "max h|div B|/|B| = {d:e} after {} cleaning steps", sim.steps);
}
