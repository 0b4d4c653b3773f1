//! Whole-step speed on the peers' problems: the 2D Orszag-Tang vortex at 128 x 148
//! (NDSPMHD's) and the 3D Orszag-Tang slab at 64 x 74 x 24 = 113,664 particles (Phantom's
//! `orstang`), with 1 and 2 threads, over a fixed number of steps from t = 0; then (with
//! --scaling) the 3D slab at about 10^4, 10^5 and 10^6 particles, with the exponent of time
//! per step against N. The peers are timed beside it in one sitting by `peers_sitting.sh`.
//! Not part of the test command: timings belong in benchmarks.
//!
//!     cargo run --release -p spmhd-examples --example bench_steps [-- --steps N --nx3 64 --nx2 128 --only 2d|3d --threads T --switch peers|mm|cd|constant --scaling --shuffle --reorder N --warm T --isa baseline|avx2|avx512 --reps R]
//!
//! `--reps R` alternates R runs with 1 and with 2 threads and reports the fastest of each: on a
//! shared machine other work only adds time, so the fastest run is the nearest to what the
//! code takes alone, and the parallel efficiency from the fastest runs the least disturbed.
//! It also prints each thread count's median and the median of the rounds' efficiencies.
use spmhd::config::*;
use spmhd::derivs::PhaseTimes;
use spmhd::kernels::M4;
use spmhd::ops::{density, force};
use spmhd::rt::Kernel;
use spmhd::setups::{problems, Setup};
use std::time::Instant;

/// The ceiling of the widest instruction set our loops run in, at a nominal 2.6 GHz: one add
/// and one multiply per cycle, each `f64_width` wide (no FMA: we never fuse, for the bits).
fn isa_gflops_core() -> (&'static str, f64) {
    let isa = spmhd::rt::LaneIsa::best();
    (isa.name(), 2.6 * 2.0 * isa.f64_width() as f64)
}
/// Flops of one M4 kernel evaluation (w and dw/dq on one branch of the cubic).
const KERNEL_FLOPS: usize = 12;

struct Result {
    n: usize,
    steps: u64,
    threads: usize,
    wall: f64,
    neighbours: f64,
    builds: usize,
    /// density-loop evaluations per particle in each h iteration (one iteration per step)
    h_iterations: f64,
    phases: PhaseTimes,
    /// pair interactions: force-loop pairs plus density-loop pairs of every h iteration
    pairs: f64,
    flops: f64,
    bytes: usize,
    peak_mb: f64,
    /// the time of one re-sort along the Hilbert curve (`Simulation::reorder`), after the run
    resort: f64,
    reorder_every: u64,
}

impl Result {
    fn us(&self) -> f64 {
        self.wall * 1e6 / (self.n as f64 * self.steps as f64)
    }
    fn gflops(&self) -> f64 {
        self.flops / self.wall / 1e9
    }
}

/// Parallel efficiency of run `b` against run `a`, in per cent: a's time per particle-step over
/// b's times the ratio of their thread counts.
fn efficiency(a: &Result, b: &Result) -> f64 {
    100.0 * a.us() / (b.threads as f64 / a.threads as f64 * b.us())
}

/// Put the setup's particles in a random order (a fixed xorshift shuffle): what a scene read
/// from a file, or a long run that has mixed its particles, may give the solver.
fn shuffle(s: &mut Setup) {
    let n = s.particles.len();
    let mut ord: Vec<u32> = (0..n as u32).collect();
    let mut st = 0x9E37_79B9_7F4A_7C15u64;
    for i in (1..n).rev() {
        st ^= st << 13;
        st ^= st >> 7;
        st ^= st << 17;
        ord.swap(i, (st % (i as u64 + 1)) as usize);
    }
    s.particles.permute(&ord).unwrap();
}

fn run<K: Kernel, const D: usize>(s: &Setup, steps: u64, threads: usize, warm: f64) -> Result {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        spmhd::memory::reset_peak();
        let mut sim = s.clone().start::<K, D>().unwrap();
        if warm > 0.0 {
            // evolve to t = warm in the setup's order (the same state whatever --reorder says),
            // then put the particles in the order --reorder asks for
            let every = sim.numerics.reorder_every;
            sim.numerics.reorder_every = 0;
            while sim.t < warm {
                let dt = sim.timestep();
                sim.step(dt).unwrap();
            }
            sim.numerics.reorder_every = every;
            if every > 0 {
                sim.reorder();
            }
        }
        sim.ws.times = PhaseTimes::default();
        let (it0, ev0, b0) = (sim.ws.h_iterations, sim.ws.evaluations, sim.ws.list_builds);
        let t0 = Instant::now();
        for _ in 0..steps {
            let dt = sim.timestep();
            sim.step(dt).unwrap();
        }
        let wall = t0.elapsed().as_secs_f64();
        let n = sim.p.len();
        let neighbours = sim
            .ws
            .mean_neighbours::<D>(&sim.p.x, &sim.p.h, K::RADIUS, &sim.domain.bnd);
        // the density loop sums over R h_a, about the same count as R max(h_a, h_b)
        let dens_pairs = (sim.ws.h_iterations - it0) as f64 * neighbours;
        let force_pairs = (sim.ws.evaluations - ev0) as f64 * n as f64 * neighbours;
        // the flops of the variants this scene runs, as their code computes them
        let var = spmhd::plan::LoopEffects::of(&sim.physics);
        let (df, dk) = density::cost_per_pair::<D>(&var.density).unwrap();
        let (ff, fk) = force::cost_per_pair::<D>(&var.force).unwrap();
        let flops = dens_pairs * (df + KERNEL_FLOPS * dk) as f64 + force_pairs * (ff + KERNEL_FLOPS * fk) as f64;
        let bytes = sim.bytes();
        // last: a re-sort drops the neighbour list that the statistics above read
        let t = Instant::now();
        sim.reorder();
        let resort = t.elapsed().as_secs_f64();
        Result {
            n,
            steps,
            threads,
            wall,
            neighbours,
            builds: sim.ws.list_builds - b0,
            h_iterations: (sim.ws.h_iterations - it0) as f64
                / (n.max(1) as f64 * (sim.ws.evaluations - ev0).max(1) as f64),
            phases: sim.ws.times.clone(),
            pairs: dens_pairs + force_pairs,
            flops,
            bytes,
            peak_mb: spmhd::memory::peak_mb(),
            resort,
            reorder_every: sim.numerics.reorder_every,
        }
    })
}

/// `reps` rounds of a run with `t1` threads then one with `t2`: the fastest of each, after a
/// line with the spread of the rounds (see the module doc for why the fastest).
fn alternated(name: &str, reps: usize, t1: usize, t2: usize, run: impl Fn(usize) -> Result) -> (Result, Result) {
    let (a, b): (Vec<Result>, Vec<Result>) = (0..reps.max(1)).map(|_| (run(t1), run(t2))).unzip();
    let fastest = |rs: Vec<Result>| rs.into_iter().min_by(|a, b| a.wall.total_cmp(&b.wall)).unwrap();
    let n = a.len();
    let us1: Vec<f64> = a.iter().map(Result::us).collect();
    let us2: Vec<f64> = b.iter().map(Result::us).collect();
    let effs: Vec<f64> = a.iter().zip(&b).map(|(a, b)| efficiency(a, b)).collect();
    let (a, b) = (fastest(a), fastest(b));
    if n > 1 {
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            let k = v.len();
            if k % 2 == 1 {
                v[k / 2]
            } else {
                0.5 * (v[k / 2 - 1] + v[k / 2])
            }
        };
        let range = |v: &[f64]| {
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
            format!("{lo:.3}-{hi:.3}")
        };
        println!(
            "  {name}, {} alternated rounds: us/particle-step {t1} thr {} (median {:.3}), {t2} thr {} (median {:.3}); \
             parallel efficiency from the fastest runs {:.0}%, median of the rounds {:.0}% ({:.0}-{:.0}%)",
            n,
            range(&us1),
            median(us1.clone()),
            range(&us2),
            median(us2.clone()),
            efficiency(&a, &b),
            median(effs.clone()),
            effs.iter().copied().fold(f64::INFINITY, f64::min),
            effs.iter().copied().fold(0.0, f64::max),
        );
    }
    (a, b)
}

fn phases(ph: &PhaseTimes) -> String {
    let tot = ph.total();
    let pc = |x: f64| 100.0 * x / tot;
    format!(
        "neighbours {:.0}%, h iteration + density {:.0}%, force {:.0}%, local {:.0}%, integrate {:.0}%, diagnostics {:.0}%",
        pc(ph.neighbours),
        pc(ph.density),
        pc(ph.force),
        pc(ph.local),
        pc(ph.integrate),
        pc(ph.diagnostics)
    )
}

fn report(name: &str, r1: &Result, r2: &Result) {
    eprintln!(
        "{name}: {} neighbour-list builds in {} steps; {:.2} density evaluations per particle in each h iteration",
        r1.builds, r1.steps, r1.h_iterations
    );
    let eff = efficiency(r1, r2);
    let (isa, isa_gflops) = isa_gflops_core();
    println!(
        "| {name} | {} | {:.1} | {} | {:.3} ({} thr) | {:.3} ({} thr) | {eff:.0}% | {:.0} | {:.2} ({:.0}% of {isa} {:.1}) | {:.2} | {:.2} |",
        r1.n,
        r1.neighbours,
        r1.steps,
        r1.us(),
        r1.threads,
        r2.us(),
        r2.threads,
        r1.pairs / r1.wall / 1e6,
        r1.gflops(),
        100.0 * r1.gflops() / (isa_gflops * r1.threads as f64),
        isa_gflops * r1.threads as f64,
        r1.bytes as f64 / r1.n as f64 / 1e3,
        r1.peak_mb * 1e3 / r1.n as f64,
    );
    // the peers are timed beside this in one sitting: examples/bench/peers_sitting.sh
    println!("  {name}: phases ({} thr): {}", r1.threads, phases(&r1.phases));
    println!("  phases ({} thr): {}", r2.threads, phases(&r2.phases));
    let step = r1.wall / r1.steps as f64;
    let every = if r1.reorder_every > 0 {
        format!(
            "re-sorting every {} steps: {:.2}% of the run",
            r1.reorder_every,
            100.0 * r1.resort / step / r1.reorder_every as f64
        )
    } else {
        "this run never re-sorts (--reorder 0)".into()
    };
    println!(
        "  one re-sort along the Hilbert curve ({} thr): {:.1} ms, {:.1}% of a step; {every}",
        r1.threads,
        r1.resort * 1e3,
        100.0 * r1.resort / step
    );
    if r2.threads != r1.threads {
        // which phases lose the parallel efficiency: each phase's time, r1 over r2
        let (a, b) = (&r1.phases, &r2.phases);
        let x = |p: f64, q: f64| p / q;
        println!(
            "  speed-up {} -> {} threads by phase: neighbours {:.2}, h iteration + density {:.2}, force {:.2}, local {:.2}, integrate {:.2}",
            r1.threads,
            r2.threads,
            x(a.neighbours, b.neighbours),
            x(a.density, b.density),
            x(a.force, b.force),
            x(a.local, b.local),
            x(a.integrate, b.integrate)
        );
    }
}

fn header() {
    println!("| problem | particles | neighbours | steps | us/particle-step | us/particle-step | parallel efficiency | Mpairs/s | GFLOP/s (share of the instruction set's ceiling) | arrays kB/particle | peak RSS kB/particle |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    spmhd_examples::check_flags(
        &args,
        "bench_steps: whole steps on the peers' problems, 1 and 2 threads; see the doc comment of examples/bench/bench_steps.rs",
        &[
            ("--steps", true),
            ("--nx2", true),
            ("--nx3", true),
            ("--only", true),
            ("--threads", true),
            ("--switch", true),
            ("--scaling", false),
            ("--shuffle", false),
            ("--reorder", true),
            ("--warm", true),
            ("--isa", true),
            ("--reps", true),
        ],
    );
    use spmhd_examples::arg;
    let steps: u64 = arg(&args, "--steps", 20);
    let reps: usize = arg(&args, "--reps", 1);
    let nx2: usize = arg(&args, "--nx2", 128);
    let nx3: usize = arg(&args, "--nx3", 64);
    let only: String = arg(&args, "--only", String::new());
    // --shuffle: start from a random particle order; --reorder N: re-sort every N steps (0: never)
    // --warm T: evolve to t = T before timing (in the setup's order)
    let warm: f64 = arg(&args, "--warm", 0.0);
    let shuffled = args.iter().any(|a| a == "--shuffle");
    let reorder: Option<u64> = args
        .iter()
        .any(|a| a == "--reorder")
        .then(|| arg(&args, "--reorder", 0));
    if !["", "2d", "3d", "scaling"].contains(&only.as_str()) {
        eprintln!("error: --only takes `2d`, `3d` or `scaling`, not `{only}`");
        std::process::exit(2);
    }
    // --switch peers|mm|cd|constant: the viscosity switch. The default, `peers`, runs each
    // peer's own: NDSPMHD's Morris-Monaghan with alpha in [0.1, 1] in 2D, Phantom's
    // Cullen-Dehnen with alpha in [0, 1] in 3D
    let switch: String = arg(&args, "--switch", "peers".to_string());
    if !["peers", "mm", "cd", "constant"].contains(&switch.as_str()) {
        eprintln!(
            "--switch takes `peers` (the default: Morris-Monaghan in 2D, Cullen-Dehnen in 3D, as the peers run), \
             `mm`, `cd` or `constant` (alpha = 1 fixed)"
        );
        std::process::exit(2);
    }
    println!(
        "viscosity switch (--switch): {}",
        match switch.as_str() {
            "peers" => "Morris-Monaghan, alpha in [0.1, 1], in 2D (NDSPMHD's); Cullen-Dehnen, alpha in [0, 1], in 3D (Phantom's)",
            "mm" => "Morris-Monaghan, alpha in [0.1, 1] in 2D and [0, 1] in 3D",
            "cd" => "Cullen-Dehnen, alpha in [0, 1]",
            _ => "none, alpha = 1 fixed",
        }
    );
    let with_switch = |s: &mut Setup, d: usize| {
        let alpha_min = if d == 2 { 0.1 } else { 0.0 };
        let cd = switch == "cd" || (switch == "peers" && d == 3);
        if let Some(v) = s.physics.viscosity.as_mut() {
            if cd {
                v.switch = ViscositySwitch::CullenDehnen {
                    alpha_min: 0.0,
                    alpha_max: v.alpha,
                };
            } else if switch != "constant" {
                v.switch = ViscositySwitch::MorrisMonaghan {
                    alpha_min,
                    alpha_max: v.alpha,
                };
            }
        }
    };
    let prepare = |s: &mut Setup| {
        if shuffled {
            shuffle(s);
        }
        if let Some(r) = reorder {
            s.numerics.reorder_every = r;
        }
    };
    // --threads N: run only N threads (both columns show it), for profiling one configuration
    let threads = Some(arg(&args, "--threads", 0usize)).filter(|&t| t > 0);
    let (t1, t2) = threads.map(|t| (t, t)).unwrap_or((1, 2));
    let isa = spmhd_examples::limit_isa(&args);
    println!(
        "instruction set of the lane-form loops and list builds: {} (--isa)",
        isa.name()
    );
    header();
    if only != "3d" && only != "scaling" {
        // NDSPMHD's scheme: M4, hfact 1.2, MM viscosity switch (--switch); here with
        // constrained cleaning
        let mut s = problems::orszag_tang_2d(nx2);
        with_switch(&mut s, 2);
        prepare(&mut s);
        s.physics.cleaning = Some(Cleaning {
            sigma: 0.2,
            ..Default::default()
        });
        let (a, b) = alternated("2D Orszag-Tang", reps, t1, t2, |t| run::<M4, 2>(&s, steps, t, warm));
        report("2D Orszag-Tang", &a, &b);
    }
    if only != "2d" && only != "scaling" {
        // Phantom's orstang scheme: sigma = 1, alpha_B = 1 with |v x rhat|, conductivity, Borve ramp
        let mut s = problems::orszag_tang_3d(nx3);
        with_switch(&mut s, 3);
        prepare(&mut s);
        let (a, b) = alternated("3D Orszag-Tang slab", reps, t1, t2, |t| {
            run::<M4, 3>(&s, steps, t, warm)
        });
        report("3D Orszag-Tang slab", &a, &b);
    }
    if args.iter().any(|a| a == "--scaling") || only == "scaling" {
        // the slab keeps its 24 layers: N grows as nx^2
        println!(
            "\nScaling, 3D Orszag-Tang slab, {t1} thread(s), {} steps:\n",
            steps.min(5)
        );
        println!("| nx | particles | s per step | us/particle-step | list builds |");
        println!("|---|---|---|---|---|");
        let mut pts = Vec::new();
        for nx in [20, 64, 200] {
            let r = run::<M4, 3>(&problems::orszag_tang_3d(nx), steps.min(5), t1, 0.0);
            println!(
                "| {nx} | {} | {:.3} | {:.3} | {} |",
                r.n,
                r.wall / r.steps as f64,
                r.us(),
                r.builds
            );
            pts.push(((r.n as f64).ln(), (r.wall / r.steps as f64).ln()));
        }
        // least-squares slope of log(time per step) against log(N)
        let m = pts.len() as f64;
        let (sx, sy) = (
            pts.iter().map(|p| p.0).sum::<f64>() / m,
            pts.iter().map(|p| p.1).sum::<f64>() / m,
        );
        let slope = pts.iter().map(|p| (p.0 - sx) * (p.1 - sy)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - sx).powi(2)).sum::<f64>();
        println!("\ntime per step ~ N^{slope:.3} (least squares over the three sizes; 1 is linear)");
    }
}
