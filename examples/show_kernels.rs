//! See the generated code of any fused loop, formatted: the forms a scene runs (`--scene`),
//! a loop specialised to a dimension and a set of effects (what the compiler runs once the
//! absent effects are removed), or its general variant (`--general`: every combination,
//! the effects read once per particle).
//!
//!     cargo run --release -p spmhd-examples --example show_kernels -- --scene default
//!     cargo run --release -p spmhd-examples --example show_kernels -- force 2 mhd cleaning
//!     cargo run --release -p spmhd-examples --example show_kernels -- force 2 mhd cleaning div_b=symmetric
//!     cargo run --release -p spmhd-examples --example show_kernels -- density 3
//!     cargo run --release -p spmhd-examples --example show_kernels -- force 3 mhd --lanes
//!     cargo run --release -p spmhd-examples --example show_kernels -- force 3 --general
//!     cargo run --release -p spmhd-examples --example show_kernels -- --list
use spmhd::ops;
use spmhd::plan::Plan;

/// The loops, with their DSL source and their atoms (what `Effects::enabled` names).
const LOOPS: [(&str, &str, &[&str]); 5] = [
    ("density", ops::density::SOURCE, ops::density::ATOMS),
    ("force", ops::force::SOURCE, ops::force::ATOMS),
    ("primitives", ops::primitives::SOURCE, ops::primitives::ATOMS),
    ("cleaning_rate", ops::cleaning_rate::SOURCE, ops::cleaning_rate::ATOMS),
    ("switches", ops::switches::SOURCE, ops::switches::ATOMS),
];

/// Every loop a scene runs, in the form `Plan` chose for it.
fn show_scene(name: &str) -> Result<(), String> {
    let s = spmhd::scene::load(name).map_err(|e| e.0)?;
    let plan = Plan::new(&s.physics, s.numerics.kernel, s.dim()).map_err(|e| e.0)?;
    let d = s.dim();
    println!("// {}", plan.describe().join("\n// "));
    // a neighbour loop: specialised or general, scalar or lanes, as the plan has it
    let pair = |src: &str, name: &str, specialised: bool, lanes: bool, on: Vec<&str>| match (specialised, lanes) {
        (true, false) => sphdsl::show_loop(src, name, d, &on),
        (true, true) => sphdsl::show_loop_lanes(src, name, d, &on),
        (false, lanes) => sphdsl::show_general(src, name, d, lanes),
    };
    let e = &plan.effects;
    let (df, ff) = (&plan.density, &plan.force);
    let mut codes = vec![
        pair(
            ops::density::SOURCE,
            "density",
            df.is_specialised(),
            df.lanes().is_some(),
            e.density.enabled(),
        ),
        // the particle-local loops run their general variant
        sphdsl::show_general(ops::primitives::SOURCE, "primitives", d, false),
        pair(
            ops::force::SOURCE,
            "force",
            ff.is_specialised(),
            ff.lanes().is_some(),
            e.force.enabled(),
        ),
    ];
    if e.cleaning_rate.is_some() {
        codes.push(sphdsl::show_general(
            ops::cleaning_rate::SOURCE,
            "cleaning_rate",
            d,
            false,
        ));
    }
    for c in codes {
        println!("{}", c?);
    }
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() || args[0] == "--list" || args[0] == "--help" {
        println!(
            "usage: show_kernels LOOP DIM [EFFECT ...] [--lanes] [--general]\n       show_kernels --scene SCENE\n\n\
             --lanes: the lane form (a lane group of neighbours at once)\n--general: the general variant\n\
             --scene: every loop of a scene (a built-in name or a file), in the form it runs\n\n\
             loops and their effects (an effect with values as `name=value`):"
        );
        for (n, _, e) in &LOOPS {
            println!(
                "  {n:14} {}",
                e.iter().map(|a| a.replace(" = ", "=")).collect::<Vec<_>>().join(" ")
            );
        }
        return;
    }
    if args[0] == "--scene" {
        let Some(name) = args.get(1) else {
            eprintln!("--scene takes a scene: a built-in name or a file");
            std::process::exit(2);
        };
        if let Err(e) = show_scene(name) {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
        return;
    }
    let Some((name, src, _)) = LOOPS.iter().find(|l| l.0 == args[0]) else {
        eprintln!("no loop `{}`; try --list", args[0]);
        std::process::exit(2);
    };
    let dim: usize = args.get(1).and_then(|d| d.parse().ok()).unwrap_or(3);
    let lanes = args.iter().any(|a| a == "--lanes");
    let general = args.iter().any(|a| a == "--general");
    let effects: Vec<&str> = args
        .iter()
        .skip(2)
        .map(|s| s.as_str())
        .filter(|s| !s.starts_with("--"))
        .collect();
    let code = match (general, lanes) {
        (true, lanes) => sphdsl::show_general(src, name, dim, lanes),
        (false, true) => sphdsl::show_loop_lanes(src, name, dim, &effects),
        (false, false) => sphdsl::show_loop(src, name, dim, &effects),
    };
    match code {
        Ok(code) => println!("{code}"),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
}
