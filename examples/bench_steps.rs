//! Whole-step speed on the peers' problems (PEERS.md): the 2D Orszag-Tang vortex at
//! 128 x 148 (NDSPMHD: 2.7 us/particle-step on 1 thread) and the 3D Orszag-Tang slab at
//! 64 x 74 x 24 = 113,664 particles (Phantom: 14.1 us on 1 thread, 7.4 on 2), with 1 and 2
//! threads, over a fixed number of steps from t = 0. Not part of the test command.
//!
//!     cargo run --release -p spmhd-examples --example bench_steps [-- --steps N --nx3 64 --nx2 128 --only 2d|3d]
use spmhd::config::*;
use spmhd::derivs::PhaseTimes;
use spmhd::kernels::M4;
use spmhd::rt::Kernel;
use spmhd::setups::{problems, Setup};
use std::time::Instant;

struct Result {
    n: usize,
    steps: u64,
    wall: f64,
    neighbours: f64,
    builds: usize,
    phases: PhaseTimes,
}

fn run<K: Kernel, const D: usize>(s: &Setup, steps: u64, threads: usize) -> Result {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sim = s.clone().start::<K, D>().unwrap();
        sim.ws.times = PhaseTimes::default();
        let t0 = Instant::now();
        for _ in 0..steps {
            let dt = sim.timestep();
            sim.step(dt).unwrap();
        }
        Result {
            n: sim.p.len(),
            steps,
            wall: t0.elapsed().as_secs_f64(),
            neighbours: sim
                .ws
                .mean_neighbours::<D>(&sim.p.x, &sim.p.h, K::RADIUS, &sim.domain.bnd),
            builds: sim.ws.list_builds,
            phases: sim.ws.times.clone(),
        }
    })
}

fn report(name: &str, peer: &str, r1: &Result, r2: &Result) {
    let us = |r: &Result| r.wall * 1e6 / (r.n as f64 * r.steps as f64);
    let ph = &r1.phases;
    let tot = ph.total();
    eprintln!(
        "{name}: {} neighbour-list builds in {} steps (1 thread)",
        r1.builds, r1.steps
    );
    println!(
        "| {name} | {} | {:.1} | {} | {:.3} | {:.3} | {:.0}% | {peer} | neighbours {:.0}%, density+h {:.0}%, force {:.0}%, local {:.0}%, integrate {:.0}% |",
        r1.n,
        r1.neighbours,
        r1.steps,
        us(r1),
        us(r2),
        100.0 * us(r1) / (2.0 * us(r2)),
        100.0 * ph.neighbours / tot,
        100.0 * ph.density / tot,
        100.0 * ph.force / tot,
        100.0 * ph.local / tot,
        100.0 * ph.integrate / tot
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |k: &str| args.iter().position(|a| a == k).and_then(|i| args.get(i + 1)).cloned();
    let steps: u64 = arg("--steps").and_then(|v| v.parse().ok()).unwrap_or(20);
    let nx2: usize = arg("--nx2").and_then(|v| v.parse().ok()).unwrap_or(128);
    let nx3: usize = arg("--nx3").and_then(|v| v.parse().ok()).unwrap_or(64);
    let only = arg("--only").unwrap_or_default();
    // --threads N: run only N threads (both columns show it), for profiling one configuration
    let threads: Option<usize> = arg("--threads").and_then(|v| v.parse().ok());
    let (t1, t2) = threads.map(|t| (t, t)).unwrap_or((1, 2));
    println!("| problem | particles | neighbours | steps | us/particle-step, 1 thread | 2 threads | parallel efficiency | peer (1 thread) | phases (1 thread) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    if only != "3d" {
        // NDSPMHD's scheme: M4, hfact 1.2, MM viscosity switch; here with constrained cleaning
        let mut s = problems::orszag_tang_2d(nx2);
        s.physics.cleaning = Some(Cleaning {
            sigma: 0.2,
            ..Default::default()
        });
        let (a, b) = (run::<M4, 2>(&s, steps, t1), run::<M4, 2>(&s, steps, t2));
        report("2D Orszag-Tang", "NDSPMHD 2.7", &a, &b);
    }
    if only != "2d" {
        // Phantom's scheme (PEERS.md): sigma = 1, alpha_B = 1 with |v x rhat|, conductivity, Borve ramp
        let s = problems::orszag_tang_3d(nx3);
        let (a, b) = (run::<M4, 3>(&s, steps, t1), run::<M4, 3>(&s, steps, t2));
        report("3D Orszag-Tang slab", "Phantom 14.1 (7.4 on 2)", &a, &b);
    }
}
