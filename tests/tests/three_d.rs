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
// Orszag-Tang: 3.57e-3 (the Borve term and the cleaning's damping; x1.4), 1.27e-5 (the
// Borve term is not momentum-conserving; x1.6), 2.45e-2 (x1.2).
const ENERGY_OT: f64 = 5e-3;
const MOMENTUM_OT: f64 = 2e-5;
const DIVB_OT: f64 = 3e-2;
// The blast at plasma beta 0.02: 0.157 (B^2/2 = 50 outside against P/(gamma - 1) = 2.5, and the
// Borve term and the damping move it; x1.3), 1.06e-6 (x1.9), 4.63e-4 (x1.3).
const ENERGY_BLAST: f64 = 0.2;
const MOMENTUM_BLAST: f64 = 2e-6;
const DIVB_BLAST: f64 = 6e-4;
