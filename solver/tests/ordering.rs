//! Re-sorting the particles along the Hilbert curve (`spmhd::ordering`) moves them in memory
//! and changes nothing else: a run that starts from a scrambled order (re-sorted at its first
//! step) follows the same particles (matched by id) as a run that never re-sorts, to rounding
//! (the sums over neighbours add in another order).
use spmhd::integrate::Simulation;
use spmhd::kernels::M4;
use spmhd::setups::problems;

#[test]
fn a_resorted_run_follows_the_same_particles_as_one_never_resorted() {
    let steps = 12;
    let mut plain = problems::orszag_tang_2d(32);
    plain.numerics.reorder_every = 0;
    let mut sorted = plain.clone();
    sorted.numerics.reorder_every = 4;
    let n = sorted.particles.len();
    // Knuth's multiplicative hash is a bijection on u32: sorting by it scrambles
    let mut scrambled: Vec<u32> = (0..n as u32).collect();
    scrambled.sort_by_key(|&i| i.wrapping_mul(2_654_435_761));
    sorted.particles.permute(&scrambled).unwrap();

    let mut a: Simulation<2> = plain.start::<M4, 2>().unwrap();
    let mut b: Simulation<2> = sorted.start::<M4, 2>().unwrap();
    for _ in 0..steps {
        // the same timesteps: the runs' own would differ in the last bits
        let dt = a.timestep();
        a.step(dt).unwrap();
        b.step(dt).unwrap();
    }
    // the never re-sorted run keeps every particle at its id
    assert!(a.p.id.iter().enumerate().all(|(i, &id)| id == i as u64));
    let mut seen = b.p.id.clone();
    seen.sort();
    assert!(
        seen.iter().enumerate().all(|(i, &id)| id == i as u64),
        "ids are not a permutation"
    );
    let moved = b.p.id.iter().enumerate().filter(|&(i, &id)| id != i as u64).count();
    assert!(
        moved > n / 2,
        "only {moved} of {n} particles moved: the re-sort did not run"
    );

    // state per particle: the runs agree to rounding, amplified over 12 steps
    let mut worst = 0.0f64;
    for (place, &id) in b.p.id.iter().enumerate() {
        let i = id as usize;
        let pairs = [
            (a.p.x[i][0], b.p.x[place][0], 1.0),
            (a.p.x[i][1], b.p.x[place][1], 1.0),
            (a.p.v[i][0], b.p.v[place][0], 1.0),
            (a.p.v[i][1], b.p.v[place][1], 1.0),
            (a.p.u[i], b.p.u[place], a.p.u[i].abs()),
            (a.p.bevol[i][0], b.p.bevol[place][0], 1.0),
            (a.p.bevol[i][1], b.p.bevol[place][1], 1.0),
            (a.p.h[i], b.p.h[place], a.p.h[i]),
            (a.p.rho[i], b.p.rho[place], a.p.rho[i]),
        ];
        for (x, y, scale) in pairs {
            worst = worst.max((x - y).abs() / scale);
        }
    }
    assert!(
        worst < 1e-12,
        "a re-sorted run drifts from the plain one by {worst:e} (rounding gives about 3e-15)"
    );
    assert!(a.t == b.t);
}

#[test]
fn a_lattice_in_its_rows_is_left_in_place() {
    let mut s = problems::orszag_tang_2d(32);
    s.numerics.reorder_every = 1;
    let mut sim: Simulation<2> = s.start::<M4, 2>().unwrap();
    for _ in 0..3 {
        let dt = sim.timestep();
        sim.step(dt).unwrap();
    }
    assert!(
        sim.p.id.iter().enumerate().all(|(i, &id)| id == i as u64),
        "a lattice in rows was re-sorted"
    );
}
