use spmhd::config::*;
use spmhd::diagnostics::compute;
use spmhd::integrate::Simulation;
use spmhd::kernels::M4;
use spmhd::setups::problems;
fn main() {
    let sigma: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let mut s = problems::divergence_advection(24, false, false);
    s.physics.cleaning = Some(Cleaning {
        sigma,
        ..Default::default()
    });
    let mut sim =
        Simulation::<M4, 2>::new(s.particles, s.physics.clone(), s.numerics.clone(), s.domain.clone()).unwrap();
    for i in 0..8000 {
        let dt = sim.timestep();
        sim.cleaning_step(dt).unwrap();
        if i % 500 == 0 {
            let d = compute(&sim.p, &sim.physics, sim.t);
            println!(
                "{i} t={:.3} max={:.3e} mean={:.3e} Emag+Epsi={:.12e} Epsi={:.3e}",
                sim.t,
                d.div_b_max,
                d.div_b_mean,
                d.e_mag + d.e_psi,
                d.e_psi
            );
        }
    }
}
