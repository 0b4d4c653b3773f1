//! What the general variant costs against a specialised one: for every effect set that
//! `variants::FORCE_TABLE` specialises for M4, the force loop in the form the solver runs
//! (the lane form of `variants::lane_isa`), general and specialised, timed alternately on
//! the same particles and lists. The general variant runs every combination the table does
//! not list, so this is the price of a combination outside the table. Not part of the test
//! command (timings belong in benchmarks).
//!
//!     cargo run --release -p spmhd-examples --example general_cost [-- --reps R --only 2d|3d]
//!
//! For instruction counts, one pass of one form of one set, under callgrind (`pass` is the
//! function to read):
//!
//!     valgrind --tool=callgrind target/release/examples/general_cost --once NAME,general|specialised,2|3
use spmhd::kernels::{KernelKind, M4};
use spmhd::ops::force;
use spmhd::setups::problems;
use spmhd::variants;
use std::time::Instant;

/// One pass of a force form over every particle, on this thread and never inlined:
/// callgrind's unit.
#[inline(never)]
fn pass(
    f: &force::Form,
    inp: &force::Inputs,
    par: &force::Params,
    sim: &spmhd::integrate::Run,
    out: &mut [force::Out],
) {
    let nl = sim.ws.force_list();
    for (a, o) in out.iter_mut().enumerate() {
        *o = f.eval(inp, par, &sim.domain.bnd, &inp.load_a(a), nl.of(a));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    spmhd_examples::check_flags(
        &args,
        "general_cost: the general variant against the specialised one, set by set",
        &[("--reps", true), ("--only", true), ("--once", true)],
    );
    let reps: usize = spmhd_examples::arg(&args, "--reps", 9);
    let only: String = spmhd_examples::arg(&args, "--only", String::new());
    let once: Option<Vec<String>> = args.iter().position(|a| a == "--once").map(|i| {
        args.get(i + 1)
            .map(|v| v.split(',').map(String::from).collect())
            .unwrap_or_default()
    });
    let s2 = problems::orszag_tang_2d(128).start::<M4, 2>().unwrap();
    let s3 = problems::orszag_tang_3d(32).start::<M4, 3>().unwrap();
    let par = force::Params {
        beta_av: 2.0,
        alpha_u: 1.0,
    };
    let sets = variants::FORCE_TABLE.iter().filter(|(k, _, _, _)| *k == KernelKind::M4);
    if let Some(o) = once {
        if o.len() != 3 {
            eprintln!("--once takes NAME,general|specialised,2|3");
            std::process::exit(2);
        }
        let (name, form, d) = (&o[0], &o[1], o[2].parse::<usize>().unwrap_or(2));
        let sim: &spmhd::integrate::Run = if d == 3 { &s3 } else { &s2 };
        let (_, _, eff, _) = sets
            .clone()
            .find(|(_, dim, _, who)| *dim == d && who.contains(name.as_str()))
            .unwrap_or_else(|| panic!("no M4 {d}D set whose users name `{name}`"));
        let f = match form.as_str() {
            "general" => {
                variants::force_general_in(KernelKind::M4, d, eff, variants::general_lane_isa(KernelKind::M4, d))
            }
            _ => variants::force_form(KernelKind::M4, d, eff),
        }
        .unwrap();
        let inp = spmhd::derivs::force_inputs(&sim.p);
        let mut out = vec![force::Out::default(); sim.p.len()];
        pass(&f, &inp, &par, sim, &mut out);
        println!("{name} {d}D {}: {} particles", f.describe(), out.len());
        return;
    }
    println!("M4, one thread, best of {reps} alternated; general / specialised time of the force loop\n");
    println!("| set (who runs it) | D | form | specialised ms | general ms | general / specialised |");
    println!("|---|---|---|---|---|---|");
    for (_, d, eff, who) in sets {
        if !only.is_empty() && only != format!("{d}d") {
            continue;
        }
        let sim: &spmhd::integrate::Run = if *d == 3 { &s3 } else { &s2 };
        let isa = variants::general_lane_isa(KernelKind::M4, *d);
        let sp = variants::force_form(KernelKind::M4, *d, eff).unwrap();
        let ge = variants::force_general_in(KernelKind::M4, *d, eff, isa).unwrap();
        let inp = spmhd::derivs::force_inputs(&sim.p);
        let (mut o1, mut o2) = (
            vec![force::Out::default(); sim.p.len()],
            vec![force::Out::default(); sim.p.len()],
        );
        let (mut t1, mut t2) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..reps {
            let t = Instant::now();
            pass(&sp, &inp, &par, sim, &mut o1);
            t1 = t1.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            pass(&ge, &inp, &par, sim, &mut o2);
            t2 = t2.min(t.elapsed().as_secs_f64());
        }
        assert!(
            o1.iter().zip(&o2).all(|(a, b)| format!("{a:?}") == format!("{b:?}")),
            "{who}: general and specialised differ"
        );
        println!(
            "| {:?} ({who}) | {d} | {} | {:.2} | {:.2} | {:.3} |",
            eff.enabled(),
            ge.describe(),
            t1 * 1e3,
            t2 * 1e3,
            t2 / t1
        );
    }
}
