//! Twin tests: the generated fused loops (`ops::density`, `ops::force`, through the variants
//! the solver compiles, `spmhd::variants`) against the hand-written twins (`spmhd-twins`), on random,
//! disordered particle sets in 1D, 2D and 3D with non-uniform h, in open and periodic boxes.
//!
//! **Tolerance.** For every particle and every output component c we require
//! `|gen_c - hand_c| <= 1e-12 * S_c`, where S_c is the sum over the particle's pairs of the
//! magnitudes of the pair terms that make up output c, computed here by an absolute-value
//! version of each accumulation (every factor replaced by its magnitude, every kernel-gradient
//! component by F |r̂_k|), then carried through the post-loop operations (the post terms add
//! their own magnitudes, e.g. |f_borve B_a,k| S_{div B sym} for dv/dt and |P_a/ρ_a²| S_{dρ/dt}
//! for du/dt). For the density loop, ρ and ∂ρ/∂h are outputs rather than inputs, so their
//! scales are propagated to first order into Ω, ∇·v and ∇×v. Two independent summation orders
//! of the same terms differ by at most ~N_nb ε S_c, i.e. ~1e-14 S_c here, so 1e-12 leaves a
//! margin of ~100 while still resolving a 1e-7 relative change in a single neighbour's field
//! (the negative controls check exactly that). For the resistive signal speed the scale uses
//! |v_ab| (an upper bound of |v_ab × r̂|), so that a nearly radial v_ab cannot make S_c
//! vanish while the rounding of v_sig,B does not.
//!
//! Components that are structurally zero (e.g. the MHD outputs in the hydro variant, or
//! ∂_j B_i for j >= D) have S_c = 0 and must agree exactly.
// particle and component indices address several parallel arrays at once
#![allow(clippy::needless_range_loop)]

use spmhd::kernels::{KernelKind, WendlandC2, WendlandC4, M4, M6};
use spmhd::ops::{density, force};
use spmhd::rt::{Kernel, LaneIsa};
use spmhd::variants;
use spmhd_twins as handwritten;

mod support;
use support::*;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    FullMhd,
    Hydro,
}

impl Mode {
    /// The effects the twin of this mode computes.
    fn effects(self) -> force::Effects {
        match self {
            Mode::FullMhd => handwritten::force::full_mhd_effects(),
            Mode::Hydro => handwritten::force::hydro_effects(),
        }
    }
}

/// Compare the generated density loop (div v and curl v on) with the twin on every particle.
fn compare_density<K: Kernel, const D: usize>(s: &Set, gen: &[density::Out], what: &str) -> Stats {
    let inp = s.density_inputs();
    let mut st = Stats::default();
    for a in 0..s.n() {
        let ai = inp.load_a(a);
        let hand = handwritten::density::eval::<K, D>(&inp, &s.bnd, &ai, s.nl.of(a));
        let sc = density_scale::<K>(s, a, &gen[a]);
        let (g, h) = (density_flat(&gen[a]), density_flat(&hand));
        for c in 0..7 {
            st.record(what, a, DENSITY_NAMES[c], g[c], h[c], sc[c]);
        }
    }
    st
}

/// The density loop in the form the solver runs (`variants::density_form`).
fn gen_density<K: Kernel, const D: usize>(s: &Set) -> Vec<density::Out> {
    let eff = handwritten::density::effects();
    gen_density_with(
        s,
        variants::density_form(kind::<K>(), D, &eff).expect("density variant"),
    )
}

fn gen_density_with(s: &Set, f: density::Form) -> Vec<density::Out> {
    let inp = s.density_inputs();
    (0..s.n())
        .map(|a| f.eval(&inp, &density::Params {}, &s.bnd, &inp.load_a(a), s.nl.of(a)))
        .collect()
}

fn compare_force<K: Kernel, const D: usize>(s: &Set, gen: &[force::Out], mode: Mode, what: &str) -> Stats {
    let inp = s.force_inputs();
    let mut st = Stats::default();
    for a in 0..s.n() {
        let ai = inp.load_a(a);
        let hand = match mode {
            Mode::FullMhd => handwritten::force::eval_full_mhd::<K, D>(&inp, &s.par, &s.bnd, &ai, s.nl.of(a)),
            Mode::Hydro => handwritten::force::eval_hydro::<K, D>(&inp, &s.par, &s.bnd, &ai, s.nl.of(a)),
        };
        let sc = force_scale::<K>(s, a, &mode.effects());
        let (g, h) = (force_flat(&gen[a]), force_flat(&hand));
        for c in 0..NF {
            st.record(what, a, FORCE_NAMES[c], g[c], h[c], sc[c]);
        }
    }
    st
}

/// The force loop's scalar form that the solver has for these effects (specialised in 2D and
/// 3D, where the benchmarks time it; general in 1D).
fn gen_force<K: Kernel, const D: usize>(s: &Set, mode: Mode) -> Vec<force::Out> {
    let f = variants::force_form_in(kind::<K>(), D, &mode.effects(), None).expect("force variant");
    assert_eq!(f.is_specialised(), D > 1, "{mode:?} in {D}D: variants::FORCE_TABLE");
    let inp = s.force_inputs();
    (0..s.n())
        .map(|a| f.eval(&inp, &s.par, &s.bnd, &inp.load_a(a), s.nl.of(a)))
        .collect()
}

/// Every output the configuration computes must be non-trivial somewhere (so the comparison
/// is not vacuous), and every output it does not compute must be exactly zero.
fn check_coverage(s: &Set, gen: &[force::Out], mode: Mode, what: &str) {
    let d = s.dim;
    for c in 0..NF {
        let any = gen.iter().any(|o| force_flat(o)[c] != 0.0);
        let structural_zero = match mode {
            // no MHD outputs; no magnetic stress, so the pressure and viscous forces lie along
            // r-hat (in D dims)
            Mode::Hydro => (I_DIVBSYM..I_DRHODT).contains(&c) || (c < I_DVDT + 3 && c >= d),
            // d_j B_i with j >= D has no gradient component; (curl B)_i needs a gradient
            // component other than i (so curl_b.x vanishes in 1D)
            Mode::FullMhd => {
                ((I_GRADB..I_GRADB + 9).contains(&c) && (c - I_GRADB) % 3 >= d)
                    || ((I_CURLB..I_CURLB + 3).contains(&c) && (0..d).all(|j| j == c - I_CURLB))
            }
        };
        assert_eq!(
            any, !structural_zero,
            "{what}: output {} nonzero = {any}",
            FORCE_NAMES[c]
        );
    }
}

const N1: usize = 300;
const N2: usize = 1024; // 32^2
const N3: usize = 1728; // 12^3

fn n_for(d: usize) -> usize {
    [0, N1, N2, N3][d]
}

fn density_case<K: Kernel, const D: usize>(periodic: bool, seed: u64) -> usize {
    let s = make_set::<K, D>(n_for(D), periodic, seed);
    let gen = gen_density::<K, D>(&s);
    let what = format!(
        "density {} {}D {}",
        K::NAME,
        D,
        if s.periodic { "periodic" } else { "open" }
    );
    let st = compare_density::<K, D>(&s, &gen, &what);
    st.assert_ok(&what);
    st.compared
}

fn force_case<K: Kernel, const D: usize>(mode: Mode, periodic: bool, seed: u64) -> usize {
    let s = make_set::<K, D>(n_for(D), periodic, seed);
    let gen = gen_force::<K, D>(&s, mode);
    let what = format!(
        "force {mode:?} {} {}D {}",
        K::NAME,
        D,
        if s.periodic { "periodic" } else { "open" }
    );
    check_coverage(&s, &gen, mode, &what);
    let st = compare_force::<K, D>(&s, &gen, mode, &what);
    st.assert_ok(&what);
    st.compared
}

/// The lane form of the force loop (`select_lanes`, given as `lanes`) against its scalar
/// form (`select`): the same terms summed in another order, so within the twins' tolerance.
fn lanes_case<K: Kernel, const D: usize>(mode: Mode, periodic: bool, seed: u64, lanes: LaneForm) -> usize {
    let s = make_set::<K, D>(n_for(D), periodic, seed);
    let scalar = gen_force::<K, D>(&s, mode);
    let f = lanes(&mode.effects()).expect("force variant");
    assert!(f.lanes().is_some(), "a lane form");
    let inp = s.force_inputs();
    let what = format!(
        "force {mode:?} {} {D}D periodic={periodic}: lane form against scalar form",
        K::NAME
    );
    let mut st = Stats::default();
    for a in 0..s.n() {
        let lanes = f.eval(&inp, &s.par, &s.bnd, &inp.load_a(a), s.nl.of(a));
        let sc = force_scale::<K>(&s, a, &mode.effects());
        let (g, h) = (force_flat(&lanes), force_flat(&scalar[a]));
        for c in 0..NF {
            st.record(&what, a, FORCE_NAMES[c], g[c], h[c], sc[c]);
        }
    }
    st.assert_ok(&what);
    st.compared
}

/// Every kernel, open and periodic, in dimension D.
fn all_kernels(f: &dyn Fn(bool, u64, usize) -> usize) -> usize {
    let mut n = 0;
    for (i, periodic) in [false, true].into_iter().enumerate() {
        for k in 0..4 {
            n += f(periodic, 100 + 10 * k as u64 + i as u64, k);
        }
    }
    n
}

fn density_kernel<const D: usize>(periodic: bool, seed: u64, k: usize) -> usize {
    match k {
        0 => density_case::<M4, D>(periodic, seed),
        1 => density_case::<M6, D>(periodic, seed),
        2 => density_case::<WendlandC2, D>(periodic, seed),
        _ => density_case::<WendlandC4, D>(periodic, seed),
    }
}

fn force_kernel<const D: usize>(mode: Mode, periodic: bool, seed: u64, k: usize) -> usize {
    match k {
        0 => force_case::<M4, D>(mode, periodic, seed),
        1 => force_case::<M6, D>(mode, periodic, seed),
        2 => force_case::<WendlandC2, D>(mode, periodic, seed),
        _ => force_case::<WendlandC4, D>(mode, periodic, seed),
    }
}

// ---------------------------------------------------------------------------------------------
// the tests

#[test]
fn density_m4_1d() {
    density_case::<M4, 1>(false, 1);
    density_case::<M4, 1>(true, 2);
}

#[test]
fn density_m4_2d() {
    density_case::<M4, 2>(false, 3);
    density_case::<M4, 2>(true, 4);
    density_scalar_form::<2>();
}

#[test]
fn density_m4_3d() {
    density_case::<M4, 3>(false, 5);
    density_case::<M4, 3>(true, 6);
    density_scalar_form::<3>();
}

/// For M4 in 2D and 3D the solver runs the lane form (`variants::density_form`, which
/// `density_case` checks); the scalar form against the twin too.
fn density_scalar_form<const D: usize>() {
    let eff = handwritten::density::effects();
    let scalar = variants::density_form_in(KernelKind::M4, D, &eff, None).expect("density variant");
    for (periodic, seed) in [(false, 7), (true, 8)] {
        let s = make_set::<M4, D>(n_for(D), periodic, seed);
        let what = format!("density M4 {D}D scalar form, periodic={periodic}");
        let st = compare_density::<M4, D>(&s, &gen_density_with(&s, scalar), &what);
        st.assert_ok(&what);
        assert!(st.compared > 0);
    }
}

#[test]
fn density_all_kernels_1d_2d_3d() {
    let n = all_kernels(&density_kernel::<1>) + all_kernels(&density_kernel::<2>) + all_kernels(&density_kernel::<3>);
    eprintln!("density, all kernels: {n} comparisons");
}

#[test]
fn force_full_mhd_m4_1d() {
    force_case::<M4, 1>(Mode::FullMhd, false, 11);
    force_case::<M4, 1>(Mode::FullMhd, true, 12);
}

#[test]
fn force_full_mhd_m4_2d() {
    force_case::<M4, 2>(Mode::FullMhd, false, 13);
    force_case::<M4, 2>(Mode::FullMhd, true, 14);
}

#[test]
fn force_full_mhd_m4_3d() {
    force_case::<M4, 3>(Mode::FullMhd, false, 15);
    force_case::<M4, 3>(Mode::FullMhd, true, 16);
}

#[test]
fn force_full_mhd_all_kernels_1d_2d_3d() {
    let f1 = |p: bool, s: u64, k: usize| force_kernel::<1>(Mode::FullMhd, p, s, k);
    let f2 = |p: bool, s: u64, k: usize| force_kernel::<2>(Mode::FullMhd, p, s, k);
    let f3 = |p: bool, s: u64, k: usize| force_kernel::<3>(Mode::FullMhd, p, s, k);
    let n = all_kernels(&f1) + all_kernels(&f2) + all_kernels(&f3);
    eprintln!("force full MHD, all kernels: {n} comparisons");
}

#[test]
fn force_hydro_m4_1d() {
    force_case::<M4, 1>(Mode::Hydro, false, 21);
    force_case::<M4, 1>(Mode::Hydro, true, 22);
}

#[test]
fn force_hydro_m4_2d() {
    force_case::<M4, 2>(Mode::Hydro, false, 23);
    force_case::<M4, 2>(Mode::Hydro, true, 24);
}

#[test]
fn force_hydro_m4_3d() {
    force_case::<M4, 3>(Mode::Hydro, false, 25);
    force_case::<M4, 3>(Mode::Hydro, true, 26);
}

#[test]
fn force_hydro_all_kernels_1d_2d_3d() {
    let f1 = |p: bool, s: u64, k: usize| force_kernel::<1>(Mode::Hydro, p, s, k);
    let f2 = |p: bool, s: u64, k: usize| force_kernel::<2>(Mode::Hydro, p, s, k);
    let f3 = |p: bool, s: u64, k: usize| force_kernel::<3>(Mode::Hydro, p, s, k);
    let n = all_kernels(&f1) + all_kernels(&f2) + all_kernels(&f3);
    eprintln!("force hydro, all kernels: {n} comparisons");
}

/// The parallel `run` helpers of the twins give exactly the per-particle twins, and agree
/// with the generated `run` within the tolerance.
#[test]
fn run_helpers_match() {
    let s = make_set::<M4, 3>(N3, true, 31);
    let n = s.n();

    let inp = s.density_inputs();
    let mut hand = vec![density::Out::default(); n];
    handwritten::density::run::<M4, 3>(&inp, &s.bnd, &s.nl, &mut hand).unwrap();
    let mut gen = vec![density::Out::default(); n];
    let eff = handwritten::density::effects();
    let dens = variants::density_form(KernelKind::M4, 3, &eff).unwrap();
    density::run_with(&dens, &inp, &density::Params {}, &s.bnd, &s.nl, &mut gen).unwrap();
    for a in 0..n {
        let one = handwritten::density::eval::<M4, 3>(&inp, &s.bnd, &inp.load_a(a), s.nl.of(a));
        assert_eq!(hand[a], one, "density run vs eval, particle {a}");
    }
    compare_density::<M4, 3>(&s, &gen, "density run").assert_ok("density run");

    let inp = s.force_inputs();
    for mode in [Mode::FullMhd, Mode::Hydro] {
        let mut hand = vec![force::Out::default(); n];
        match mode {
            Mode::FullMhd => handwritten::force::run_full_mhd::<M4, 3>(&inp, &s.par, &s.bnd, &s.nl, &mut hand),
            Mode::Hydro => handwritten::force::run_hydro::<M4, 3>(&inp, &s.par, &s.bnd, &s.nl, &mut hand),
        }
        .unwrap();
        let mut gen = vec![force::Out::default(); n];
        let f = variants::force_form_in(KernelKind::M4, 3, &mode.effects(), None).unwrap();
        force::run_with(&f, &inp, &s.par, &s.bnd, &s.nl, &mut gen).unwrap();
        for a in 0..n {
            let ai = inp.load_a(a);
            let one = match mode {
                Mode::FullMhd => handwritten::force::eval_full_mhd::<M4, 3>(&inp, &s.par, &s.bnd, &ai, s.nl.of(a)),
                Mode::Hydro => handwritten::force::eval_hydro::<M4, 3>(&inp, &s.par, &s.bnd, &ai, s.nl.of(a)),
            };
            assert_eq!(hand[a], one, "force {mode:?} run vs eval, particle {a}");
        }
        let what = format!("force {mode:?} run");
        compare_force::<M4, 3>(&s, &gen, mode, &what).assert_ok(&what);
    }

    // the helpers refuse mismatched lengths
    let mut short = vec![force::Out::default(); n - 1];
    assert!(handwritten::force::run_hydro::<M4, 3>(&inp, &s.par, &s.bnd, &s.nl, &mut short).is_err());
}

/// Pick a particle and one of its neighbours inside R h_a (so that it contributes through
/// both kernel gradients).
fn pick_pair(s: &Set) -> (usize, usize) {
    for a in 0..s.n() {
        for &j in s.nl.of(a) {
            let b = j as usize;
            let (_, r2) = s.sep(a, b);
            let q = r2.sqrt() / s.h[a];
            if q > 0.5 && q < 1.5 {
                return (a, b);
            }
        }
    }
    unreachable!()
}

/// Negative control for the density loop: a 1e-7 relative change of one neighbour's velocity
/// moves the generated ∇·v and ∇×v of particle a beyond the tolerance, so the twin test would
/// catch an error of that size in a single pair term.
#[test]
fn negative_control_density() {
    let s = make_set::<M4, 3>(N3, false, 41);
    let (a, b) = pick_pair(&s);
    let mut t = s.clone();
    for k in 0..3 {
        t.v[b][k] *= 1.0 + 1e-7;
    }
    let gen = gen_density::<M4, 3>(&t);
    // the twin on the unperturbed set against the generated code on the perturbed one
    let st = compare_density::<M4, 3>(&s, &gen, "density, perturbed v[b]");
    eprintln!("{} failures, e.g. {:?}", st.failures.len(), st.failures.first());
    assert!(
        st.failures.iter().any(|f| f.contains(&format!("particle {a} div_v"))),
        "div_v of {a} not caught"
    );
    assert!(st.failures.iter().all(|f| f.contains("div_v") || f.contains("curl_v")));
    // and the unperturbed comparison passes
    compare_density::<M4, 3>(&s, &gen_density::<M4, 3>(&s), "density").assert_ok("density (control)");
}

/// Negative control for the force loop: a 1e-7 relative change of one neighbour's ψ moves the
/// generated d(B/ρ)/dt of particle a beyond the tolerance, and a 1e-7 change of one
/// neighbour's α_B (which enters only the resistivity pair term) does too.
#[test]
fn negative_control_force() {
    let s = make_set::<M4, 3>(N3, true, 42);
    let (a, b) = pick_pair(&s);
    for field in ["psi", "alpha_b"] {
        let mut t = s.clone();
        match field {
            "psi" => t.psi[b] *= 1.0 + 1e-7,
            _ => t.alpha_b[b] *= 1.0 + 1e-7,
        }
        let gen = gen_force::<M4, 3>(&t, Mode::FullMhd);
        let what = format!("force, perturbed {field}[b]");
        let st = compare_force::<M4, 3>(&s, &gen, Mode::FullMhd, &what);
        eprintln!("{what}: {} failures, e.g. {:?}", st.failures.len(), st.failures.first());
        assert!(
            st.failures.iter().any(|f| f.contains(&format!("particle {a} dbevol"))),
            "{what}: dbevol of {a} not caught"
        );
    }
    let gen = gen_force::<M4, 3>(&s, Mode::FullMhd);
    compare_force::<M4, 3>(&s, &gen, Mode::FullMhd, "force").assert_ok("force (control)");
}

type LaneForm = fn(&force::Effects) -> Result<force::Form, spmhd::rt::EffectError>;

/// The lane forms the solver compiled for M4 (`spmhd::variants`), which it runs in 2D and 3D.
#[test]
fn force_lane_form_equals_scalar_form_2d_3d() {
    let solver_2d: LaneForm = |e| variants::force_form_in(KernelKind::M4, 2, e, Some(LaneIsa::best()));
    let solver_3d: LaneForm = |e| variants::force_form_in(KernelKind::M4, 3, e, Some(LaneIsa::best()));
    let mut n = 0;
    for mode in [Mode::FullMhd, Mode::Hydro] {
        for periodic in [false, true] {
            n += lanes_case::<M4, 2>(mode, periodic, 8, solver_2d);
            n += lanes_case::<M4, 3>(mode, periodic, 9, solver_3d);
        }
    }
    assert!(n > 0);
}

/// The other kernels' lane forms (3D, AVX2: `variants::lanes_compiled`) against their scalar
/// forms, where this CPU has AVX2. `force_case` checks the form the solver runs against the
/// twin; this checks it against the scalar form, per component.
#[test]
fn force_lane_form_equals_scalar_form_other_kernels_3d() {
    if !LaneIsa::Avx2.available() {
        eprintln!("this CPU has no AVX2: the other kernels' lane forms are not run here");
        return;
    }
    let m6: LaneForm = |e| variants::force_form_in(KernelKind::M6, 3, e, Some(LaneIsa::Avx2));
    let c2: LaneForm = |e| variants::force_form_in(KernelKind::WendlandC2, 3, e, Some(LaneIsa::Avx2));
    let c4: LaneForm = |e| variants::force_form_in(KernelKind::WendlandC4, 3, e, Some(LaneIsa::Avx2));
    let mut n = 0;
    for mode in [Mode::FullMhd, Mode::Hydro] {
        n += lanes_case::<M6, 3>(mode, true, 11, m6);
        n += lanes_case::<WendlandC2, 3>(mode, false, 12, c2);
        n += lanes_case::<WendlandC4, 3>(mode, true, 13, c4);
    }
    assert!(n > 0);
    // and the solver runs them: the widest compiled set is AVX2 for these, whatever the CPU has
    for k in [KernelKind::M6, KernelKind::WendlandC2, KernelKind::WendlandC4] {
        assert_eq!(variants::lane_isa(k, 3), Some(LaneIsa::Avx2), "{k:?} in 3D");
        assert_eq!(variants::lane_isa(k, 2), None, "{k:?} in 2D runs the scalar form");
    }
}

/// The lane forms the solver runs (force and density, M4, 2D and 3D) give the same bits in
/// every instruction set this CPU has as in the baseline one: the solver picks the widest at
/// run time, and a scene must not change its bits with the machine it runs on.
#[test]
fn lane_forms_same_bits_in_every_instruction_set() {
    let compared = same_bits_across_isas::<2>(31) + same_bits_across_isas::<3>(21);
    if !LaneIsa::Avx2.available() {
        eprintln!("this CPU has only the baseline instruction set: nothing to compare");
    } else {
        assert!(compared > 0);
    }
    // the lane form is compiled only where the solver runs it; elsewhere a clear error
    let err = variants::force_form_in(KernelKind::M6, 3, &Mode::FullMhd.effects(), Some(LaneIsa::Baseline))
        .err()
        .expect("M6 refused");
    assert!(
        err.0.contains("not compiled for `M6` in 3D") && err.0.contains("lanes_compiled"),
        "{}",
        err.0
    );
}

/// Every output of both lane-form loops, in every specialised variant, in each wider instruction set
/// against the baseline, bit for bit; the number of values compared.
fn same_bits_across_isas<const D: usize>(seed: u64) -> usize {
    let wider = || {
        LaneIsa::ALL
            .into_iter()
            .filter(|i| i.available() && *i != LaneIsa::Baseline)
    };
    let assert_same = |what: &str, a: usize, names: &[&str], w: &[f64], b: &[f64], isa: LaneIsa| {
        for c in 0..w.len() {
            assert_eq!(
                w[c].to_bits(),
                b[c].to_bits(),
                "{what} {D}D, particle {a}, {}: {} gives {:e}, the baseline {:e}",
                names[c],
                isa.name(),
                w[c],
                b[c]
            );
        }
        w.len()
    };
    let mut compared = 0;
    for periodic in [false, true] {
        let s = make_set::<M4, D>(n_for(D), periodic, seed);
        // every valid set of effects (each variant is compiled on its own for each set), on
        // every particle for the two main ones and on a sample of 64 for the others
        let inp = s.force_inputs();
        let mut variants_seen = 0;
        // every specialised variant (each is compiled on its own for each set); the general
        // variant has its lane form in AVX2 alone, and `every_variant.rs` holds it to the
        // specialised ones' bits
        let table = variants::FORCE_TABLE
            .iter()
            .filter(|(k, d, _, _)| *k == KernelKind::M4 && *d == D);
        for (_, _, eff, _) in table {
            let eff = *eff;
            let base = variants::force_form_in(KernelKind::M4, D, &eff, Some(LaneIsa::Baseline)).expect("lane form");
            variants_seen += 1;
            let main = eff == Mode::FullMhd.effects() || eff == Mode::Hydro.effects();
            let step = if main { 1 } else { s.n().div_ceil(64) };
            for isa in wider() {
                let f = variants::force_form_in(KernelKind::M4, D, &eff, Some(isa)).expect("lane form");
                for a in (0..s.n()).step_by(step) {
                    let (ai, nl) = (inp.load_a(a), s.nl.of(a));
                    let (w, b) = (
                        f.eval(&inp, &s.par, &s.bnd, &ai, nl),
                        base.eval(&inp, &s.par, &s.bnd, &ai, nl),
                    );
                    let what = format!("force {:?} periodic={periodic}", eff.enabled());
                    compared += assert_same(&what, a, &FORCE_NAMES, &force_flat(&w), &force_flat(&b), isa);
                }
            }
        }
        assert!(variants_seen >= 3, "only {variants_seen} force variants found");
        let inp = s.density_inputs();
        for (_, _, eff, _) in variants::DENSITY_TABLE
            .iter()
            .filter(|(k, d, _, _)| *k == KernelKind::M4 && *d == D)
        {
            let (velocity_divergence, velocity_curl) = (eff.velocity_divergence, eff.velocity_curl);
            let eval = |isa| variants::density_form_in(KernelKind::M4, D, eff, Some(isa)).expect("lane form");
            let base = eval(LaneIsa::Baseline);
            for isa in wider() {
                let f = eval(isa);
                for a in 0..s.n() {
                    let (ai, nl, par) = (inp.load_a(a), s.nl.of(a), density::Params {});
                    let (w, b) = (
                        f.eval(&inp, &par, &s.bnd, &ai, nl),
                        base.eval(&inp, &par, &s.bnd, &ai, nl),
                    );
                    let what =
                        format!("density div_v={velocity_divergence} curl_v={velocity_curl} periodic={periodic}");
                    compared += assert_same(&what, a, &DENSITY_NAMES, &density_flat(&w), &density_flat(&b), isa);
                }
            }
        }
    }
    compared
}

/// The density loop with the Cullen-Dehnen switch's sums (R, S_v, S_a), D(div v)/Dt and
/// grad B against its twin, every kernel, 1D to 3D, open and periodic. The sums are compared as the
/// other outputs are (1e-12 of the sum of their terms' magnitudes); D(div v)/Dt is a product
/// of those sums with R's inverse, whose rounding the inverse amplifies by R's condition
/// number, so it is compared against `CD_TOL` of the magnitudes of its two traces' terms
/// (-tr(S_a R^-1) and tr[(S_v R^-1)^2], term by term).
#[test]
fn density_cullen_dehnen_and_grad_b_all_kernels_1d_2d_3d() {
    fn case<K: Kernel, const D: usize>(periodic: bool, seed: u64) -> f64 {
        let s = make_set::<K, D>(n_for(D), periodic, seed);
        let eff = handwritten::density::all_effects();
        let form = variants::density_form(kind::<K>(), D, &eff).expect("density variant");
        let inp = s.density_inputs();
        let what = format!("density Cullen-Dehnen {} {D}D periodic={periodic}", K::NAME);
        let mut st = Stats::default();
        let mut worst = 0.0f64;
        for a in 0..s.n() {
            let ai = inp.load_a(a);
            let nl = s.nl.of(a);
            let g = form.eval(&inp, &density::Params {}, &s.bnd, &ai, nl);
            let h = handwritten::density::eval_all::<K, D>(&inp, &s.bnd, &ai, nl);
            // the sums' scales: the same sums of magnitudes
            let mut sc = [[0.0f64; 9]; 4];
            let hh = s.h[a];
            for &j in nl {
                let b = j as usize;
                let (dx, r2) = s.sep(a, b);
                if r2 >= (K::RADIUS * hh).powi(2) {
                    continue;
                }
                let r = r2.sqrt();
                let f = (K::norm(D) / hh.powi(D as i32 + 1) * K::w_dw(r / hh, D).1).abs() * s.m[b];
                for i in 0..3 {
                    for k in 0..D {
                        let gk = f * dx[k].abs() / r;
                        sc[0][3 * i + k] += dx[i].abs() * gk;
                        sc[1][3 * i + k] += (s.v[a][i] - s.v[b][i]).abs() * gk;
                        sc[2][3 * i + k] += (s.acc[a][i] - s.acc[b][i]).abs() * gk;
                        sc[3][3 * i + k] += (s.b[a][i] - s.b[b][i]).abs() * gk / (h.omega * h.rho);
                    }
                }
            }
            for (t, (gt, ht)) in [
                (&g.rmatrix, &h.rmatrix),
                (&g.dv_sum, &h.dv_sum),
                (&g.da_sum, &h.da_sum),
                (&g.grad_b, &h.grad_b),
            ]
            .into_iter()
            .enumerate()
            {
                for c in 0..9 {
                    st.record(
                        &what,
                        a,
                        ["rmatrix", "dv_sum", "da_sum", "grad_b"][t],
                        gt[c],
                        ht[c],
                        sc[t][c],
                    );
                }
            }
            // D(div v)/Dt against the magnitudes of its traces' terms
            let scale = ddivv_scale::<D>(&h);
            let rel = (g.ddivv_dt - h.ddivv_dt).abs() / scale;
            assert!(
                g.ddivv_dt.is_finite() && rel <= CD_TOL,
                "{what}: particle {a} ddivv_dt: generated {:e} hand {:e}, {rel:e} of the terms' {scale:e}",
                g.ddivv_dt,
                h.ddivv_dt
            );
            worst = worst.max(rel);
        }
        st.assert_ok(&what);
        worst
    }
    // measured: 1.3e-14 of the terms at most on these sets (8.8e-12 of the value itself,
    // which the traces' terms can nearly cancel to); the other outputs' bound holds it
    const CD_TOL: f64 = TOL;
    let mut worst = 0.0f64;
    for (periodic, seed) in [(false, 61), (true, 62)] {
        worst = worst.max(case::<M4, 1>(periodic, seed));
        worst = worst.max(case::<M4, 2>(periodic, seed));
        worst = worst.max(case::<M4, 3>(periodic, seed));
        worst = worst.max(case::<M6, 2>(periodic, seed));
        worst = worst.max(case::<WendlandC2, 3>(periodic, seed));
        worst = worst.max(case::<WendlandC4, 3>(periodic, seed));
    }
    eprintln!("D(div v)/Dt: largest difference {worst:e} of its terms' magnitudes");
}
