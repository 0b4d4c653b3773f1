//! Stopping and restarting gives the same bits as running straight through: the 2D
//! Orszag-Tang vortex for 20 steps, against 10 steps, a snapshot, a new simulation read from
//! it, and 10 more steps with the same timesteps. Also through the scene files and the run
//! loop (`problem = "snapshot"`).
use spmhd::config::*;
use spmhd::integrate::Simulation;
use spmhd::io::{self, read_snapshot, write_snapshot};
use spmhd::kernels::M4;
use spmhd::particles::Particles;
use spmhd::setups::{problems, Setup};
use std::path::{Path, PathBuf};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spmhd-restart-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first field (and particle) where two states differ in their bits.
fn first_difference(a: &Particles, b: &Particles) -> Option<String> {
    macro_rules! cmp {
        ($($f:ident),*) => { $(
            if a.$f.len() != b.$f.len() {
                return Some(format!("{}: {} vs {} entries", stringify!($f), a.$f.len(), b.$f.len()));
            }
            for (i, (x, y)) in a.$f.iter().zip(&b.$f).enumerate() {
                if bits(x) != bits(y) {
                    return Some(format!("{}[{i}]: {x:?} vs {y:?}", stringify!($f)));
                }
            }
        )* };
    }
    // every field, from the list that resizes and permutes them
    spmhd::with_fields!(cmp);
    if a.id != b.id {
        return Some("id: the particles are in a different order".into());
    }
    None
}

trait Bits {
    fn bits(&self) -> Vec<u64>;
}
impl Bits for f64 {
    fn bits(&self) -> Vec<u64> {
        vec![self.to_bits()]
    }
}
impl<const N: usize> Bits for [f64; N] {
    fn bits(&self) -> Vec<u64> {
        self.iter().map(|x| x.to_bits()).collect()
    }
}
fn bits<T: Bits>(x: &T) -> Vec<u64> {
    x.bits()
}

/// Run `setup` for 20 steps straight, and for 10 + snapshot + restart + 10; compare.
fn straight_vs_restarted(setup: Setup, name: &str) {
    let (diff, _) = restart_difference(setup, name, true, 10);
    if let Some(d) = diff {
        panic!("{name}: restarted run differs from the straight one at {d}");
    }
}

/// The first difference between 20 steps straight and `split` + snapshot + restart + the
/// rest (the snapshot keeping the neighbour list's origin if `keep_list`), and the list
/// builds of the straight run after each of its steps (entry 0: after the set-up).
fn restart_difference(setup: Setup, name: &str, keep_list: bool, split: usize) -> (Option<String>, Vec<usize>) {
    let dir = tmpdir(name);
    let (physics, numerics) = (setup.physics.clone(), setup.numerics.clone());
    // straight through, recording the timesteps
    let mut a = setup.clone().start::<M4, 2>().unwrap();
    let mut dts = Vec::new();
    let mut builds = vec![a.ws.list_builds];
    for _ in 0..20 {
        let dt = a.timestep();
        dts.push(dt);
        a.step(dt).unwrap();
        builds.push(a.ws.list_builds);
    }
    // `split` steps, a snapshot
    let mut b = setup.start::<M4, 2>().unwrap();
    for &dt in &dts[..split] {
        assert_eq!(b.timestep().to_bits(), dt.to_bits());
        b.step(dt).unwrap();
    }
    let path = dir.join("snap.h5");
    let list = b.ws.list_origin().filter(|_| keep_list);
    write_snapshot(&path, &b.p, b.t, b.steps, 2, &b.domain, "test", list, None).unwrap();
    let t_stop = b.t;
    drop(b);
    // a new simulation from the file, with the same physics, numerics and domain
    let snap = read_snapshot(&path).unwrap();
    assert!(snap.complete);
    assert_eq!(snap.step, split as u64);
    let mut c = Simulation::<2>::new(snap.particles.clone(), physics, numerics, snap.domain.clone()).unwrap();
    io::restore(&mut c, &snap);
    assert_eq!(c.t.to_bits(), t_stop.to_bits());
    let mut diff = None;
    for &dt in &dts[split..] {
        // the restarted run chooses the same timesteps by itself (while its state is the same)
        if diff.is_none() && c.timestep().to_bits() != dt.to_bits() {
            diff = Some(format!("the timestep of step {}", c.steps + 1));
        }
        c.step(dt).unwrap();
    }
    assert_eq!(c.steps, 20);
    assert_eq!(c.t.to_bits(), a.t.to_bits(), "time");
    std::fs::remove_dir_all(&dir).unwrap();
    (diff.or_else(|| first_difference(&a.p, &c.p)), builds)
}

/// A slow shear (v_y = 0.01 sin 8 pi x, against a sound speed of about 1) on a static state:
/// the lattice of the 2D Orszag-Tang set-up stretched smoothly along x (its spacing by
/// 0.6-1.4 times), with the density that gives and a uniform pressure, B = 0. Particles move so little that the neighbour list
/// of one step serves the next ones (the Verlet margin), and the straight run goes on at
/// step 11 with a list built earlier. Its extra candidates (the margin) decide how the lane
/// forms group the pairs, so the restart must rebuild that very list: from the positions
/// and h the snapshot keeps. (The stretch spreads the ratios of pair distance to h, so that
/// a list built later holds other candidates: on the lattice itself, or stretched by 0.8-1.2
/// times, none lies near the list's radius, and a fresh list is the same list.)
#[test]
fn a_slow_flow_whose_lists_are_reused_restarts_bit_identically() {
    use std::f64::consts::PI;
    let slow = || {
        let mut s = problems::orszag_tang_2d(24);
        let (gamma, rho0, p0, eps) = (5.0 / 3.0, 25.0 / (36.0 * PI), 5.0 / (12.0 * PI), 0.4);
        let p = &mut s.particles;
        for a in 0..p.len() {
            let x0 = p.x[a][0];
            let x = x0 + eps * (2.0 * PI * x0).sin() / (2.0 * PI);
            let rho = rho0 / (1.0 + eps * (2.0 * PI * x0).cos());
            p.x[a][0] = x;
            p.u[a] = p0 / ((gamma - 1.0) * rho);
            p.v[a] = [0.0, 0.01 * (8.0 * PI * x).sin(), 0.0];
            p.bevol[a] = [0.0; 3];
            p.alpha_ep[a] = 0.0;
        }
        s
    };
    // the snapshot after a step k whose list was built at step k - 3 or before and serves
    // step k + 1 too
    let (diff, builds) = restart_difference(slow(), "slow_probe", true, 10);
    assert!(diff.is_none(), "slow flow, snapshot after step 10: {diff:?}");
    let split = (3..19)
        .find(|&k| builds[k + 1] == builds[k - 3])
        .unwrap_or_else(|| panic!("lists must be reused for this test: builds after each step {builds:?}"));
    let (diff, _) = restart_difference(slow(), "slow", true, split);
    if let Some(d) = diff {
        panic!("slow flow: restarted run differs from the straight one at {d} (snapshot after step {split})");
    }
    // the control: a snapshot without the list's origin, so the restart builds a list of its
    // own at step k + 1, restarts with other bits; the test above could fail
    let (diff, _) = restart_difference(slow(), "slow_fresh", false, split);
    assert!(diff.is_some(), "a fresh list at the restart gave the same bits");
}

#[test]
fn orszag_tang_restart_is_bit_identical() {
    straight_vs_restarted(problems::orszag_tang_2d(24), "orszag_tang");
}

/// From a scrambled order the run re-sorts along the Hilbert curve at step 0: the snapshot at
/// step 10 keeps the particles' ids (ParticleIDs) and their order, and the restart goes on
/// with the same bits.
#[test]
fn a_resorted_run_restarts_bit_identically() {
    let mut s = problems::orszag_tang_2d(24);
    let n = s.particles.len();
    // Knuth's multiplicative hash is a bijection on u32: sorting by it scrambles
    let mut scrambled: Vec<u32> = (0..n as u32).collect();
    scrambled.sort_by_key(|&i| i.wrapping_mul(2_654_435_761));
    s.particles.permute(&scrambled).unwrap();
    s.numerics.reorder_every = 5;
    straight_vs_restarted(s, "resorted");
}

/// With the switches on, alpha and the alpha_B switch's grad B carry state between steps.
#[test]
fn orszag_tang_with_switches_restart_is_bit_identical() {
    let mut s = problems::orszag_tang_2d(24);
    s.physics.viscosity = Some(Viscosity::morris_monaghan());
    s.physics.resistivity = Some(Resistivity {
        alpha_b: 1.0,
        switch: ResistivitySwitch::TriccoPrice,
        signal: ResistivitySignal::Wave,
    });
    straight_vs_restarted(s, "orszag_tang_switches");
}

/// The evolved fields alone do not restart exactly: the kick after a restart uses the rates
/// evaluated at the predicted state of the last step, which re-evaluation at the corrected
/// state does not reproduce. This is why snapshots carry `RestartState`.
#[test]
fn evolved_fields_alone_do_not_restart_exactly() {
    let setup = problems::orszag_tang_2d(24);
    let (physics, numerics) = (setup.physics.clone(), setup.numerics.clone());
    let mut a = setup.start::<M4, 2>().unwrap();
    for _ in 0..10 {
        let dt = a.timestep();
        a.step(dt).unwrap();
    }
    let mut q = Particles::new(a.p.x.clone(), a.p.m.clone(), a.p.h.clone());
    q.v = a.p.v.clone();
    q.u = a.p.u.clone();
    q.bevol = a.p.bevol.clone();
    q.psi_ev = a.p.psi_ev.clone();
    q.alpha = a.p.alpha.clone();
    q.alpha_ep = a.p.alpha_ep.clone();
    q.beta_ep = a.p.beta_ep.clone();
    let c = Simulation::<2>::new(q, physics, numerics, a.domain.clone()).unwrap();
    assert!(first_difference(&a.p, &c.p).is_some());
}

fn scene_text(setup: &str, end: f64) -> String {
    format!(
        r#"
[scene]
name = "restart_test"
dimension = 2
end_time = {end}

[setup]
{setup}

[eos]
type = "adiabatic"
gamma = 1.6666666666666667

[physics]
mhd = true
borve = "beta_ramp"

[physics.cleaning]
sigma = 0.2

[physics.viscosity]
alpha = 1.0
beta = 2.0

[physics.resistivity]
alpha_b = 1.0

[physics.conductivity]
alpha_u = 1.0

[output]
every = 0.01
pictures = false
"#
    )
}

fn run(text: &str, out: &Path) -> spmhd::run::RunSummary {
    let scene = spmhd::scene::parse(text, "test scene").unwrap();
    let opt = spmhd::run::RunOptions::new(out);
    spmhd::run::run_scene(&scene, &opt).unwrap()
}

/// Through scene files and the run loop: a run to t = 0.03, and a run from its snapshot at
/// t = 0.01 to the same end, write the same final particles.
#[test]
fn a_scene_restarts_from_a_snapshot_through_the_run_loop() {
    let dir = tmpdir("scene");
    let straight = dir.join("straight");
    let sum = run(
        &scene_text("problem = \"orszag_tang\"\nresolution = 16", 0.03),
        &straight,
    );
    assert!(sum.steps > 3);
    for i in 0..4 {
        assert!(straight.join(format!("snap_{i:05}.h5")).exists(), "snapshot {i}");
    }
    let from = straight.join("snap_00001.h5");
    let restarted = dir.join("restarted");
    let text = scene_text(&format!("problem = \"snapshot\"\nfile = \"{}\"", from.display()), 0.03);
    let sum2 = run(&text, &restarted);
    assert_eq!(sum2.steps, sum.steps);
    // the restarted run numbers its snapshots on from where it started
    assert!(!restarted.join("snap_00000.h5").exists());
    let a = read_snapshot(&straight.join("snap_00003.h5")).unwrap();
    let b = read_snapshot(&restarted.join("snap_00003.h5")).unwrap();
    assert_eq!(a.t.to_bits(), b.t.to_bits());
    assert_eq!(a.step, b.step);
    if let Some(d) = first_difference(&a.particles, &b.particles) {
        panic!("restarted scene differs at {d}");
    }
    // a missing snapshot is a scene error naming the key and the file
    let bad = scene_text("problem = \"snapshot\"\nfile = \"/nonexistent/snap.h5\"", 0.03);
    let scene = spmhd::scene::parse(&bad, "test scene").unwrap();
    let e = spmhd::scene::build_setup(&scene).unwrap_err().0;
    assert!(e.contains("setup.file") && e.contains("/nonexistent/snap.h5"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A step that goes non-finite: the state before it is written as `last_good.h5`, a snapshot
/// that restarts exactly, and the numbered snapshots already written are left as they were.
#[test]
fn a_failed_step_keeps_the_last_good_snapshot() {
    let dir = tmpdir("last_good");
    let scene = spmhd::scene::parse(&scene_text("problem = \"orszag_tang\"\nresolution = 16", 0.03), "t").unwrap();
    let mut sim = spmhd::scene::build_setup(&scene).unwrap().start::<M4, 2>().unwrap();
    let mut series = io::SnapshotSeries::new(scene.file.output.snapshots, &scene.text, &dir);
    series.write(&sim).unwrap();
    assert_eq!(series.last_good.as_deref(), Some(dir.join("snap_00000.h5").as_path()));
    for _ in 0..3 {
        let dt = sim.timestep();
        sim.step(dt).unwrap();
    }
    // as the run loop does: keep the state, break the step, put the state back
    let before = sim.p.clone();
    sim.p.u[5] = f64::NAN;
    let dt = sim.timestep();
    assert!(sim.step(dt).is_err());
    sim.p = before.clone();
    let last = series.write_last_good(&sim).unwrap();
    assert_eq!(last, dir.join("last_good.h5"));
    let snap = read_snapshot(&last).unwrap();
    assert_eq!(snap.step, 3);
    assert!(snap.list_origin().is_none(), "a failed step's list is not kept");
    assert!(first_difference(&snap.particles, &before).is_none());
    assert_eq!(read_snapshot(&dir.join("snap_00000.h5")).unwrap().step, 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Individual time steps: a snapshot in the middle of a block, with particles on several
/// levels, keeps where each particle's step stands (`RestartState/step_*`, `half_*`), and
/// the run from it goes on with the same bits as the straight one.
#[test]
fn individual_steps_restart_bit_identically_in_the_middle_of_a_block() {
    let dir = tmpdir("blocks");
    let mut setup = problems::mhd_blast_2d(24, 3.0);
    setup.numerics.time_steps = TimeSteps::Individual;
    let (physics, numerics) = (setup.physics.clone(), setup.numerics.clone());
    let limit = 1.0;
    let mut a = setup.clone().start::<M4, 2>().unwrap();
    for _ in 0..40 {
        a.advance(limit).unwrap();
    }
    let mut b = setup.start::<M4, 2>().unwrap();
    // to a substep inside a block, with more than one level in use
    let mut split = 0;
    while split < 20 || b.blocks.synced() || b.blocks.level.iter().all(|&l| l == b.blocks.level[0]) {
        b.advance(limit).unwrap();
        split += 1;
    }
    assert!(split < 40, "no substep inside a block before step 40");
    let path = dir.join("snap.h5");
    let stepping = Some(io::Stepping {
        blocks: &b.blocks,
        half: &b.half,
    });
    write_snapshot(
        &path,
        &b.p,
        b.t,
        b.steps,
        2,
        &b.domain,
        "test",
        b.ws.list_origin(),
        stepping,
    )
    .unwrap();
    let snap = read_snapshot(&path).unwrap();
    assert_eq!(snap.stepping.as_ref().map(|s| &s.0), Some(&b.blocks));
    drop(b);
    let mut c = Simulation::<2>::new(snap.particles.clone(), physics, numerics, snap.domain.clone()).unwrap();
    io::restore(&mut c, &snap);
    // a global step cannot take over in mid-block: a clear error, and the state untouched
    let e = c.step(1e-4).unwrap_err().to_string();
    assert!(e.contains("time_steps = \"individual\""), "{e}");
    for _ in split..40 {
        c.advance(limit).unwrap();
    }
    assert_eq!(c.t.to_bits(), a.t.to_bits(), "time");
    assert_eq!(c.blocks, a.blocks, "the time-step hierarchy");
    assert!(c.half == a.half, "the half steps");
    if let Some(d) = first_difference(&a.p, &c.p) {
        panic!("the restarted run differs at {d}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
