//! Studies: sets of runs that answer one question. Each writes a report folder (markdown
//! with tables and PNG figures, every figure naming the scene and parameters that made it)
//! and returns its numbers, so that tests assert the same claims the report shows.
//! Physics-free: the runs are ordinary `Simulation`s of ordinary setups.
pub mod accuracy_cost;
pub mod collapse;
pub mod divergence;
mod report;
pub mod time_steps;

pub use report::Report;

use crate::diagnostics::{self, Diagnostics};
use crate::integrate::Simulation;
use crate::particles::Particles;
use crate::setups::Setup;
use std::time::Instant;

/// How a traced run advances.
#[derive(Clone, Debug)]
pub struct TraceOptions {
    pub t_end: f64,
    /// keep the particles at these times (the steps are shortened to land on them)
    pub keep_at: Vec<f64>,
    /// evolve only B and psi on a frozen fluid (`Simulation::cleaning_step`)
    pub cleaning_only: bool,
    /// stop after this many steps (with t_end = infinity: a step-count run)
    pub max_steps: Option<u64>,
    /// a fixed timestep instead of the Courant one
    pub dt: Option<f64>,
    /// stop once the largest density reaches this (code units)
    pub stop_density: Option<f64>,
    /// stop after this many seconds of wall time
    pub wall_budget: Option<f64>,
    /// keep the particles where the run ends, too
    pub keep_last: bool,
}

impl Trace {
    /// The rows where every particle's step ended (`synced`): a conservation law's.
    pub fn synced_diags(&self) -> impl Iterator<Item = &Diagnostics> {
        self.diags.iter().zip(&self.synced).filter(|(_, &s)| s).map(|(d, _)| d)
    }
}

impl TraceOptions {
    pub fn to(t_end: f64) -> Self {
        TraceOptions {
            t_end,
            keep_at: Vec::new(),
            cleaning_only: false,
            max_steps: None,
            dt: None,
            stop_density: None,
            wall_budget: None,
            keep_last: false,
        }
    }
}

/// What a traced run recorded: diagnostics after every step, particles at the asked times,
/// the smallest pair separation seen, and its cost.
#[derive(Clone, Debug)]
pub struct Trace {
    pub label: String,
    pub diags: Vec<Diagnostics>,
    /// per row of `diags`: whether every particle's step ended there (always, with global
    /// steps; between blocks, with individual ones: `Blocks::synced`), where the velocities
    /// are the kicked ones and not, for particles in mid-step, predictions
    pub synced: Vec<bool>,
    pub kept: Vec<(f64, Particles)>,
    pub domain: crate::derivs::Domain,
    pub dim: usize,
    pub particles: usize,
    pub steps: u64,
    /// particle updates (`Run::updates`)
    pub updates: u64,
    pub wall: f64,
    /// min over the run (sampled every few steps) of r_ab / max(h_a, h_b) over neighbours
    pub min_separation: f64,
    /// why the run stopped early, if it did (a non-finite value, a failed h iteration)
    pub failure: Option<String>,
    /// whether its neighbour loops ran specialised variants (`variants::FORCE_TABLE`), not
    /// the general one: a timing of it is then the scheme's own
    pub specialised: bool,
}

impl Trace {
    pub fn last(&self) -> Diagnostics {
        self.diags.last().copied().unwrap_or_default()
    }
    /// (t, f(diagnostics)) over the run.
    pub fn series(&self, f: impl Fn(&Diagnostics) -> f64) -> Vec<(f64, f64)> {
        self.diags.iter().map(|d| (d.t, f(d))).collect()
    }
    /// The kept particles closest to time t.
    pub fn at(&self, t: f64) -> Option<&Particles> {
        self.kept
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map(|k| &k.1)
    }
}

/// Smallest r_ab / max(h_a, h_b) over the pairs of the simulation's neighbour list (pairs
/// outside the kernel are left out): particle pairing shows as this falling towards 0.
pub fn min_separation<const D: usize>(sim: &Simulation<D>) -> f64 {
    let (p, bnd) = (&sim.p, &sim.domain.bnd);
    let radius = sim.radius();
    let nl = sim.ws.force_list();
    let mut m = f64::INFINITY;
    for a in 0..p.len() {
        for &b in nl.of(a) {
            let b = b as usize;
            let r2 = bnd.r2::<D>(&p.x[a], &p.x[b]);
            let h = p.h[a].max(p.h[b]);
            if r2 < (radius * h).powi(2) {
                m = m.min(r2.sqrt() / h);
            }
        }
    }
    m
}

/// Run a setup with its kernel and record it (see `Trace`). A failed step ends the trace
/// with its reason.
pub fn trace<const D: usize>(label: &str, setup: Setup, opt: &TraceOptions) -> Trace {
    // compiled here for each dimension, not again in every crate that traces a run
    trace_in_dim(D, label, setup, opt)
}

fn trace_in_dim(dim: usize, label: &str, setup: Setup, opt: &TraceOptions) -> Trace {
    match dim {
        1 => trace_d::<1>(label, setup, opt),
        2 => trace_d::<2>(label, setup, opt),
        _ => trace_d::<3>(label, setup, opt),
    }
}

fn trace_d<const D: usize>(label: &str, setup: Setup, opt: &TraceOptions) -> Trace {
    let start = Instant::now();
    let domain = setup.domain.clone();
    let n = setup.particles.len();
    let mut out = Trace {
        label: label.to_string(),
        diags: Vec::new(),
        synced: Vec::new(),
        kept: Vec::new(),
        domain,
        dim: D,
        particles: n,
        steps: 0,
        updates: 0,
        wall: 0.0,
        min_separation: f64::INFINITY,
        failure: None,
        specialised: false,
    };
    let mut sim = match setup.start_in::<D>() {
        Ok(s) => s,
        Err(e) => {
            out.failure = Some(format!("start: {e}"));
            return out;
        }
    };
    if let Ok(plan) = sim.plan() {
        out.specialised = plan.force.is_specialised() && plan.density.is_specialised();
    }
    let mut keep: Vec<f64> = opt.keep_at.clone();
    keep.sort_by(f64::total_cmp);
    let mut next_keep = 0;
    let record = |sim: &Simulation<D>, out: &mut Trace| {
        out.diags.push(diagnostics::compute(&sim.p, &sim.physics, sim.t));
        out.synced.push(sim.blocks.synced());
    };
    record(&sim, &mut out);
    out.min_separation = min_separation(&sim);
    while next_keep < keep.len() && keep[next_keep] <= sim.t {
        out.kept.push((sim.t, sim.p.clone()));
        next_keep += 1;
    }
    let t_end = opt.t_end;
    while sim.t < t_end * (1.0 - 1e-12) {
        if opt.max_steps.is_some_and(|m| sim.steps >= m)
            || opt.wall_budget.is_some_and(|w| start.elapsed().as_secs_f64() >= w)
            || opt
                .stop_density
                .is_some_and(|r| out.diags.last().is_some_and(|d| d.rho_max >= r))
        {
            break;
        }
        let mut limit = t_end;
        if next_keep < keep.len() {
            limit = limit.min(keep[next_keep]);
        }
        let individual = sim.numerics.time_steps == crate::config::TimeSteps::Individual;
        let r = match (opt.dt, opt.cleaning_only) {
            (None, false) => sim.advance(limit).map(|_| ()),
            (None, true) if individual => sim.cleaning_advance(limit).map(|_| ()),
            (dt, cleaning_only) => match dt.map_or_else(|| sim.checked_timestep(), Ok) {
                Err(e) => {
                    out.failure = Some(format!("step {}: {e}", sim.steps));
                    break;
                }
                Ok(dt) => {
                    let dt = dt.min(limit - sim.t).max(1e-300);
                    if cleaning_only {
                        sim.cleaning_step(dt)
                    } else {
                        sim.step(dt)
                    }
                }
            },
        };
        if let Err(e) = r {
            out.failure = Some(format!("step {}: {e}", sim.steps + 1));
            break;
        }
        record(&sim, &mut out);
        if sim.steps % 10 == 0 {
            out.min_separation = out.min_separation.min(min_separation(&sim));
        }
        while next_keep < keep.len() && keep[next_keep] <= sim.t * (1.0 + 1e-12) {
            out.kept.push((sim.t, sim.p.clone()));
            next_keep += 1;
        }
    }
    out.min_separation = out.min_separation.min(min_separation(&sim));
    if opt.keep_last && out.kept.last().is_none_or(|k| k.0 < sim.t) {
        out.kept.push((sim.t, sim.p.clone()));
    }
    out.steps = sim.steps;
    out.updates = sim.updates;
    out.wall = start.elapsed().as_secs_f64();
    out
}

/// Where a study writes, and how hard it works.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// the report folder (None: compute the numbers only, as the tests do)
    pub out: Option<std::path::PathBuf>,
    /// CI-sized resolutions instead of the report's
    pub quick: bool,
    /// progress lines on stderr
    pub verbose: bool,
}

impl StudyOptions {
    pub fn numbers_only() -> Self {
        StudyOptions {
            out: None,
            quick: true,
            verbose: false,
        }
    }
    pub(crate) fn say(&self, s: &str) {
        if self.verbose {
            eprintln!("{s}");
        }
    }
}
