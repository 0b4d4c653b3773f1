//! The h iteration's first guess is second order in dt (`Simulation::step`): on the smooth
//! start of the 2D Orszag-Tang vortex it leaves fewer particles for a second density
//! evaluation than the first-order guess does (the same run with d^2h/dt^2 set to zero
//! before every step). Evaluation counts are deterministic, so this is not a timing.
use spmhd::kernels::M4;
use spmhd::setups::problems;

/// Density evaluations per particle and step over steps 2..=7 (step 1 has no d^2h/dt^2 yet).
fn evaluations_per_particle(second_order: bool) -> f64 {
    let mut sim = problems::orszag_tang_2d(64).start::<M4, 2>().unwrap();
    let dt = sim.timestep();
    sim.step(dt).unwrap();
    let (it0, n, steps) = (sim.ws.h_iterations, sim.p.len(), 6);
    for _ in 0..steps {
        if !second_order {
            sim.p.d2hdt2.iter_mut().for_each(|x| *x = 0.0);
        }
        let dt = sim.timestep();
        sim.step(dt).unwrap();
    }
    (sim.ws.h_iterations - it0) as f64 / (steps * n) as f64
}

#[test]
fn the_second_order_h_guess_saves_density_evaluations_on_a_smooth_flow() {
    let first = evaluations_per_particle(false);
    let second = evaluations_per_particle(true);
    eprintln!("density evaluations per particle and step: first-order guess {first:.3}, second-order {second:.3}");
    // here (64 x 74): 1.695 and 1.013; at 128 x 148 over 20 steps (bench_steps): 1.29 and 1.00
    assert!(
        second < 1.1 && second < first - 0.1,
        "density evaluations per particle and step: {second:.3} with the second-order guess, {first:.3} with the first-order one"
    );
}
