use spmhd::integrate::Simulation;
use spmhd::kernels::M4;
use spmhd::setups::problems;
fn main() {
    let nx: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(64);
    let s = problems::orszag_tang_2d(nx);
    let n = s.particles.len();
    let mut sim =
        Simulation::<M4, 2>::new(s.particles, s.physics.clone(), s.numerics.clone(), s.domain.clone()).unwrap();
    let t0 = std::time::Instant::now();
    let d0 = spmhd::diagnostics::compute(&sim.p, &sim.physics, 0.0);
    println!("{}", spmhd::diagnostics::HEADER);
    println!("{}", d0.row());
    while sim.t < s.t_end {
        let dt = sim.timestep();
        sim.step(dt).unwrap();
        if sim.steps % 20 == 0 {
            println!(
                "{} dt={:.3e}",
                spmhd::diagnostics::compute(&sim.p, &sim.physics, sim.t).row(),
                dt
            );
        }
    }
    let el = t0.elapsed().as_secs_f64();
    println!("{}", spmhd::diagnostics::compute(&sim.p, &sim.physics, sim.t).row());
    println!(
        "n={n} steps={} wall={el:.2}s us/part-step={:.3} nbr/part={:.1}",
        sim.steps,
        el * 1e6 / (n as f64 * sim.steps as f64),
        sim.ws.force_list.pairs() as f64 / n as f64
    );
    println!("{:?}", sim.ws.times);
}
