//! Every valid scene runs: every kernel, every dimension and every valid combination of the
//! force and density loops' effects (486 and 10) has a compiled form (specialised where
//! `variants::FORCE_TABLE` lists it, else the general variant), and one evaluation of it on
//! a random particle set agrees with the hand-written twin written for any combination
//! (`spmhd_twins::force::eval` with the effects read at run time), within the twin tests'
//! tolerance (`twins.rs`: 1e-12 of the sum of the magnitudes of each output's terms). A
//! specialised variant also gives exactly the bits of the general one in the same form.
#![allow(clippy::needless_range_loop)]

use spmhd::kernels::{KernelKind, WendlandC2, WendlandC4, M4, M6};
use spmhd::ops::{density, force};
use spmhd::rt::Kernel;
use spmhd::variants;
use spmhd_twins as handwritten;

mod support;
use support::*;

/// Particles of each set on which every combination is evaluated (their whole neighbour
/// lists): a sample, so that the 486 force combinations of 12 kernel-dimension pairs run in
/// seconds.
const SAMPLE: usize = 12;

/// Every combination of the force loop's effects in kernel K, dimension D, open and
/// periodic; the number of values compared.
fn force_every<K: Kernel, const D: usize>(seed: u64) -> usize {
    let kind = K::KIND.expect("built in");
    let mut compared = 0;
    for periodic in [false, true] {
        let s = make_set::<K, D>([0, 300, 1024, 1728][D], periodic, seed);
        let inp = s.force_inputs();
        let step = s.n() / SAMPLE;
        let (mut specialised, mut combos) = (0, 0);
        for eff in force::Effects::every() {
            combos += 1;
            let what = format!("force {} {D}D periodic={periodic} {:?}", kind.name(), eff.enabled());
            let form = variants::force_form(kind, D, &eff).unwrap_or_else(|e| panic!("{what}: {}", e.0));
            let general_isa = variants::general_lane_isa(kind, D);
            let general = variants::force_general_in(kind, D, &eff, general_isa).expect("the general variant");
            // the lane forms give the same bits in every instruction set; a scalar and a lane
            // form sum in other orders
            let same_order = general.lanes().is_some() == form.lanes().is_some();
            let mut st = Stats::default();
            for a in (0..s.n()).step_by(step) {
                let (ai, nl) = (inp.load_a(a), s.nl.of(a));
                let got = form.eval(&inp, &s.par, &s.bnd, &ai, nl);
                if form.is_specialised() && same_order {
                    let g = general.eval(&inp, &s.par, &s.bnd, &ai, nl);
                    assert_eq!(
                        format!("{got:?}"),
                        format!("{g:?}"),
                        "{what}: specialised and general differ"
                    );
                }
                let twin = handwritten::force::eval::<K, D, force::Effects>(eff, &inp, &s.par, &s.bnd, &ai, nl);
                let sc = force_scale::<K>(&s, a, &eff);
                let (g, h) = (force_flat(&got), force_flat(&twin));
                for c in 0..NF {
                    st.record(&what, a, FORCE_NAMES[c], g[c], h[c], sc[c]);
                }
            }
            if !st.failures.is_empty() {
                st.assert_ok(&what);
            }
            compared += st.compared;
            specialised += form.is_specialised() as usize;
        }
        // without MHD: viscosity x (no energy, energy, energy and conductivity) = 6; with it:
        // borve 2 x cleaning (off, or one of 3 div B) 4 x viscosity 2 x resistivity (off, or
        // one of 4 signal speeds) 5 x energy 3 x field gradients 2 = 480
        assert_eq!(combos, 486, "the force loop's valid combinations");
        eprintln!(
            "force {} {D}D periodic={periodic}: {combos} combinations, {specialised} specialised",
            kind.name()
        );
    }
    compared
}

/// Every combination of the density loop's effects; the outputs of an effect that is off
/// are zero, the others agree with the twin (which computes them all).
fn density_every<K: Kernel, const D: usize>(seed: u64) -> usize {
    let kind = K::KIND.expect("built in");
    let s = make_set::<K, D>([0, 300, 1024, 1728][D], true, seed);
    let inp = s.density_inputs();
    let mut compared = 0;
    for eff in density::Effects::every() {
        let what = format!("density {} {D}D {:?}", kind.name(), eff.enabled());
        let form = variants::density_form(kind, D, &eff).unwrap_or_else(|e| panic!("{what}: {}", e.0));
        let mut st = Stats::default();
        for a in (0..s.n()).step_by(s.n() / SAMPLE) {
            let (ai, nl) = (inp.load_a(a), s.nl.of(a));
            let got = form.eval(&inp, &density::Params {}, &s.bnd, &ai, nl);
            let twin = handwritten::density::eval_all::<K, D>(&inp, &s.bnd, &ai, nl);
            if eff.cullen_dehnen {
                let rel = (got.ddivv_dt - twin.ddivv_dt).abs() / ddivv_scale::<D>(&twin);
                assert!(rel <= TOL, "{what}: particle {a} ddivv_dt off by {rel:e} of its terms");
            } else {
                assert_eq!(got.ddivv_dt, 0.0, "{what}: ddivv_dt is off");
            }
            let gb_scale = grad_b_scale::<K>(&s, a, &twin);
            for c in 0..9 {
                if eff.field_gradient {
                    st.record(&what, a, "grad_b", got.grad_b[c], twin.grad_b[c], gb_scale[c]);
                } else {
                    assert_eq!(got.grad_b[c], 0.0, "{what}: grad_b is off");
                }
            }
            let sc = density_scale::<K>(&s, a, &got);
            let (g, h) = (density_flat(&got), density_flat(&twin));
            for c in 0..7 {
                let on = match c {
                    3 => eff.velocity_divergence,
                    4..=6 => eff.velocity_curl,
                    _ => true,
                };
                if on {
                    st.record(&what, a, DENSITY_NAMES[c], g[c], h[c], sc[c]);
                } else {
                    assert_eq!(g[c], 0.0, "{what}: {} is off", DENSITY_NAMES[c]);
                }
            }
        }
        st.assert_ok(&what);
        compared += st.compared;
    }
    compared
}

fn every_kernel<const D: usize>(seed: u64) -> usize {
    force_every::<M4, D>(seed)
        + force_every::<M6, D>(seed + 1)
        + force_every::<WendlandC2, D>(seed + 2)
        + force_every::<WendlandC4, D>(seed + 3)
        + density_every::<M4, D>(seed + 4)
        + density_every::<M6, D>(seed + 5)
        + density_every::<WendlandC2, D>(seed + 6)
        + density_every::<WendlandC4, D>(seed + 7)
}

#[test]
fn every_combination_runs_in_1d() {
    assert!(every_kernel::<1>(100) > 0);
}

#[test]
fn every_combination_runs_in_2d() {
    assert!(every_kernel::<2>(200) > 0);
}

#[test]
fn every_combination_runs_in_3d() {
    assert!(every_kernel::<3>(300) > 0);
}

/// The tables hold only valid, distinct entries, and a table entry is what runs.
#[test]
fn the_tables_name_valid_distinct_variants_that_run() {
    for (i, (k, d, e, who)) in variants::FORCE_TABLE.iter().enumerate() {
        e.validate().unwrap_or_else(|x| panic!("{who}: {}", x.0));
        assert!(
            variants::FORCE_TABLE[..i]
                .iter()
                .all(|(k2, d2, e2, _)| (k2, d2, e2) != (k, d, e)),
            "{who}: listed twice"
        );
        assert!(variants::force_form(*k, *d, e).unwrap().is_specialised(), "{who}");
    }
    for (k, d, e, who) in variants::DENSITY_TABLE {
        assert!(variants::density_form(*k, *d, e).unwrap().is_specialised(), "{who}");
    }
    // a combination no table lists runs the general variant
    let odd = force::Effects {
        viscosity: true,
        ..force::Effects::NONE
    };
    assert!(!variants::force_form(KernelKind::M6, 1, &odd).unwrap().is_specialised());
}
