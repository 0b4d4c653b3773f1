//! Instruction counts of the generated scalar kernels against their hand-written twins, for
//! hosts whose timings are too noisy to rank two loops that differ by a few per cent. Each
//! kernel runs once over the same particles and list, one particle at a time through a
//! function pointer (as the solver calls it), from `pass_full_mhd`, `pass_hydro` or
//! `pass_density`, so that callgrind gives each kernel's instructions as a callee of one of
//! those. Not part of the test command.
//!
//!     cargo build --release -p spmhd-examples --example twin_counts
//!     valgrind --tool=callgrind --demangle=no --callgrind-out-file=tc.out \
//!         target/release/examples/twin_counts [--kernel M4|M6|WendlandC2|WendlandC4]
//!     callgrind_annotate --inclusive=yes --tree=calling tc.out | grep -A8 '\*.*twin_counts.*pass'
//!
//! `--kernel` (default M4) runs the same problems with another smoothing kernel, at hfact
//! 1.2: every kernel's specialised scalar forms against their twins (the solver runs them
//! where no lane form is compiled for the CPU: `variants::lane_isa`).
//!
//! `--demangle=no` keeps the kernels apart: demangled, every variant of the generated loop has
//! the same name. Under each `pass_*`, the callees' call counts tell the dimension (18,944
//! particles in 2D, 27,648 in 3D); the twins are named (`handwritten`; the density twin is
//! the closure called through `FnOnce::call_once`). Without valgrind the program only checks that each generated
//! kernel and its twin agree to 1e-9 of the largest output magnitude (a coarse check; the
//! twin tests are the precise one), and that neither gives a NaN or infinity the other lacks.
use spmhd::kernels::{KernelKind, M4};
use spmhd::neighbours::{filter_max_h, CellGrid, PairRule};
use spmhd::ops::{density, force};
use spmhd::rt::{Boundary, Kernel, NeighbourList};
use spmhd::setups::problems;
use spmhd_twins as handwritten;

/// The inputs one kernel pass needs.
struct Case<'a> {
    force_in: force::Inputs<'a>,
    density_in: density::Inputs<'a>,
    bnd: &'a Boundary,
    /// every pair within R max(h_a, h_b): the force loop's pairs
    force_list: NeighbourList,
    /// every pair within R h_a: the density loop's pairs
    own_list: NeighbourList,
}

/// One particle of a force kernel, generated (`force::Form::eval`) or hand-written.
type ForceFn<'f> = &'f dyn Fn(&force::Inputs, &force::Params, &Boundary, &force::A, &[u32]) -> force::Out;
/// One particle of a density kernel.
type DensityFn<'f> = &'f dyn Fn(&density::Inputs, &Boundary, &density::A, &[u32]) -> density::Out;

/// One force kernel over every particle.
#[inline(always)]
fn pass(f: ForceFn, c: &Case, par: &force::Params, out: &mut [force::Out]) {
    for (a, o) in out.iter_mut().enumerate() {
        *o = f(&c.force_in, par, c.bnd, &c.force_in.load_a(a), c.force_list.of(a));
    }
}

/// `pass` of the full-MHD pair, never inlined: callgrind shows its two kernels as callees.
/// (The `black_box` makes its code differ from `pass_hydro`'s, which the compiler would
/// otherwise merge into one function.)
#[inline(never)]
fn pass_full_mhd(f: ForceFn, c: &Case, par: &force::Params, out: &mut [force::Out]) {
    std::hint::black_box(1u8);
    pass(f, c, par, out)
}

/// `pass` of the hydro pair (its own function, for the same reason).
#[inline(never)]
fn pass_hydro(f: ForceFn, c: &Case, par: &force::Params, out: &mut [force::Out]) {
    std::hint::black_box(2u8);
    pass(f, c, par, out)
}

/// One density kernel over every particle (its own `pass`, for the same reason).
#[inline(never)]
fn pass_density(f: DensityFn, c: &Case, out: &mut [density::Out]) {
    for (a, o) in out.iter_mut().enumerate() {
        *o = f(&c.density_in, c.bnd, &c.density_in.load_a(a), c.own_list.of(a));
    }
}

/// The largest difference between two runs' outputs (a row of values per particle), over the
/// largest finite magnitude among them all. A coarse check: an output that is zero but for
/// rounding (dρ/dt in the divergence-free Orszag-Tang start) cannot be measured against its
/// own size; the twin tests, which scale each value by its own error bound, are the precise
/// one. A non-finite value in either, unless both have the same bits, counts as infinitely far.
fn max_rel_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let scale = a
        .iter()
        .flatten()
        .map(|v| v.abs())
        .filter(|v| v.is_finite())
        .fold(f64::MIN_POSITIVE, f64::max);
    let mut worst = 0.0f64;
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.len(), y.len(), "rows of different lengths");
        for (&x, &y) in x.iter().zip(y) {
            let d = if x.to_bits() == y.to_bits() {
                0.0
            } else if !(x.is_finite() && y.is_finite()) {
                f64::INFINITY
            } else {
                (x - y).abs() / scale
            };
            worst = worst.max(d);
        }
    }
    worst
}

/// Every output of the force loop, one value per component: dvdt, dbevol, grad_b, curl_b,
/// then div_b_sym, div_b, drhodt, dudt, vsig_max.
fn force_values(o: &force::Out) -> Vec<f64> {
    let scalars = [o.div_b_sym, o.div_b, o.drhodt, o.dudt, o.vsig_max];
    (o.dvdt
        .iter()
        .chain(&o.dbevol)
        .chain(&o.grad_b)
        .chain(&o.curl_b)
        .chain(&scalars))
    .copied()
    .collect()
}

/// Every output of the density loop, one value per component: rho, drhodh, omega, div_v,
/// curl_v.
fn density_values(o: &density::Out) -> Vec<f64> {
    [o.rho, o.drhodh, o.omega, o.div_v]
        .iter()
        .chain(&o.curl_v)
        .copied()
        .collect()
}

fn run<K: Kernel, const D: usize>(label: &str, sim: &spmhd::integrate::Simulation<D>, order: &mut Vec<String>) {
    let p = &sim.p;
    let bnd = &sim.domain.bnd;
    let n = p.len();
    let hmax = p.h.iter().cloned().fold(0.0, f64::max);
    let grid = CellGrid::<D>::build(&p.x, bnd, sim.domain.lo, K::RADIUS * hmax);
    let c = Case {
        force_in: spmhd::derivs::force_inputs(p),
        density_in: spmhd::derivs::density_inputs(p),
        bnd,
        force_list: filter_max_h::<D>(sim.ws.force_list(), &p.x, &p.h, K::RADIUS, bnd),
        own_list: grid.list(&p.h, K::RADIUS, bnd, PairRule::OwnH),
    };
    let par = force::Params {
        beta_av: 2.0,
        alpha_u: 1.0,
    };
    type Pass = fn(ForceFn, &Case, &force::Params, &mut [force::Out]);
    type Twin = fn(&force::Inputs, &force::Params, &Boundary, &force::A, &[u32]) -> force::Out;
    let kind = sim.numerics.kernel;
    let pairs: [(&str, force::Effects, Twin, Pass); 2] = [
        (
            "full MHD + cleaning",
            handwritten::force::full_mhd_effects(),
            handwritten::force::eval_full_mhd::<K, D>,
            pass_full_mhd,
        ),
        (
            "hydro only",
            handwritten::force::hydro_effects(),
            handwritten::force::eval_hydro::<K, D>,
            pass_hydro,
        ),
    ];
    for (name, eff, twin, pass) in pairs {
        let form = spmhd::variants::force_form_in(kind, D, &eff, None).unwrap();
        assert!(form.is_specialised(), "{name}: not in variants::FORCE_TABLE");
        let gen =
            |i: &force::Inputs, p: &force::Params, b: &Boundary, a: &force::A, l: &[u32]| form.eval(i, p, b, a, l);
        let (mut o1, mut o2) = (vec![force::Out::default(); n], vec![force::Out::default(); n]);
        pass(&gen, &c, &par, &mut o1);
        order.push(format!("{label} force, {name}, generated (scalar form)"));
        pass(&twin, &c, &par, &mut o2);
        order.push(format!("{label} force, {name}, hand-written"));
        let d = max_rel_diff(
            &o1.iter().map(force_values).collect::<Vec<_>>(),
            &o2.iter().map(force_values).collect::<Vec<_>>(),
        );
        assert!(
            d < 1e-9,
            "{label} force, {name}: generated and hand-written differ by {d:e}"
        );
    }
    let deff = handwritten::density::effects();
    let form = spmhd::variants::density_form_in(kind, D, &deff, None).unwrap();
    let gen = |i: &density::Inputs, b: &Boundary, a: &density::A, l: &[u32]| form.eval(i, &density::Params {}, b, a, l);
    let twin =
        |i: &density::Inputs, b: &Boundary, a: &density::A, l: &[u32]| handwritten::density::eval::<K, D>(i, b, a, l);
    let (mut d1, mut d2) = (vec![density::Out::default(); n], vec![density::Out::default(); n]);
    pass_density(&gen, &c, &mut d1);
    order.push(format!("{label} density, generated (scalar form)"));
    pass_density(&twin, &c, &mut d2);
    order.push(format!("{label} density, hand-written"));
    let d = max_rel_diff(
        &d1.iter().map(density_values).collect::<Vec<_>>(),
        &d2.iter().map(density_values).collect::<Vec<_>>(),
    );
    assert!(d < 1e-9, "{label} density: generated and hand-written differ by {d:e}");
    println!(
        "{label}: {n} particles, {:.1} force pairs and {:.1} density pairs per particle",
        c.force_list.pairs() as f64 / n as f64,
        c.own_list.pairs() as f64 / n as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    spmhd_examples::check_flags(
        &args,
        "twin_counts: each generated scalar kernel and its twin once, for callgrind",
        &[("--kernel", true)],
    );
    let kernel: String = spmhd_examples::arg(&args, "--kernel", M4::NAME.to_string());
    let Some(kind) = KernelKind::parse(&kernel) else {
        let names: Vec<&str> = KernelKind::ALL.iter().map(|k| k.name()).collect();
        eprintln!("error: --kernel takes one of {}, not `{kernel}`", names.join(", "));
        std::process::exit(2);
    };
    let mut order = Vec::new();
    spmhd::with_kernel!(kind, K => {
        let s2 = problems::orszag_tang_2d(128).start::<K, 2>().unwrap();
        run::<K, 2>("2D Orszag-Tang 128x148", &s2, &mut order);
        let s3 = problems::orszag_tang_3d(32).start::<K, 3>().unwrap();
        run::<K, 3>("3D Orszag-Tang slab 32x36x24", &s3, &mut order);
    });
    println!("\n{} kernel; the kernels in call order:", kind.name());
    for (i, k) in order.iter().enumerate() {
        println!("{:2}: {k}", i + 1);
    }
}
