//! The neighbour-list build at several cell sizes, measured in alternation on the peers'
//! problems (best of R, so that a burst of load on this shared machine hits them alike):
//! nanoseconds per particle for the cell grid and for the Verlet list the solver builds
//! (every pair within R h_margin max(h_a, h_b)). Not part of the test command.
//!
//!     cargo run --release -p spmhd-examples --example bench_neighbours [-- --reps R --threads N]
use spmhd::integrate::Simulation;
use spmhd::kernels::M4;
use spmhd::neighbours::{CellGrid, PairRule};
use spmhd::rt::Kernel;
use spmhd::setups::problems;
use std::time::Instant;

fn bench<K: Kernel, const D: usize>(label: &str, sim: &Simulation<D>, reps: usize) {
    let p = &sim.p;
    let bnd = &sim.domain.bnd;
    let n = p.len() as f64;
    let hmean = p.h.iter().sum::<f64>() / n;
    let margin = spmhd::derivs::h_margin::<D>();
    let reach = K::RADIUS * margin * hmean;
    let splits = [1.0, 2.0];
    let mut best = vec![(f64::INFINITY, f64::INFINITY); splits.len()];
    let mut pairs = 0;
    for _ in 0..reps {
        for (i, &s) in splits.iter().enumerate() {
            let t0 = Instant::now();
            let g = CellGrid::<D>::build(&p.x, bnd, sim.domain.lo, reach / s);
            let t1 = Instant::now();
            let l = std::hint::black_box(g.list(&p.h, K::RADIUS * margin, bnd, PairRule::MaxH));
            let t2 = Instant::now();
            pairs = l.pairs();
            best[i].0 = best[i].0.min((t1 - t0).as_secs_f64());
            best[i].1 = best[i].1.min((t2 - t1).as_secs_f64());
        }
    }
    for (s, (g, l)) in splits.iter().zip(best) {
        println!(
            "| {label} | {} | {:.1} | R h_margin hmean / {s} | {:.0} | {:.0} |",
            p.len(),
            pairs as f64 / n,
            g * 1e9 / n,
            l * 1e9 / n
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    spmhd_examples::check_flags(
        &args,
        "bench_neighbours: the neighbour-list build at several cell sizes",
        &[("--threads", true), ("--reps", true), ("--isa", true)],
    );
    let arg = |k: &str, d: usize| spmhd_examples::arg(&args, k, d);
    let (threads, reps) = (arg("--threads", 1), arg("--reps", 5));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let isa = spmhd_examples::limit_isa(&args);
    println!(
        "M4, {threads} thread(s), best of {reps}, {}; ns per particle\n",
        isa.name()
    );
    println!("| problem | particles | list entries per particle | cell size | grid | list |");
    println!("|---|---|---|---|---|---|");
    pool.install(|| {
        let s2 = problems::orszag_tang_2d(128).start::<M4, 2>().unwrap();
        bench::<M4, 2>("2D Orszag-Tang 128x148", &s2, reps);
        let s3 = problems::orszag_tang_3d(64).start::<M4, 3>().unwrap();
        bench::<M4, 3>("3D Orszag-Tang slab 64x74x24", &s3, reps);
    });
}
