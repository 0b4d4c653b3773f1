use spmhd::config::*;
use spmhd::diagnostics::compute;
use spmhd::kernels::M4;
use spmhd::setups::problems;
fn main() {
    let nx: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(64);
    for mode in ["clean", "resist", "none"] {
        let mut s = problems::orszag_tang_2d(nx);
        s.physics.cleaning = if mode == "clean" {
            Some(Cleaning {
                sigma: 0.2,
                ..Default::default()
            })
        } else {
            None
        };
        s.physics.resistivity = if mode == "none" {
            None
        } else {
            Some(Resistivity {
                alpha_b: 1.0,
                switch: ResistivitySwitch::Constant,
                signal: ResistivitySignal::Wave,
            })
        };
        let mut sim = s.start::<M4, 2>().unwrap();
        let t0 = std::time::Instant::now();
        while sim.t < 0.5 - 1e-12 {
            let dt = sim.timestep().min(0.5 - sim.t);
            sim.step(dt).unwrap();
        }
        let d = compute(&sim.p, &sim.physics, sim.t);
        println!(
            "{mode}: nx={nx} mean={:.3e} max={:.3e} steps={} wall={:.1}s",
            d.div_b_mean,
            d.div_b_max,
            sim.steps,
            t0.elapsed().as_secs_f64()
        );
    }
}
