//! The `spmhd` command line: run, validate and inspect scenes.
use clap::{Parser, Subcommand};
use spmhd::plan::Plan;
use spmhd::scene;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "spmhd",
    version,
    about = "Smoothed particle MHD with constrained hyperbolic divergence cleaning",
    long_about = "Smoothed particle magnetohydrodynamics with constrained hyperbolic divergence cleaning \
(Tricco & Price 2012; psi/c_h form of Tricco, Price & Bate 2016). A scene file (TOML) says what to \
simulate; only the effects it names are simulated. Built-in scenes: default, orszag_tang_2d, \
orszag_tang_3d, brio_wu, alfven_wave_2d, alfven_wave_3d, divergence_advection, \
divergence_advection_static, density_jump, mhd_blast_2d, mhd_blast_3d (files under scenes/)."
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene (a file, or a built-in scene's name; default: the built-in `default`).
    Run {
        scene: Option<String>,
        /// output folder (default: runs/<scene name>)
        #[arg(long)]
        out: Option<PathBuf>,
        /// no progress lines
        #[arg(long)]
        quiet: bool,
        /// stop after this many steps
        #[arg(long)]
        max_steps: Option<u64>,
    },
    /// Run a study: a set of runs answering one question, written as a report folder
    /// (report.md with tables and PNG figures).
    Study {
        #[command(subcommand)]
        which: StudyCmd,
    },
    /// Check a scene without running it.
    Validate { scene: String },
    /// Print the generated fused loops the scene will run.
    Kernels { scene: String },
    /// Pictures from a snapshot: maps of density, |B| and log10 h|div B|/|B| (profiles in 1D),
    /// and the diagnostics over time if the run's diagnostics.txt is beside it.
    Render {
        /// a snapshot that `spmhd run` wrote (runs/<scene>/snap_NNNNN.h5)
        snapshot: PathBuf,
        /// output folder (default: beside the snapshot, named after it)
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum StudyCmd {
    /// Divergence control compared, as in Tricco & Price (2012): Orszag-Tang, MHD blast,
    /// divergence advection with a sweep of sigma, density jump, variable c_h.
    Divergence {
        /// report folder
        #[arg(long, default_value = "reports/divergence")]
        out: PathBuf,
        /// CI-sized resolutions (about a minute) instead of the report's (several minutes)
        #[arg(long)]
        quick: bool,
    },
    /// The magnetised cloud-core collapse with and without cleaning (the talk's last result):
    /// momentum and divergence error against time, density slices, the momentum ratio.
    Collapse {
        /// report folder
        #[arg(long, default_value = "reports/collapse")]
        out: PathBuf,
        /// one small resolution (about two minutes) instead of the report's (tens of minutes)
        #[arg(long)]
        quick: bool,
    },
    /// What individual time steps save: global against individual steps on the MHD blast,
    /// Orszag-Tang and the cloud-core collapse past its first core (updates, wall time).
    TimeSteps {
        /// report folder
        #[arg(long, default_value = "reports/time-steps")]
        out: PathBuf,
        /// small sizes (about a minute)
        #[arg(long)]
        quick: bool,
    },
    /// What accuracy costs in time: error against wall time over resolution, kernel, hfact,
    /// cleaning and dissipation, with the Pareto front.
    AccuracyCost {
        /// report folder
        #[arg(long, default_value = "reports/accuracy-cost")]
        out: PathBuf,
        /// a smaller sweep (about a minute)
        #[arg(long)]
        quick: bool,
    },
}

fn study(which: StudyCmd) -> ExitCode {
    let (name, out, quick) = match &which {
        StudyCmd::Divergence { out, quick } => ("divergence", out.clone(), *quick),
        StudyCmd::AccuracyCost { out, quick } => ("accuracy-cost", out.clone(), *quick),
        StudyCmd::Collapse { out, quick } => ("collapse", out.clone(), *quick),
        StudyCmd::TimeSteps { out, quick } => ("time-steps", out.clone(), *quick),
    };
    let opt = spmhd::study::StudyOptions {
        out: Some(out),
        quick,
        verbose: true,
    };
    eprintln!("study {name}{}", if quick { " (quick)" } else { "" });
    let t0 = std::time::Instant::now();
    let r = match which {
        StudyCmd::Divergence { .. } => spmhd::study::divergence::run(&opt).map(|s| (s.report, s.lines)),
        StudyCmd::AccuracyCost { .. } => spmhd::study::accuracy_cost::run(&opt).map(|s| (s.report, s.lines)),
        StudyCmd::Collapse { .. } => spmhd::study::collapse::run(&opt).map(|s| (s.report, s.lines)),
        StudyCmd::TimeSteps { .. } => spmhd::study::time_steps::run(&opt).map(|s| (s.report, s.lines)),
    };
    match r {
        Ok((report, lines)) => {
            for l in lines {
                println!("{l}");
            }
            if let Some(p) = report {
                println!("report: {} ({:.0} s)", p.display(), t0.elapsed().as_secs_f64());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    // output piped into `head` and closed: end quietly, as command-line tools do, rather
    // than panic on the next print
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Run {
            scene,
            out,
            quiet,
            max_steps,
        } => {
            let name = scene.unwrap_or_else(|| "default".into());
            let sc = match scene::load(&name) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            // a missing or corrupt snapshot to restart from is bad input too, and so is a
            // scene larger than the machine's memory
            let fits = scene::estimate::estimate(&sc)
                .and_then(|est| scene::estimate::check_fits(&sc, &est, scene::estimate::available_bytes()));
            if let Err(e) = spmhd::scene::restart::check_restart(&sc)
                .map_err(|e| e.to_string())
                .and(fits.map_err(|e| e.0))
            {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
            print_plan(&sc);
            // Ctrl-C: finish the current step, write a snapshot, exit (a second Ctrl-C kills)
            let interrupt = Arc::new(AtomicBool::new(false));
            let flag = interrupt.clone();
            let _ = ctrlc::set_handler(move || {
                if flag.swap(true, Ordering::Relaxed) {
                    std::process::exit(130);
                }
            });
            let opt = spmhd::run::RunOptions {
                out_dir: out.unwrap_or_else(|| spmhd::run::default_out_dir(&sc)),
                quiet,
                max_steps,
                interrupt: Some(interrupt),
            };
            match spmhd::run::run_scene(&sc, &opt) {
                Ok(sum) => {
                    let snap = sum.snapshot.as_ref().map(|p| p.display().to_string());
                    let snap = snap.unwrap_or_else(|| "none (snapshots are off)".into());
                    if sum.interrupted {
                        println!(
                            "interrupted at t = {:.6} after {} steps; state written to {snap}",
                            sum.t, sum.steps
                        );
                    } else if sum.t < sc.file.scene.end_time * (1.0 - 1e-12) {
                        println!(
                            "stopped at the step limit, t = {:.6} after {} steps; state written to {snap}",
                            sum.t, sum.steps
                        );
                    } else {
                        println!(
                            "finished at t = {:.6} after {} steps; output in {}",
                            sum.t,
                            sum.steps,
                            sum.out_dir.display()
                        );
                    }
                    println!("{}", sum.cost_line());
                    if sum.interrupted {
                        ExitCode::from(130)
                    } else {
                        ExitCode::SUCCESS
                    }
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Cmd::Study { which } => study(which),
        Cmd::Validate { scene } => {
            match scene::load(&scene).and_then(|s| scene::estimate::estimate(&s).map(|est| (s, est))) {
                Ok((s, est)) => {
                    println!(
                        "{}: valid ({}{} particles in {}D, about {:.2} GB)",
                        s.file.scene.name,
                        if est.exact { "" } else { "about " },
                        est.particles,
                        s.dim(),
                        est.bytes / 1e9
                    );
                    print_plan(&s);
                    if let Err(e) = scene::estimate::check_fits(&s, &est, scene::estimate::available_bytes()) {
                        eprintln!("warning: {e}");
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Cmd::Kernels { scene } => match scene::load(&scene).and_then(|s| {
            let plan = Plan::new(&s.physics, s.numerics.kernel, s.dim()).map_err(|e| scene::SceneError(e.0))?;
            Ok((s, plan))
        }) {
            Ok((s, plan)) => {
                print_kernels(&s, &plan);
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Render { snapshot, out } => match spmhd::io::render_snapshot(&snapshot, out.as_deref()) {
            Ok(files) => {
                for f in files {
                    println!("wrote {}", f.display());
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
    }
}

fn print_plan(s: &scene::Scene) {
    println!(
        "scene {}: {}D, kernel {}, hfact {}, t_end {}",
        s.file.scene.name,
        s.dim(),
        s.numerics.kernel.name(),
        s.numerics.hfact,
        s.file.scene.end_time
    );
    println!("simulates:");
    for e in s.physics.effect_names() {
        println!("  - {e}");
    }
    match Plan::new(&s.physics, s.numerics.kernel, s.dim()) {
        Ok(plan) => {
            println!("fused loops:");
            for l in plan.describe() {
                println!("  - {l}");
            }
        }
        Err(e) => println!("fused loops: {e}"),
    }
}

/// The loops the scene runs: each with its effects, the form that runs (specialised or
/// general, scalar or lanes) and its operators with their formulas. The generated code
/// itself, formatted, comes from the DSL compiler, which this binary does not link:
/// `examples/show_kernels.rs --scene`.
fn print_kernels(s: &scene::Scene, plan: &Plan) {
    use spmhd::ops;
    println!(
        "scene {}: {}D, kernel {}",
        s.file.scene.name,
        s.dim(),
        plan.kernel.name()
    );
    let list = |name: &str, form: String, ops: &[spmhd::rt::Operator]| {
        println!("\n{name} loop: {form}");
        for op in ops {
            println!("  - {} (when {}): {}", op.name, op.when, op.formula.replace('\n', " "));
        }
    };
    let e = &plan.effects;
    list(
        "density",
        format!("{:?}, {}", e.density.enabled(), plan.density.describe()),
        ops::density::OPERATORS,
    );
    list(
        "primitives",
        format!("{:?}, general (particle-local)", e.primitives.enabled()),
        ops::primitives::OPERATORS,
    );
    list(
        "force",
        format!("{:?}, {}", e.force.enabled(), plan.force.describe()),
        ops::force::OPERATORS,
    );
    if let Some(c) = &e.cleaning_rate {
        list(
            "cleaning_rate",
            format!("{:?}, general (particle-local)", c.enabled()),
            ops::cleaning_rate::OPERATORS,
        );
    }
    println!(
        "\nthe generated code of these forms, formatted:\n  cargo run --release -p spmhd-examples --example show_kernels -- --scene {}",
        s.file.scene.name
    );
}
