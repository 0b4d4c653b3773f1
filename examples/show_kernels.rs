//! See the generated code of any fused loop, specialised to a dimension and a set of
//! effects (what the compiler runs once the absent effects are removed), formatted.
//!
//!     cargo run --release -p spmhd-examples --example show_kernels -- force 2 mhd cleaning
//!     cargo run --release -p spmhd-examples --example show_kernels -- density 3
//!     cargo run --release -p spmhd-examples --example show_kernels -- force 3 mhd --lanes
//!     cargo run --release -p spmhd-examples --example show_kernels -- --list
use spmhd::ops;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let loops: [(&str, &str, &[&str]); 5] = [
        ("density", ops::density::SOURCE, ops::density::EFFECTS),
        ("force", ops::force::SOURCE, ops::force::EFFECTS),
        ("primitives", ops::primitives::SOURCE, ops::primitives::EFFECTS),
        ("cleaning_rate", ops::cleaning_rate::SOURCE, ops::cleaning_rate::EFFECTS),
        ("switches", ops::switches::SOURCE, ops::switches::EFFECTS),
    ];
    if args.is_empty() || args[0] == "--list" || args[0] == "--help" {
        println!("usage: show_kernels LOOP DIM [EFFECT ...] [--lanes]\n\n--lanes: the lane form (LANES neighbours at once)\n\nloops and their effects:");
        for (n, _, e) in &loops {
            println!("  {n:14} {}", e.join(" "));
        }
        return;
    }
    let Some((name, src, _)) = loops.iter().find(|l| l.0 == args[0]) else {
        eprintln!("no loop `{}`; try --list", args[0]);
        std::process::exit(2);
    };
    let dim: usize = args.get(1).and_then(|d| d.parse().ok()).unwrap_or(3);
    let lanes = args.iter().any(|a| a == "--lanes");
    let effects: Vec<&str> = args
        .iter()
        .skip(2)
        .map(|s| s.as_str())
        .filter(|s| *s != "--lanes")
        .collect();
    let show = if lanes {
        sphdsl::show_loop_lanes
    } else {
        sphdsl::show_loop
    };
    match show(src, name, dim, &effects) {
        Ok(code) => println!("{code}"),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
}
