//! Running a scene: the driver loop around a `Simulation`, with output cadence, progress,
//! the diagnostics table and the cost line. Physics-free.
use crate::derivs::SolverError;
use crate::diagnostics::{self, Diagnostics};
use crate::integrate::Simulation;
use crate::scene::Scene;
use crate::setups::Setup;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// What a finished (or stopped) run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub particles: usize,
    pub steps: u64,
    /// particle updates (one particle's rates evaluated): particles x steps with global time
    /// steps, fewer with individual ones
    pub updates: u64,
    pub t: f64,
    pub wall: f64,
    pub diagnostics: Vec<Diagnostics>,
    pub phases: crate::derivs::PhaseTimes,
    pub mean_neighbours: f64,
    pub out_dir: PathBuf,
    /// the run was interrupted (Ctrl-C) before its end time; its state is in `snapshot`
    pub interrupted: bool,
    /// the last snapshot written
    pub snapshot: Option<PathBuf>,
}

impl RunSummary {
    /// Wall time per particle update (per particle and step with global time steps).
    pub fn us_per_particle_step(&self) -> f64 {
        self.wall * 1e6 / self.updates.max(1) as f64
    }
    /// The cost line every run ends with.
    pub fn cost_line(&self) -> String {
        let ph = &self.phases;
        let tot = ph.total().max(1e-30);
        let last = self.diagnostics.last().copied().unwrap_or_default();
        format!(
            "cost: {} particles, {} steps, {} particle updates, {:.2} s wall, {:.3} us/particle-step ({:.1} neighbours); phases: neighbours {:.0}%, density {:.0}%, force {:.0}%, local {:.0}%, gravity {:.0}%, integrate {:.0}%, diagnostics {:.0}%, output {:.0}%, keeping the last good state {:.1}%; final mean h|div B|/|B| = {:.3e}",
            self.particles,
            self.steps,
            self.updates,
            self.wall,
            self.us_per_particle_step(),
            self.mean_neighbours,
            100.0 * ph.neighbours / tot,
            100.0 * ph.density / tot,
            100.0 * ph.force / tot,
            100.0 * ph.local / tot,
            100.0 * ph.gravity / tot,
            100.0 * ph.integrate / tot,
            100.0 * ph.diagnostics / tot,
            100.0 * ph.output / tot,
            100.0 * ph.keep / tot,
            last.div_b_mean
        )
    }
}

#[derive(Debug)]
pub enum RunError {
    /// the run went wrong at a step; the last good state was kept
    Solver {
        step: u64,
        t: f64,
        error: SolverError,
        last_good: Option<PathBuf>,
    },
    Io(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Solver {
                step,
                t,
                error,
                last_good,
            } => {
                write!(f, "run stopped at step {step} (t = {t:.6e}): {error}")?;
                if let Some(p) = last_good {
                    write!(f, "; last good snapshot: {}", p.display())?;
                }
                Ok(())
            }
            RunError::Io(s) => f.write_str(s),
        }
    }
}
impl std::error::Error for RunError {}

/// Options of a run that are not physics.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    pub quiet: bool,
    /// stop after this many steps (benchmarks)
    pub max_steps: Option<u64>,
    /// set from outside (Ctrl-C) to stop after the current step, writing a snapshot
    pub interrupt: Option<Arc<AtomicBool>>,
}

impl RunOptions {
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        RunOptions {
            out_dir: out_dir.into(),
            quiet: true,
            max_steps: None,
            interrupt: None,
        }
    }
}

/// Run a scene's setup to its end time in D dimensions, with the setup's kernel.
pub fn run_setup<const D: usize>(scene: &Scene, setup: Setup, opt: &RunOptions) -> Result<RunSummary, RunError> {
    std::fs::create_dir_all(&opt.out_dir)
        .map_err(|e| RunError::Io(format!("cannot create {}: {e}", opt.out_dir.display())))?;
    let n = setup.particles.len();
    let t_end = setup.t_end;
    let every = scene.file.output.every;
    let start = Instant::now();
    let mut sim = setup.start_in::<D>().map_err(|error| RunError::Solver {
        step: 0,
        t: 0.0,
        error,
        last_good: None,
    })?;
    // a `problem = "snapshot"` scene continues at the snapshot's time, step and exact state
    crate::scene::restart::resume(scene, &mut sim).map_err(RunError::Io)?;
    let (mut next_out, outputs_done) = crate::io::output_clock(sim.t, every);
    // the state a failed step falls back to: particles, time, step
    let mut kept = (sim.p.clone(), sim.t, sim.steps, sim.half.clone(), sim.blocks.clone());
    let mut snaps = crate::io::SnapshotSeries::new(scene.file.output.snapshots, &scene.text, &opt.out_dir);
    snaps.index = outputs_done;
    let diag_path = opt.out_dir.join("diagnostics.txt");
    let mut diag_file = std::fs::File::create(&diag_path)
        .map_err(|e| RunError::Io(format!("cannot write {}: {e}", diag_path.display())))?;
    let _ = writeln!(
        diag_file,
        "# scene {} ({} particles, {}D, kernel {})\n{}",
        scene.file.scene.name,
        n,
        D,
        sim.numerics.kernel.name(),
        diagnostics::HEADER
    );
    let mut diags = Vec::new();
    let record = |sim: &Simulation<D>, diags: &mut Vec<Diagnostics>, f: &mut std::fs::File| {
        let d = diagnostics::compute(&sim.p, &sim.physics, sim.t);
        let _ = writeln!(f, "{}", d.row());
        diags.push(d);
    };
    record(&sim, &mut diags, &mut diag_file);
    snaps.write(&sim).map_err(RunError::Io)?;
    // the diagnostics of every step, for the pictures' time series
    let mut history = diags.clone();
    let mut progress = crate::progress::Progress::new(t_end, opt.quiet);
    let first_step = sim.steps;
    let mut interrupted = false;
    while sim.t < t_end * (1.0 - 1e-12) {
        if let Some(m) = opt.max_steps {
            if sim.steps >= m {
                break;
            }
        }
        if opt.interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
            interrupted = true;
            break;
        }
        if sim.steps % KEEP_EVERY == 0 {
            let t0 = Instant::now();
            kept.0.copy_from(&sim.p);
            (kept.1, kept.2) = (sim.t, sim.steps);
            kept.3.clone_from(&sim.half);
            kept.4.clone_from(&sim.blocks);
            sim.ws.times.keep += t0.elapsed().as_secs_f64();
        }
        let dt = match sim.advance(t_end.min(next_out)) {
            Ok(dt) => dt,
            Err(error) => {
                // back to the last good state kept, which is written as the last good snapshot
                let (step, t) = (sim.steps + 1, sim.t);
                std::mem::swap(&mut sim.p, &mut kept.0);
                std::mem::swap(&mut sim.half, &mut kept.3);
                std::mem::swap(&mut sim.blocks, &mut kept.4);
                (sim.t, sim.steps) = (kept.1, kept.2);
                return Err(RunError::Solver {
                    step,
                    t,
                    error,
                    last_good: snaps.write_last_good(&sim),
                });
            }
        };
        let t0 = Instant::now();
        if sim.t >= next_out * (1.0 - 1e-12) || sim.t >= t_end * (1.0 - 1e-12) {
            record(&sim, &mut diags, &mut diag_file);
            history.extend(diags.last().copied());
            next_out += every;
            sim.ws.times.diagnostics += t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            snaps.write(&sim).map_err(RunError::Io)?;
            sim.ws.times.output += t1.elapsed().as_secs_f64();
        } else {
            if scene.file.output.pictures {
                history.push(diagnostics::compute(&sim.p, &sim.physics, sim.t));
            }
            sim.ws.times.diagnostics += t0.elapsed().as_secs_f64();
        }
        progress.update(sim.t, sim.steps, sim.steps - first_step, dt);
    }
    progress.finish();
    // a run stopped early (Ctrl-C, max_steps) keeps its final state unless it was just written
    if sim.t < t_end * (1.0 - 1e-12) && snaps.written_at != Some(sim.steps) {
        let t1 = Instant::now();
        snaps.write_stopped(&sim).map_err(RunError::Io)?;
        sim.ws.times.output += t1.elapsed().as_secs_f64();
        if history.last().is_none_or(|d| d.t < sim.t) {
            history.push(diagnostics::compute(&sim.p, &sim.physics, sim.t));
        }
    }
    if scene.file.output.pictures {
        let t1 = Instant::now();
        if let Err(e) = crate::io::pictures::render_all(&opt.out_dir, &sim.p, D, &sim.domain, sim.t, &history) {
            eprintln!("warning: pictures not written: {e}");
        }
        sim.ws.times.output += t1.elapsed().as_secs_f64();
    }
    let wall = start.elapsed().as_secs_f64();
    Ok(RunSummary {
        particles: n,
        steps: sim.steps,
        updates: sim.updates,
        t: sim.t,
        wall,
        diagnostics: diags,
        phases: sim.ws.times.clone(),
        mean_neighbours: sim
            .ws
            .mean_neighbours::<D>(&sim.p.x, &sim.p.h, sim.radius(), &sim.domain.bnd),
        out_dir: opt.out_dir.clone(),
        interrupted,
        snapshot: snaps.last_good.clone(),
    })
}

/// Run a scene: build its setup and dispatch on the dimension (once, not per pair).
/// Steps between copies of the state a failed step falls back to. A copy is a memcpy of every
/// particle array (0.8-0.9 kB a particle): one every step took 5.0-5.2% of a run of
/// Orszag-Tang 128 x 148 (200 steps, the cost line's "keeping" share), one in 8 steps
/// 0.6-0.7%. A failure then falls back at most 7 steps, which a restart from the last good
/// snapshot runs again.
pub const KEEP_EVERY: u64 = 8;

pub fn run_scene(scene: &Scene, opt: &RunOptions) -> Result<RunSummary, RunError> {
    let setup = crate::scene::build_setup(scene).map_err(|e| RunError::Io(e.0))?;
    match scene.dim() {
        1 => run_setup::<1>(scene, setup, opt),
        2 => run_setup::<2>(scene, setup, opt),
        _ => run_setup::<3>(scene, setup, opt),
    }
}

/// Default output folder of a scene.
pub fn default_out_dir(scene: &Scene) -> PathBuf {
    Path::new("runs").join(&scene.file.scene.name)
}
