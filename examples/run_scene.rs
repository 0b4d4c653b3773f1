//! Run a built-in scene (or a scene file) through the library, as `spmhd run` does:
//!
//!     cargo run --release -p spmhd-examples --example run_scene -- brio_wu
//!     cargo run --release -p spmhd-examples --example run_scene -- --list
//!
//! The built-in scenes are the files under `scenes/`: Brio-Wu (1D), the Alfven wave (2D and
//! 3D), the divergence advection (moving and static), the density jump, Orszag-Tang (2D and
//! the 3D slab), the MHD blast (2D and 3D) and the default scene.
use spmhd::run::{default_out_dir, run_scene, RunOptions};
use spmhd::scene;
use std::process::ExitCode;

fn main() -> ExitCode {
    let arg = std::env::args().nth(1).unwrap_or_else(|| "default".into());
    if arg == "--list" {
        for (name, _) in scene::BUILTIN {
            println!("{name}");
        }
        return ExitCode::SUCCESS;
    }
    let sc = match scene::load(&arg) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    println!("scene {}: {}", sc.file.scene.name, sc.file.scene.description);
    for e in sc.physics.effect_names() {
        println!("  simulates {e}");
    }
    let mut opt = RunOptions::new(default_out_dir(&sc));
    opt.quiet = false;
    match run_scene(&sc, &opt) {
        Ok(sum) => {
            println!("{}", sum.cost_line());
            println!("output in {}", sum.out_dir.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
