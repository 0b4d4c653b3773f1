use spmhd::kernels::M4;
use spmhd::neighbours::{filter_max_h, CellGrid, PairRule};
use spmhd::rt::Kernel;
use spmhd::setups::problems;
use std::time::Instant;
fn main() {
    let s = problems::orszag_tang_2d(128);
    let sim = s.start::<M4, 2>().unwrap();
    let p = &sim.p;
    let bnd = &sim.domain.bnd;
    let hmean = p.h.iter().sum::<f64>() / p.len() as f64;
    for _ in 0..3 {
        let t = Instant::now();
        let g = CellGrid::<2>::build(&p.x, bnd, sim.domain.lo, 0.5 * M4::RADIUS * hmean * 1.15);
        let t1 = t.elapsed().as_secs_f64();
        let l = g.list(&p.x, &p.h, M4::RADIUS * 1.15, bnd, PairRule::MaxH);
        let t2 = t.elapsed().as_secs_f64();
        let f = filter_max_h::<2>(&l, &p.x, &p.h, M4::RADIUS, bnd);
        let t3 = t.elapsed().as_secs_f64();
        println!(
            "grid {:.2} ms, list {:.2} ms ({} pairs), filter {:.2} ms ({} pairs)",
            t1 * 1e3,
            (t2 - t1) * 1e3,
            l.pairs(),
            (t3 - t2) * 1e3,
            f.pairs()
        );
    }
}
