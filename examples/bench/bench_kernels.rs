//! Generated kernels against their hand-written twins, measured in one run on the same
//! particles: nanoseconds per particle, pair interactions per second, and the ratio.
//! Not part of the test command (timings belong in benchmarks, not tests).
//!
//!     cargo run --release -p spmhd-examples --example bench_kernels [-- --threads N --reps R --kernel M4|M6|WendlandC2|WendlandC4]
//!
//! `--kernel` (default M4) runs the same problems with another smoothing kernel, at the
//! problems' hfact of 1.2. The solver runs the lane form where one is compiled
//! (`variants::lanes_compiled`: M4 in 2D and 3D in every instruction set, the other kernels
//! in 3D on AVX2) and the scalar form elsewhere. The "force" rows time the specialised
//! scalar forms, the lane rows the specialised lane forms, each against the twin; the
//! "general" rows time the general variant (what runs every combination of effects that
//! `variants::FORCE_TABLE` does not list) against the specialised one, in the form the
//! solver runs.
use spmhd::integrate::Simulation;
use spmhd::kernels::{KernelKind, M4};
use spmhd::neighbours::{CellGrid, PairRule};
use spmhd::ops::{density, force};
use spmhd::rt::{Kernel, LaneIsa, NeighbourList};
use spmhd::setups::problems;
use spmhd_twins as handwritten;
use std::time::Instant;

/// Times of several loops measured in alternation, so that a burst of load on this shared
/// machine hits them alike: `times[loop][rep]`.
struct Interleaved {
    times: Vec<Vec<f64>>,
}

impl Interleaved {
    fn run(reps: usize, fs: &mut [&mut dyn FnMut()]) -> Self {
        let mut times = vec![Vec::with_capacity(reps); fs.len()];
        for _ in 0..reps {
            for (i, f) in fs.iter_mut().enumerate() {
                let s = Instant::now();
                f();
                times[i].push(s.elapsed().as_secs_f64());
            }
        }
        Interleaved { times }
    }

    fn best(&self, i: usize) -> f64 {
        self.times[i].iter().cloned().fold(f64::INFINITY, f64::min)
    }

    /// Quartiles (lower, median, upper) of loop i's time over loop j's, rep by rep: two
    /// loops timed back to back share the machine's state, so their ratio varies less than
    /// either time (on a shared machine the best times of 7 reps can move the ratio by 10%).
    fn paired(&self, i: usize, j: usize) -> [f64; 3] {
        let mut r: Vec<f64> = self.times[i].iter().zip(&self.times[j]).map(|(a, b)| a / b).collect();
        r.sort_by(f64::total_cmp);
        let at = |q: f64| r[((r.len() - 1) as f64 * q).round() as usize];
        [at(0.25), at(0.5), at(0.75)]
    }
}

/// The best time of one loop.
fn best(reps: usize, mut f: impl FnMut()) -> f64 {
    Interleaved::run(reps, &mut [&mut f]).best(0)
}

struct Row {
    name: String,
    n: usize,
    pairs: usize,
    gen: f64,
    hand: Option<f64>,
    /// quartiles of generated / hand-written, rep by rep
    paired: Option<[f64; 3]>,
}

fn bench<K: Kernel, const D: usize>(label: &str, sim: &Simulation<D>, reps: usize, rows: &mut Vec<Row>) {
    let kind = sim.numerics.kernel;
    let lane_form = |e: &force::Effects, isa: LaneIsa| spmhd::variants::force_form_in(kind, D, e, Some(isa));
    let p = &sim.p;
    let bnd = &sim.domain.bnd;
    let n = p.len();
    // the density loop over a list within R h_a
    let hmax = p.h.iter().cloned().fold(0.0, f64::max);
    let grid = CellGrid::<D>::build(&p.x, bnd, sim.domain.lo, K::RADIUS * hmax);
    let own: NeighbourList = grid.list(&p.h, K::RADIUS, bnd, PairRule::OwnH);
    let dinp = spmhd::derivs::density_inputs(p);
    let deff = handwritten::density::effects();
    // the variants compiled in the solver crate (spmhd::variants), as the solver runs them
    let dens = spmhd::variants::density_form(kind, D, &deff).unwrap();
    let (mut d1, mut d2) = (vec![density::Out::default(); n], vec![density::Out::default(); n]);
    let t = Interleaved::run(
        reps,
        &mut [
            &mut || density::run_with(&dens, &dinp, &density::Params {}, bnd, &own, &mut d1).unwrap(),
            &mut || handwritten::density::run::<K, D>(&dinp, bnd, &own, &mut d2).unwrap(),
        ],
    );
    rows.push(Row {
        name: format!(
            "{label} density (the form the solver runs: {})",
            // the solver's own answer (spmhd::variants), not a copy of its rule
            dens.describe()
        ),
        n,
        pairs: own.pairs(),
        gen: t.best(0),
        hand: Some(t.best(1)),
        paired: Some(t.paired(0, 1)),
    });
    // the force loop
    // the force loop on exactly its pairs (the solver runs it on its Verlet list, with a margin)
    let nl = &spmhd::neighbours::filter_max_h::<D>(sim.ws.force_list(), &p.x, &p.h, K::RADIUS, bnd);
    // building a list: the cell grid, then every pair within R max(h_a, h_b)
    let build = best(reps, || {
        let g = CellGrid::<D>::build(&p.x, bnd, sim.domain.lo, K::RADIUS * hmax);
        std::hint::black_box(g.list(&p.h, K::RADIUS, bnd, PairRule::MaxH));
    });
    rows.push(Row {
        name: format!("{label} neighbour list (cells + MaxH list)"),
        n,
        pairs: nl.pairs(),
        gen: build,
        hand: None,
        paired: None,
    });
    let finp = spmhd::derivs::force_inputs(p);
    let par = force::Params {
        beta_av: 2.0,
        alpha_u: 1.0,
    };
    let eff = handwritten::force::full_mhd_effects();
    let mut no_clean = eff;
    no_clean.cleaning = false;
    let hydro = handwritten::force::hydro_effects();
    let scalar = |e: &force::Effects| spmhd::variants::force_form_in(kind, D, e, None).unwrap();
    // the lane form where the solver compiled it (`variants::lanes_compiled`): in the
    // narrowest set compiled for this kernel and dimension and in the one the solver runs
    // (the widest compiled that this CPU has); the same set twice where only one is compiled
    let wide = spmhd::variants::lane_isa(kind, D);
    let narrow = spmhd::variants::lane_isas(kind, D).min_by_key(|&isa| isa as u8);
    let lanes = narrow
        .zip(wide)
        .map(|(lo, hi)| ((lo, lane_form(&eff, lo).unwrap()), (hi, lane_form(&eff, hi).unwrap())));
    let run_lanes = |f: force::Form, o: &mut [force::Out]| force::run_with(&f, &finp, &par, bnd, nl, o).unwrap();
    // and the hydro variant's lane form, in the set the solver runs
    let lanes_hydro = wide.map(|hi| lane_form(&hydro, hi).unwrap());
    let mut o: Vec<Vec<force::Out>> = (0..8).map(|_| vec![force::Out::default(); n]).collect();
    let [o1, o2, o3, o4, o5, o6, o7, o8] = &mut o[..] else {
        unreachable!()
    };
    let mut full = || force::run_with(&scalar(&eff), &finp, &par, bnd, nl, o1).unwrap();
    let mut full_twin = || handwritten::force::run_full_mhd::<K, D>(&finp, &par, bnd, nl, o2).unwrap();
    let mut hyd = || force::run_with(&scalar(&hydro), &finp, &par, bnd, nl, o3).unwrap();
    let mut hyd_twin = || handwritten::force::run_hydro::<K, D>(&finp, &par, bnd, nl, o4).unwrap();
    let mut nocl = || force::run_with(&scalar(&no_clean), &finp, &par, bnd, nl, o5).unwrap();
    let mut lane_base = || run_lanes(lanes.unwrap().0 .1, o6);
    let mut lane_wide = || run_lanes(lanes.unwrap().1 .1, o7);
    let mut lane_hydro = || run_lanes(lanes_hydro.unwrap(), o8);
    let mut loops: Vec<&mut dyn FnMut()> = vec![&mut full, &mut full_twin, &mut hyd, &mut hyd_twin, &mut nocl];
    if lanes.is_some() {
        loops.push(&mut lane_base);
        loops.push(&mut lane_wide);
        loops.push(&mut lane_hydro);
    }
    let t = Interleaved::run(reps, &mut loops);
    drop(loops);
    if let Some((base, wide)) = lanes {
        assert!(
            o6.iter()
                .zip(o7.iter())
                .all(|(a, b)| format!("{a:?}") == format!("{b:?}")),
            "the lane form gave other bits in {} than in {}",
            wide.0.name(),
            base.0.name()
        );
    }
    rows.push(Row {
        name: format!("{label} force, full MHD + cleaning"),
        n,
        pairs: nl.pairs(),
        gen: t.best(0),
        hand: Some(t.best(1)),
        paired: Some(t.paired(0, 1)),
    });
    rows.push(Row {
        name: format!("{label} force, hydro only"),
        n,
        pairs: nl.pairs(),
        gen: t.best(2),
        hand: Some(t.best(3)),
        paired: Some(t.paired(2, 3)),
    });
    rows.push(Row {
        name: format!("{label} force, full MHD without cleaning"),
        n,
        pairs: nl.pairs(),
        gen: t.best(4),
        hand: None,
        paired: None,
    });
    let lane_rows = match lanes {
        Some(((lo, _), (hi, _))) if lo != hi => vec![(5, lo), (6, hi)],
        Some((_, (hi, _))) => vec![(6, hi)],
        None => Vec::new(),
    };
    for (i, isa) in lane_rows {
        rows.push(Row {
            name: format!(
                "{label} force, full MHD + cleaning, lane form in {} (`variants::lanes_compiled`; the solver runs the widest compiled set the CPU has)",
                isa.name()
            ),
            n,
            pairs: nl.pairs(),
            gen: t.best(i),
            hand: Some(t.best(1)),
            paired: Some(t.paired(i, 1)),
        });
    }
    if let (true, Some(isa)) = (lanes.is_some(), wide) {
        rows.push(Row {
            name: format!("{label} force, hydro only, lane form in {}", isa.name()),
            n,
            pairs: nl.pairs(),
            gen: t.best(7),
            hand: Some(t.best(3)),
            paired: Some(t.paired(7, 3)),
        });
    }
    // the general variant against the specialised one, in the form the solver runs
    // ("hand-written" columns: the specialised variant)
    let general = |e: &force::Effects| {
        spmhd::variants::force_general_in(kind, D, e, spmhd::variants::general_lane_isa(kind, D)).unwrap()
    };
    let special = |e: &force::Effects| spmhd::variants::force_form_in(kind, D, e, wide).unwrap();
    for (what, e) in [("full MHD + cleaning", eff), ("hydro only", hydro)] {
        let (g, sp) = (general(&e), special(&e));
        assert!(
            sp.is_specialised() && !g.is_specialised(),
            "{what}: not in variants::FORCE_TABLE"
        );
        let (mut og, mut os) = (vec![force::Out::default(); n], vec![force::Out::default(); n]);
        let t = Interleaved::run(
            reps,
            &mut [
                &mut || force::run_with(&g, &finp, &par, bnd, nl, &mut og).unwrap(),
                &mut || force::run_with(&sp, &finp, &par, bnd, nl, &mut os).unwrap(),
            ],
        );
        assert!(
            og.iter().zip(&os).all(|(a, b)| format!("{a:?}") == format!("{b:?}")),
            "{what}: the general variant gave other bits than the specialised one"
        );
        rows.push(Row {
            name: format!(
                "{label} force, {what}: general variant ({}) / specialised",
                g.describe()
            ),
            n,
            pairs: nl.pairs(),
            gen: t.best(0),
            hand: Some(t.best(1)),
            paired: Some(t.paired(0, 1)),
        });
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    spmhd_examples::check_flags(
        &args,
        "bench_kernels: generated kernels against their hand-written twins, in one run",
        &[("--threads", true), ("--reps", true), ("--kernel", true)],
    );
    let kernel: String = spmhd_examples::arg(&args, "--kernel", M4::NAME.to_string());
    let Some(kind) = KernelKind::parse(&kernel) else {
        let names: Vec<&str> = KernelKind::ALL.iter().map(|k| k.name()).collect();
        eprintln!("error: --kernel takes one of {}, not `{kernel}`", names.join(", "));
        std::process::exit(2);
    };
    let arg = |k: &str, d: usize| spmhd_examples::arg(&args, k, d);
    let threads = arg("--threads", 1);
    let reps = arg("--reps", 15);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let mut rows = Vec::new();
    pool.install(|| {
        spmhd::with_kernel!(kind, K => {
            let s2 = problems::orszag_tang_2d(128).start::<K, 2>().unwrap();
            bench::<K, 2>("2D Orszag-Tang 128x148", &s2, reps, &mut rows);
            let s3 = problems::orszag_tang_3d(32).start::<K, 3>().unwrap();
            bench::<K, 3>("3D Orszag-Tang slab 32x36x24", &s3, reps, &mut rows);
        })
    });
    println!(
        "{} kernel (hfact 1.2), {threads} thread(s), best of {reps}; ns per particle, pair interactions per second (Mpairs/s);\nthe last column: generated / hand-written rep by rep, median (lower-upper quartile)\n",
        kind.name()
    );
    println!("| loop | particles | neighbours | generated ns/particle | generated Mpairs/s | hand-written ns/particle | hand-written Mpairs/s | generated / hand-written (best) | generated / hand-written (rep by rep) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let ns = |t: f64| t * 1e9 / r.n as f64;
        let mp = |t: f64| r.pairs as f64 / t / 1e6;
        match (r.hand, r.paired) {
            (Some(h), Some([q1, med, q3])) => println!(
                "| {} | {} | {:.1} | {:.0} | {:.1} | {:.0} | {:.1} | {:.3} | {med:.3} ({q1:.3}-{q3:.3}) |",
                r.name,
                r.n,
                r.pairs as f64 / r.n as f64,
                ns(r.gen),
                mp(r.gen),
                ns(h),
                mp(h),
                r.gen / h
            ),
            _ => println!(
                "| {} | {} | {:.1} | {:.0} | {:.1} | - | - | - | - |",
                r.name,
                r.n,
                r.pairs as f64 / r.n as f64,
                ns(r.gen),
                mp(r.gen)
            ),
        }
    }
}
