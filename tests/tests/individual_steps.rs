//! Individual time steps (`[numerics] time_steps = "individual"`, `spmhd::blocks`) against
//! global ones: the same results where they should be, particles on several levels, the
//! neighbour limiter, the cleaning's energy, momentum and the same bits on 1 and 2 threads.
use spmhd::config::*;
use spmhd::diagnostics::compute;
use spmhd::integrate::Simulation;
use spmhd::kernels::M4;
use spmhd::particles::Particles;
use spmhd::setups::{problems, Setup};
use spmhd_tests::sim;

fn individual(mut s: Setup) -> Setup {
    s.numerics.time_steps = TimeSteps::Individual;
    s
}

/// Advance in the set-up's own time-step scheme to t_end; returns the largest number of
/// levels in use at once.
fn run_to<const D: usize>(sim: &mut Simulation<D>, t_end: f64) -> usize {
    let mut levels = 0;
    while sim.t < t_end * (1.0 - 1e-12) {
        sim.advance(t_end).expect("substep");
        levels = levels.max(sim.blocks.levels_in_use());
    }
    levels
}

/// Particle a's entry in `q`, matched by id (the runs re-sort particles differently).
fn by_id(p: &Particles, q: &Particles) -> Vec<usize> {
    let mut at = vec![0; q.len()];
    for (i, &id) in q.id.iter().enumerate() {
        at[id as usize] = i;
    }
    p.id.iter().map(|&id| at[id as usize]).collect()
}

/// sum |rho_ind - rho_glob| / sum rho_glob, particle by particle.
fn density_difference(ind: &Particles, glob: &Particles) -> f64 {
    let at = by_id(ind, glob);
    let (mut d, mut s) = (0.0, 0.0);
    for (a, &b) in at.iter().enumerate() {
        d += (ind.rho[a] - glob.rho[b]).abs();
        s += glob.rho[b];
    }
    d / s
}

/// The 2D MHD blast (ndspmhd's default: P = 10 | 0.1, B = 3): sound speeds from 0.4 outside
/// to 4 inside, and the shock's signal speeds, put particles on several levels.
fn blast(nx: usize) -> Setup {
    problems::mhd_blast_2d(nx, 3.0)
}

/// What differs at t_end between `setup` run with global and with individual steps: (the
/// most levels in use at once, the density difference, mean h|div B|/|B| individual and
/// global).
fn against_global(label: &str, setup: Setup, t_end: f64) -> (usize, f64, f64, f64) {
    let mut g = sim::<M4, 2>(&setup);
    run_to(&mut g, t_end);
    let mut i = sim::<M4, 2>(&individual(setup));
    let levels = run_to(&mut i, t_end);
    let (dg, di) = (compute(&g.p, &g.physics, g.t), compute(&i.p, &i.physics, i.t));
    let drho = density_difference(&i.p, &g.p);
    println!(
        "{label}: {levels} levels at once; {} against {} particle updates; density difference {drho:.3e}; mean h|div B|/|B| {:.3e} individual, {:.3e} global",
        i.updates, g.updates, di.div_b_mean, dg.div_b_mean
    );
    (levels, drho, di.div_b_mean, dg.div_b_mean)
}

#[test]
fn the_mhd_blast_on_several_levels_ends_as_with_global_steps() {
    let (levels, drho, di, dg) = against_global("blast 48", blast(48), 0.1);
    assert!(
        levels >= 3,
        "the blast should put particles on 3 or more levels, not {levels}"
    );
    assert!(drho < BLAST_DENSITY, "density differs by {drho:e}");
    assert!((di - dg).abs() < BLAST_DIV_B * dg, "div B error {di} against {dg}");
}
// measured: 3 levels, density 4.9e-5 apart, mean h|div B|/|B| 2.779e-4 against 2.699e-4 (3.0%)
const BLAST_DENSITY: f64 = 1e-4;
const BLAST_DIV_B: f64 = 0.06;

#[test]
fn orszag_tang_ends_as_with_global_steps() {
    let (_, drho, di, dg) = against_global("Orszag-Tang 48", problems::orszag_tang_2d(48), 0.5);
    assert!(drho < OT_DENSITY, "density differs by {drho:e}");
    assert!((di - dg).abs() < OT_DIV_B * dg, "div B error {di} against {dg}");
}
// measured: 5 levels, density 1.37e-3 apart, mean h|div B|/|B| 1.344e-2 against 1.319e-2 (1.9%)
const OT_DENSITY: f64 = 3e-3;
const OT_DIV_B: f64 = 0.03;

#[test]
fn brio_wu_l1_errors_are_within_half_a_percent_of_global_steps_and_below_ndspmhd() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/briowu_t0.1_grid16000.csv");
    let r = spmhd::analysis::reference::Reference1D::read(&path).expect("the Brio-Wu reference solution in tests/data");
    let mut g = sim::<M4, 1>(&problems::brio_wu(562));
    run_to(&mut g, 0.1);
    let mut i = sim::<M4, 1>(&individual(problems::brio_wu(562)));
    let levels = run_to(&mut i, 0.1);
    let (eg, ei) = (r.l1(&g.p, -0.5, 0.5), r.l1(&i.p, -0.5, 0.5));
    println!(
        "Brio-Wu 562: {levels} levels at once; L1(rho) {:.4e} individual, {:.4e} global; L1(B_y) {:.4e}, {:.4e}",
        ei.rho, eg.rho, ei.by, eg.by
    );
    // NDSPMHD's at N = 562 against the same reference (tests/shocks.rs): 7.4e-3 and 1.3e-2
    assert!(ei.rho <= 7.4e-3 && ei.by <= 1.3e-2, "worse than NDSPMHD's");
    assert!(
        ei.rho <= eg.rho * BRIO_WU_SLACK && ei.by <= eg.by * BRIO_WU_SLACK,
        "worse than global steps'"
    );
}
// measured: L1(rho) 7.2937e-3 against 7.3058e-3 (0.17% below), L1(B_y) 1.1913e-2 against
// 1.1867e-2 (0.39% above); at 281 and 1124 particles +0.76% and +0.20% (rho), +0.71% and
// +0.02% (B_y): the pair kicks across levels (`spmhd::pair_kicks`)
const BRIO_WU_SLACK: f64 = 1.005;

/// With no Borve term (the one force that is not a pair's), momentum with particles on
/// several levels: the 2D Orszag-Tang vortex, which moves everywhere.
#[test]
fn momentum_with_particles_on_several_levels() {
    let mut s = individual(problems::orszag_tang_2d(32));
    s.physics.borve = None;
    let mut i = sim::<M4, 2>(&s);
    let (mut worst, mut levels): (f64, usize) = (0.0, 0);
    while i.t < 0.2 {
        i.advance(0.2).unwrap();
        levels = levels.max(i.blocks.levels_in_use());
        if i.blocks.synced() {
            let d = compute(&i.p, &i.physics, i.t);
            worst = worst.max(d.momentum / d.momentum_scale);
        }
    }
    println!("Orszag-Tang 32 without Borve, {levels} levels: |sum m v| / sum m|v| <= {worst:.3e} at the blocks' ends");
    assert!(levels >= 3);
    assert!(worst < MOMENTUM, "{worst:e}");
}
// measured: 4 levels, 7.1e-16, round-off as with global steps (1e-16, tests/conservation.rs):
// a pair's partners get equal and opposite kicks (`spmhd::pair_kicks`)
const MOMENTUM: f64 = 1e-14;

/// A neighbour of a particle is never more than one level coarser once the particle's
/// step has started (the limiter and the particles it wakes).
#[test]
fn no_neighbour_sleeps_more_than_one_level_coarser() {
    let mut i = sim::<M4, 2>(&individual(blast(32)));
    let mut worst = 0i32;
    while i.t < 0.05 {
        i.advance(0.05).unwrap();
        let (p, nl, bl) = (&i.p, i.ws.force_list(), &i.blocks);
        for a in 0..p.len() {
            for &b in nl.of(a) {
                let b = b as usize;
                let r = (0..2)
                    .map(|k| i.domain.bnd.wrap(k, p.x[a][k] - p.x[b][k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if r < 2.0 * p.h[a].max(p.h[b]) {
                    worst = worst.max(bl.level[a] as i32 - bl.level[b] as i32);
                }
            }
        }
    }
    println!("largest level gap between neighbours: {worst}");
    assert!(worst <= 1, "a neighbour {worst} levels coarser");
}

/// The cleaning alone (the fluid frozen) across a sound-speed jump, so that c_h, and so the
/// levels, differ: E_mag + E_psi never rises (TPB16's conjugate pair: the cleaning can only
/// remove energy).
#[test]
fn the_cleaning_alone_on_mixed_levels_never_raises_magnetic_plus_cleaning_energy() {
    let mut s = individual(problems::divergence_advection(32, false, false));
    for a in 0..s.particles.len() {
        if s.particles.x[a][0] > 0.5 {
            s.particles.u[a] *= 64.0;
        }
    }
    let mut i = sim::<M4, 2>(&s);
    let energy = |i: &Simulation<2>| {
        let d = compute(&i.p, &i.physics, i.t);
        d.e_mag + d.e_psi
    };
    let e0 = energy(&i);
    let (mut last, mut worst_rise, mut levels) = (e0, f64::NEG_INFINITY, 0);
    for _ in 0..400 {
        i.cleaning_advance(f64::INFINITY).unwrap();
        levels = levels.max(i.blocks.levels_in_use());
        let e = energy(&i);
        worst_rise = worst_rise.max((e - last) / e0);
        last = e;
    }
    println!("cleaning alone, {levels} levels: E_mag + E_psi {e0:.6e} -> {last:.6e}; largest rise in a substep {worst_rise:.3e} of E(0)");
    assert!(levels >= 2);
    assert!(last < e0);
    assert!(worst_rise <= CLEANING_RISE, "{worst_rise:e}");
}
// measured: 4 levels, every substep lowers it (the largest change -1.7e-6 of E(0))
const CLEANING_RISE: f64 = 0.0;

#[test]
fn the_same_bits_on_1_and_2_threads() {
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut i = sim::<M4, 2>(&individual(blast(32)));
            run_to(&mut i, 0.03);
            (i.steps, i.updates, i.into_run().p)
        })
    };
    let (one, two) = (go(1), go(2));
    assert_eq!((one.0, one.1), (two.0, two.1));
    assert!(one.2 == two.2, "the states differ");
}

/// The time-steps study's estimate (`Run::updates_at_own_steps`): at a third of the global step,
/// every particle's unrounded share is a third of its share at the step, and the power-of-two
/// share lies between the unrounded one and twice it.
#[test]
fn the_own_step_estimate_scales_with_the_step_and_rounds_by_at_most_two() {
    let s = problems::orszag_tang_2d(16);
    let sim = sim::<M4, 2>(&s);
    let dt = sim.timestep();
    let (at_dt, at_dt_rounded) = sim.updates_at_own_steps(dt);
    let (third, third_rounded) = sim.updates_at_own_steps(dt / 3.0);
    let n = s.particles.len() as f64;
    println!("own-step updates of {n} particles: at dt {at_dt:.3} ({at_dt_rounded:.3} rounded), at dt/3 {third:.3} ({third_rounded:.3})");
    // the particle that sets dt counts whole; none counts more
    assert!((1.0..=n).contains(&at_dt) && at_dt_rounded >= at_dt);
    assert!((third * 3.0 / at_dt - 1.0).abs() < 1e-12, "{third} against {at_dt}/3");
    assert!(
        third <= third_rounded && third_rounded < 2.0 * third,
        "{third_rounded} against {third}"
    );
}
