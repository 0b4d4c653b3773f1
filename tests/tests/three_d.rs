//! The 3D built-in scenes run: the Orszag-Tang slab (Phantom's `orstang` scheme) and the MHD
//! blast, each through its scene file at a CI size, to a stated time. Each checks the total
//! energy against the energy that moves (its kinetic energy's change), the linear momentum
//! against sum m|v|, and the divergence error. The bounds are the measured values with the
//! margin each states.
use spmhd::scene;
use spmhd::study::{trace, Trace, TraceOptions};

fn scene_at(name: &str, resolution: usize) -> spmhd::setups::Setup {
    let mut s = scene::load(name).unwrap();
    s.file.setup.resolution = Some(resolution);
    scene::build_setup(&s).unwrap()
}

struct Measured {
    /// largest |E_tot - E_tot(0)| over the run, relative to the largest |E_kin - E_kin(0)|
    energy: f64,
    /// largest |sum m v| / sum m|v|
    momentum: f64,
    /// mean h|div B|/|B| at the end
    div_b_mean: f64,
}

fn measure(tr: &Trace) -> Measured {
    assert!(
        tr.failure.is_none(),
        "{}: {}",
        tr.label,
        tr.failure.as_deref().unwrap_or("")
    );
    let d0 = tr.diags[0];
    let moved = tr.diags.iter().map(|d| (d.e_kin - d0.e_kin).abs()).fold(0.0, f64::max);
    let energy = tr.diags.iter().map(|d| (d.e_tot - d0.e_tot).abs()).fold(0.0, f64::max) / moved;
    let momentum = tr
        .diags
        .iter()
        .map(|d| d.momentum / d.momentum_scale.max(1e-300))
        .fold(0.0, f64::max);
    let m = Measured {
        energy,
        momentum,
        div_b_mean: tr.last().div_b_mean,
    };
    println!(
        "{}: {} steps to t = {}; |dE_tot| / |dE_kin| <= {:.3e}, |P| / sum m|v| <= {:.3e}, final mean h|div B|/|B| {:.3e}",
        tr.label,
        tr.steps,
        tr.last().t,
        m.energy,
        m.momentum,
        m.div_b_mean
    );
    m
}

#[test]
fn orszag_tang_3d_scene_runs_to_t_0_2() {
    // 16 x 18 x 24 = 6,912 particles
    let s = scene_at("orszag_tang_3d", 16);
    let tr = trace::<3>("orszag_tang_3d at 16", s, &TraceOptions::to(0.2));
    let m = measure(&tr);
    assert!((tr.last().t - 0.2).abs() < 1e-12);
    assert!(m.energy < ENERGY_OT, "{}", m.energy);
    assert!(m.momentum < MOMENTUM_OT, "{}", m.momentum);
    assert!(m.div_b_mean < DIVB_OT, "{}", m.div_b_mean);
}

#[test]
fn mhd_blast_3d_scene_runs_to_its_end_t_0_02() {
    let s = scene_at("mhd_blast_3d", 16);
    let tr = trace::<3>("mhd_blast_3d at 16", s, &TraceOptions::to(0.02));
    let m = measure(&tr);
    assert!((tr.last().t - 0.02).abs() < 1e-12);
    assert!(m.energy < ENERGY_BLAST, "{}", m.energy);
    assert!(m.momentum < MOMENTUM_BLAST, "{}", m.momentum);
    assert!(m.div_b_mean < DIVB_BLAST, "{}", m.div_b_mean);
}

// The bounds: each test's printed value, measured on this project's AVX2 host, times the
// margin in its comment.
// Orszag-Tang: 5.14e-3 (the Borve term and the cleaning's damping; x1.45), 1.16e-16 (round-off:
// the Borve term does not conserve momentum, but its errors cancel in the set-up's mirror
// pairs; x100, for other instruction sets' sums), 2.13e-2 (x1.4).
const ENERGY_OT: f64 = 7.5e-3;
const MOMENTUM_OT: f64 = 1e-14;
const DIVB_OT: f64 = 3e-2;
// The blast at plasma beta 0.02: 0.142 (B^2/2 = 50 outside against P/(gamma - 1) = 2.5, and the
// Borve term and the damping move it; x1.4), 5.39e-16 (round-off, as Orszag-Tang's; x20),
// 4.55e-4 (x1.3).
const ENERGY_BLAST: f64 = 0.2;
const MOMENTUM_BLAST: f64 = 1e-14;
const DIVB_BLAST: f64 = 6e-4;

/// The Orszag-Tang state is point-symmetric about the box's centre (v and B are odd, rho and u
/// even), and so is the close-packed lattice (`lattice::close_packed`). The scheme keeps the
/// symmetry to round-off, the Borve term's momentum errors then cancel in mirror pairs, and the
/// momentum stays at round-off although the term does not conserve it. Phantom on its
/// `orstang` slab at 32 x 36 x 24 keeps |sum m v| at 1.7e-13 to t = 0.5.
#[test]
fn a_point_symmetric_state_stays_point_symmetric() {
    let s = scene_at("orszag_tang_3d", 16);
    let (lo, hi) = (s.domain.lo, s.domain.hi);
    let mirror_of = |x: &[f64; 3]| -> [f64; 3] { std::array::from_fn(|k| lo[k] + hi[k] - x[k]) };
    // each particle's mirror partner, by its position at the start
    let key = |x: &[f64; 3]| -> [i64; 3] {
        std::array::from_fn(|k| {
            let w = hi[k] - lo[k];
            ((x[k] - lo[k]).rem_euclid(w) / w * 1e6).round() as i64 % 1_000_000
        })
    };
    let at: std::collections::HashMap<[i64; 3], usize> =
        s.particles.x.iter().enumerate().map(|(a, x)| (key(x), a)).collect();
    let partner: Vec<usize> = s
        .particles
        .x
        .iter()
        .map(|x| *at.get(&key(&mirror_of(x))).expect("the lattice is point-symmetric"))
        .collect();
    let mut sim = s.start_in::<3>().unwrap();
    while sim.t < 0.2 - 1e-12 {
        sim.advance(0.2).unwrap();
    }
    let p = &sim.p;
    let index: std::collections::HashMap<u64, usize> = p.id.iter().enumerate().map(|(a, &id)| (id, a)).collect();
    let largest = |f: &dyn Fn(usize) -> f64| (0..p.len()).map(f).fold(0.0, f64::max);
    let (v_max, b_max) = (
        largest(&|a| p.v[a].iter().map(|c| c.abs()).fold(0.0, f64::max)),
        largest(&|a| p.b[a].iter().map(|c| c.abs()).fold(0.0, f64::max)),
    );
    let (mut dx, mut dv, mut db, mut drho) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for a in 0..p.len() {
        let b = index[&(partner[p.id[a] as usize] as u64)];
        let m = mirror_of(&p.x[b]);
        for k in 0..3 {
            let w = hi[k] - lo[k];
            let d = (p.x[a][k] - m[k]).rem_euclid(w);
            dx = dx.max(d.min(w - d));
            dv = dv.max((p.v[a][k] + p.v[b][k]).abs() / v_max);
            db = db.max((p.b[a][k] + p.b[b][k]).abs() / b_max);
        }
        drho = drho.max((p.rho[a] - p.rho[b]).abs() / p.rho[a]);
    }
    let momentum: [f64; 3] = std::array::from_fn(|k| (0..p.len()).map(|a| p.m[a] * p.v[a][k]).sum());
    let scale: f64 = (0..p.len())
        .map(|a| p.m[a] * p.v[a].iter().map(|c| c * c).sum::<f64>().sqrt())
        .sum();
    let momentum = momentum.iter().map(|c| c * c).sum::<f64>().sqrt() / scale;
    println!(
        "point symmetry at t = 0.2 after {} steps: positions {dx:.2e} (box units), v {dv:.2e} of max |v|, B {db:.2e} of max |B|, rho {drho:.2e}; |sum m v| / sum m|v| {momentum:.2e}",
        sim.steps
    );
    assert!(dx < SYMMETRY_X && dv < SYMMETRY && db < SYMMETRY && drho < SYMMETRY);
    assert!(momentum < MOMENTUM_SYMMETRIC, "{momentum}");
}

// Measured: positions 4.4e-16 of the box, v 4.0e-15, B 2.0e-15, rho 2.3e-15, momentum 4.7e-17
// (round-off; the bounds leave room for other instruction sets' sums). The close-packed
// lattice stacked without the mirror symmetry gave 1.27e-5 in momentum on the same run.
const SYMMETRY_X: f64 = 1e-13;
const SYMMETRY: f64 = 1e-12;
const MOMENTUM_SYMMETRIC: f64 = 1e-14;
