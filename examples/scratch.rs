use spmhd::analysis::reference::Reference1D;
use spmhd::kernels::M4;
use spmhd::setups::problems;
fn main() {
    let r = Reference1D::read(std::path::Path::new(
        "../shared/reference/briowu/briowu_t0.1_grid16000.csv",
    ))
    .unwrap();
    for n in [281usize, 562, 1125, 2250] {
        let mut s = problems::brio_wu(n);
        use spmhd::config::*;
        let mode = std::env::args().nth(1).unwrap_or_default();
        if mode.contains("tp") {
            s.physics.resistivity = Some(Resistivity {
                alpha_b: 1.0,
                switch: ResistivitySwitch::TriccoPrice,
            });
        }
        if mode.contains("mm") {
            s.physics.viscosity = Some(Viscosity {
                alpha: 1.0,
                beta: 2.0,
                switch: ViscositySwitch::MorrisMonaghan {
                    alpha_min: 0.1,
                    alpha_max: 1.0,
                },
            });
        }
        if mode.contains("nores") {
            s.physics.resistivity = None;
        }
        let mut sim = spmhd::integrate::Simulation::<M4, 1>::new(
            s.particles,
            s.physics.clone(),
            s.numerics.clone(),
            s.domain.clone(),
        )
        .unwrap();
        if mode.contains("smooth") {
            // P and B_y follow the SPH density across the jump (no pressure blip at start)
            for a in 0..sim.p.len() {
                let w = ((1.0 - sim.p.rho[a]) / (1.0 - 0.125)).clamp(0.0, 1.0);
                let pr = 1.0 + (0.1 - 1.0) * w;
                let by = 1.0 + (-1.0 - 1.0) * w;
                sim.p.u[a] = pr / ((2.0 - 1.0) * sim.p.rho[a]);
                sim.p.bevol[a][1] = by / sim.p.rho[a];
                sim.p.bevol[a][0] = 0.75 / sim.p.rho[a];
            }
            sim.evaluate().unwrap();
        }
        let t0 = std::time::Instant::now();
        while sim.t < 0.1 - 1e-12 {
            let dt = sim.timestep().min(0.1 - sim.t);
            sim.step(dt).unwrap();
        }
        let e = r.l1(&sim.p, -0.5, 0.5);
        println!(
            "n={n} ({} in box) steps={} wall={:.2}s L1 rho={:.3e} P={:.3e} vx={:.3e} vy={:.3e} By={:.3e}",
            e.n,
            sim.steps,
            t0.elapsed().as_secs_f64(),
            e.rho,
            e.p,
            e.vx,
            e.vy,
            e.by
        );
    }
}
