//! What individual time steps save (`[numerics] time_steps`, `crate::blocks`): each case run
//! with global and with individual steps to the same time (or the same largest density),
//! reporting the substeps, the particle updates (per unit simulated time too), the wall time
//! and how far the two end states lie apart. The run loop is the run command's: no
//! diagnostics between substeps, so the wall times are a run's own.
use super::{Report, StudyOptions};
use crate::config::TimeSteps;
use crate::diagnostics;
use crate::setups::Setup;
use std::time::Instant;

/// One run's numbers.
#[derive(Clone, Debug)]
pub struct SchemeRun {
    pub scheme: TimeSteps,
    pub particles: usize,
    pub t: f64,
    pub substeps: u64,
    pub updates: u64,
    pub wall: f64,
    /// the most levels in use at once
    pub levels: usize,
    pub rho_max: f64,
    pub div_b_mean: f64,
    pub failure: Option<String>,
}

impl SchemeRun {
    pub fn updates_per_time(&self) -> f64 {
        self.updates as f64 / self.t.max(1e-300)
    }
}

/// The case's pair of runs.
pub struct Case {
    pub label: String,
    pub global: SchemeRun,
    pub individual: SchemeRun,
}

pub struct TimeStepStudy {
    pub report: Option<std::path::PathBuf>,
    pub lines: Vec<String>,
    pub cases: Vec<Case>,
}

/// Run `setup` in `scheme` to `t_end`, or until the largest density reaches `stop_density`
/// (code units), or `wall_budget` seconds.
pub fn run_scheme<const D: usize>(
    mut setup: Setup,
    scheme: TimeSteps,
    t_end: f64,
    stop_density: f64,
    wall_budget: f64,
) -> SchemeRun {
    setup.numerics.time_steps = scheme;
    let n = setup.particles.len();
    let start = Instant::now();
    let mut out = SchemeRun {
        scheme,
        particles: n,
        t: 0.0,
        substeps: 0,
        updates: 0,
        wall: 0.0,
        levels: 1,
        rho_max: 0.0,
        div_b_mean: 0.0,
        failure: None,
    };
    let mut sim = match setup.start_in::<D>() {
        Ok(s) => s,
        Err(e) => {
            out.failure = Some(e.to_string());
            return out;
        }
    };
    while sim.t < t_end * (1.0 - 1e-12) && start.elapsed().as_secs_f64() < wall_budget {
        if let Err(e) = sim.advance(t_end) {
            out.failure = Some(format!("step {}: {e}", sim.steps + 1));
            break;
        }
        out.levels = out.levels.max(sim.blocks.levels_in_use());
        if sim.p.rho.iter().copied().fold(0.0, f64::max) >= stop_density {
            break;
        }
    }
    out.wall = start.elapsed().as_secs_f64();
    let d = diagnostics::compute(&sim.p, &sim.physics, sim.t);
    (out.t, out.substeps, out.updates) = (sim.t, sim.steps, sim.updates);
    (out.rho_max, out.div_b_mean) = (d.rho_max, d.div_b_mean);
    out
}

fn case<const D: usize>(
    label: &str,
    setup: Setup,
    t_end: f64,
    stop_density: f64,
    budget: f64,
    opt: &StudyOptions,
) -> Case {
    opt.say(&format!("{label}: global time steps"));
    let global = run_scheme::<D>(setup.clone(), TimeSteps::Global, t_end, stop_density, budget);
    // the individual run to the same density (a collapse's time to a density differs by a
    // little between the schemes, and its density grows steeply in that little), else as far
    // as the global one got
    let by_density = global.rho_max >= stop_density;
    let (t, rho) = if by_density || global.t >= t_end * (1.0 - 1e-12) {
        (t_end, stop_density)
    } else {
        (global.t, global.rho_max)
    };
    opt.say(&format!(
        "{label}: individual time steps, to t = {t:.4} or max rho = {rho:.3e}"
    ));
    let individual = run_scheme::<D>(setup, TimeSteps::Individual, t, rho, 4.0 * budget);
    Case {
        label: label.to_string(),
        global,
        individual,
    }
}

pub fn run(opt: &StudyOptions) -> Result<TimeStepStudy, String> {
    let mut rep = Report::new(opt.out.as_deref(), "Individual against global time steps")?;
    rep.text(
        "Each case runs with `time_steps = \"global\"` (every particle on the smallest step) and \
         `\"individual\"` (each on its own power-of-two step of a block, within one level of its \
         neighbours', evaluated only when due) to the same time, or the same largest density. \
         A particle update is one particle's density and rates evaluated once.",
    );
    let q = opt.quick;
    let mut cases = Vec::new();
    let blast = crate::scene::load("mhd_blast_2d").map_err(|e| e.0)?;
    let blast_setup = crate::scene::build_setup(&blast).map_err(|e| e.0)?;
    let t_blast = if q { 0.05 } else { blast_setup.t_end };
    cases.push(case::<2>(
        "MHD blast 2D",
        blast_setup,
        t_blast,
        f64::INFINITY,
        600.0,
        opt,
    ));
    let ot = crate::setups::problems::orszag_tang_2d(if q { 32 } else { 128 });
    cases.push(case::<2>(
        "Orszag-Tang 2D",
        ot,
        if q { 0.1 } else { 0.5 },
        f64::INFINITY,
        600.0,
        opt,
    ));
    let mut core = crate::scene::load("collapse_small").map_err(|e| e.0)?;
    if q {
        core.file.setup.resolution = Some(12);
    }
    let core_setup = crate::scene::build_setup(&core).map_err(|e| e.0)?;
    let units = core_setup.physics.units.ok_or("the collapse scene has units")?;
    let to_density = BEYOND_FIRST_CORE_G_CM3 / units.density_g_cm3();
    let t_core = core_setup.t_end;
    cases.push(case::<3>(
        "cloud-core collapse (`collapse_small`), to 1e-8 g/cm^3",
        core_setup,
        t_core,
        to_density,
        if q { 120.0 } else { 1800.0 },
        opt,
    ));
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    for c in &cases {
        for r in [&c.global, &c.individual] {
            rows.push(vec![
                c.label.clone(),
                r.particles.to_string(),
                format!("{:?}", r.scheme).to_lowercase(),
                format!("{:.4}", r.t),
                format!("{:.3e}", r.rho_max),
                r.levels.to_string(),
                r.substeps.to_string(),
                r.updates.to_string(),
                format!("{:.3e}", r.updates_per_time()),
                format!("{:.1}", r.wall),
                format!("{:.3e}", r.div_b_mean),
                r.failure.clone().unwrap_or_else(|| "-".into()),
            ]);
        }
        lines.push(format!(
            "{}: individual/global particle updates {:.3} ({} / {}), wall {:.3} ({:.1} s / {:.1} s), {} levels",
            c.label,
            c.individual.updates as f64 / c.global.updates.max(1) as f64,
            c.individual.updates,
            c.global.updates,
            c.individual.wall / c.global.wall.max(1e-300),
            c.individual.wall,
            c.global.wall,
            c.individual.levels
        ));
    }
    rep.table(
        &[
            "case",
            "particles",
            "time steps",
            "t reached",
            "max rho (code)",
            "levels at once",
            "substeps",
            "particle updates",
            "updates per unit time",
            "wall (s)",
            "mean h|div B|/|B| at the end",
            "stopped by",
        ],
        &rows,
    );
    for l in &lines {
        rep.text(l);
    }
    Ok(TimeStepStudy {
        report: rep.finish()?,
        lines,
        cases,
    })
}

/// How far past TP12's first core (1e-10 g/cm^3) the collapse case runs: there the time
/// steps span 2-3 decades.
pub const BEYOND_FIRST_CORE_G_CM3: f64 = 1e-8;
