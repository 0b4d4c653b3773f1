//! The viscosity switches (SPEC.md 4.1). Cullen & Dehnen (2010) in Phantom's form: alpha
//! rises to its maximum at a shock front, and stays low in a shear flow, where the
//! Morris-Monaghan switch keeps it at its floor of 0.1 and more, and the flow loses less
//! kinetic energy for it. (Cullen & Dehnen's limiter is there to tell shear from
//! compression; Phantom's form of it is a Balsara-type ratio of div v and curl v.)
use spmhd::config::*;
use spmhd::kernels::M4;
use spmhd::setups::problems;
use spmhd_tests::advance;

#[test]
fn cullen_dehnen_rises_to_its_maximum_at_a_sod_shock() {
    let setup = problems::sod(400);
    let mut sim = setup.start::<M4, 1>().unwrap();
    advance(&mut sim, 0.1);
    // the shock runs right from x = 0 at 1.752 (the exact Riemann solution): at x = 0.175
    let (mut peak, mut at) = (0.0, 0.0);
    for (x, &a) in sim.p.x.iter().zip(&sim.p.alpha) {
        if (0.0..0.5).contains(&x[0]) && a > peak {
            (peak, at) = (a, x[0]);
        }
    }
    println!("alpha peaks at {peak:.3} at x = {at:.3}");
    assert!(
        peak > 0.95,
        "alpha at the shock {peak}: Cullen-Dehnen's target there is alpha_max = 1"
    );
    assert!((at - 0.175).abs() < 0.03, "the peak at x = {at}, the shock at 0.175");
    // ahead of the shock, in the still gas, alpha has nothing to rise for (the tube is
    // mirrored: the second shock runs left from x = 1, at 0.825 by now)
    let ahead = sim
        .p
        .x
        .iter()
        .zip(&sim.p.alpha)
        .filter(|(x, _)| (0.3..0.7).contains(&x[0]))
        .map(|(_, &a)| a)
        .fold(0.0, f64::max);
    assert!(ahead < 0.01, "alpha {ahead} ahead of the shock");
}

/// A shear flow's run to t = 0.5 with a switch: (the largest alpha over particles and
/// steps, the mean alpha at the end, the share of the kinetic energy lost).
fn sheared(mut setup: spmhd::setups::Setup, switch: ViscositySwitch) -> (f64, f64, f64) {
    setup.physics.viscosity = Some(Viscosity {
        alpha: 1.0,
        beta: 2.0,
        switch,
    });
    let mut sim = setup.start::<M4, 2>().unwrap();
    let ekin = |p: &spmhd::particles::Particles| -> f64 {
        p.m.iter()
            .zip(&p.v)
            .map(|(m, v)| 0.5 * m * (v[0] * v[0] + v[1] * v[1]))
            .sum()
    };
    let e0 = ekin(&sim.p);
    let mut peak = 0.0f64;
    while sim.t < 0.5 {
        let dt = sim.timestep().min(0.5 - sim.t);
        sim.step(dt).unwrap();
        peak = peak.max(sim.p.alpha.iter().copied().fold(0.0, f64::max));
    }
    let mean = sim.p.alpha.iter().sum::<f64>() / sim.p.len() as f64;
    (peak, mean, 1.0 - ekin(&sim.p) / e0)
}

const CD: ViscositySwitch = ViscositySwitch::CullenDehnen {
    alpha_min: 0.0,
    alpha_max: 1.0,
};
const MM: ViscositySwitch = ViscositySwitch::MorrisMonaghan {
    alpha_min: 0.1,
    alpha_max: 1.0,
};

#[test]
fn cullen_dehnen_stays_low_in_a_smooth_shear_flow_where_morris_monaghan_does_not() {
    let (cd_peak, cd_mean, cd_loss) = sheared(problems::shear_flow(48), CD);
    let (_, mm_mean, mm_loss) = sheared(problems::shear_flow(48), MM);
    println!(
        "shear flow 48 to t = 0.5: Cullen-Dehnen alpha <= {cd_peak:.4} (mean {cd_mean:.2e}), kinetic energy lost \
         {cd_loss:.3e}; Morris-Monaghan mean alpha {mm_mean:.3}, lost {mm_loss:.3e}"
    );
    // measured: 0.006 at most, anywhere at any time
    assert!(
        cd_peak < 0.05,
        "Cullen-Dehnen alpha reached {cd_peak} in a smooth shear flow"
    );
    // Morris-Monaghan decays towards its floor of 0.1 and no lower
    assert!(mm_mean > 0.1, "Morris-Monaghan mean alpha {mm_mean}");
    assert!(
        cd_loss < mm_loss,
        "Cullen-Dehnen lost {cd_loss:e}, Morris-Monaghan {mm_loss:e}"
    );
}

/// The Gresho vortex, where the lattice at this resolution turns noisy (it loses 15% of its
/// kinetic energy by t = 0.5 with no viscosity at all): the noise compresses particles here
/// and there, and Phantom's limiter lets alpha rise to 0.4 at a few of them, but it stays
/// low overall, below Morris-Monaghan's floor, and the vortex loses less.
#[test]
fn cullen_dehnen_dissipates_less_of_a_vortex_than_morris_monaghan() {
    let (cd_peak, cd_mean, cd_loss) = sheared(problems::gresho_vortex(48), CD);
    let (_, mm_mean, mm_loss) = sheared(problems::gresho_vortex(48), MM);
    println!(
        "Gresho vortex 48 to t = 0.5: Cullen-Dehnen alpha <= {cd_peak:.3}, mean {cd_mean:.4}, kinetic energy lost \
         {cd_loss:.3e}; Morris-Monaghan mean alpha {mm_mean:.3}, lost {mm_loss:.3e}"
    );
    // measured: a mean of 0.027 at t = 0.5
    assert!(cd_mean < 0.05, "Cullen-Dehnen mean alpha {cd_mean}");
    assert!(mm_mean > 0.1, "Morris-Monaghan mean alpha {mm_mean}");
    assert!(
        cd_loss < mm_loss,
        "Cullen-Dehnen lost {cd_loss:e}, Morris-Monaghan {mm_loss:e}"
    );
}
