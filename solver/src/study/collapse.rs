//! The magnetised cloud-core collapse of the talk (Tricco & Price 2012, section 5; the
//! `collapse` scene, SPEC.md 6.7): the same core with damped constrained cleaning (sigma = 1,
//! TP12's 3D optimum 0.8-1.2) and without cleaning (the Borve correction alone), each to the
//! first-core density 1e-10 g/cm^3 (TP12's stop), the scene's end or a wall budget. It reports,
//! against time, the linear momentum |sum m v| / sum m |v|, the mean and maximum h|div B|/|B|,
//! the largest density and the angular momentum; face-on and edge-on density slices at one
//! time; and the ratio of the two runs' momentum errors.
use super::{trace, Report, StudyOptions, Trace, TraceOptions};
use crate::derivs::Domain;
use crate::io::pictures::{self, Curve, Scale};
use crate::particles::Particles;
use crate::rt::Boundary;
use crate::scene;

/// TP12's stopping density, the first core's (g/cm^3).
pub const FIRST_CORE_G_CM3: f64 = 1e-10;

/// One run's numbers.
#[derive(Clone, Debug)]
pub struct CollapseNumbers {
    pub label: String,
    pub particles: usize,
    pub steps: u64,
    pub wall: f64,
    /// the time reached (code units) and in free-fall times of the sphere
    pub t: f64,
    pub t_over_tff: f64,
    /// the largest density reached (g/cm^3)
    pub rho_max_cgs: f64,
    /// the largest |sum m v| / sum m |v| over the run, and at its end
    pub momentum_max: f64,
    pub momentum_end: f64,
    /// the largest mean and maximum h|div B|/|B| over the run
    pub div_b_mean_max: f64,
    pub div_b_max_max: f64,
    /// |L(end) - L(0)| / |L(0)|
    pub angular_momentum_change: f64,
    /// the distance of the densest 1% of particles' centre of mass from the centre of mass
    /// of all (code units; the sphere's radius is 4)
    pub core_offset: f64,
    pub failure: Option<String>,
}

pub struct CollapseStudy {
    pub report: Option<std::path::PathBuf>,
    pub lines: Vec<String>,
    /// by resolution: (resolution, with cleaning, without)
    pub runs: Vec<(usize, CollapseNumbers, CollapseNumbers)>,
}

fn with_and_without(resolution: usize) -> Result<[(String, crate::setups::Setup); 2], String> {
    let mut sc = scene::load("collapse").map_err(|e| e.0)?;
    sc.file.setup.resolution = Some(resolution);
    let cleaned = scene::build_setup(&sc).map_err(|e| e.0)?;
    let mut uncleaned = cleaned.clone();
    uncleaned.physics.cleaning = None;
    Ok([
        ("cleaning (sigma = 1)".to_string(), cleaned),
        ("no cleaning (Borve only)".to_string(), uncleaned),
    ])
}

/// The centre of mass of the densest 1% of the particles, and its distance from that of all.
pub fn dense_core(p: &Particles, bnd: &Boundary) -> ([f64; 3], f64) {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p.rho[b].total_cmp(&p.rho[a]));
    let k = (p.len() / 100).max(1);
    // about the densest particle, by minimum image, so that a core across a periodic edge counts
    let c0 = p.x[order[0]];
    let com = |idx: &mut dyn Iterator<Item = usize>| {
        let (mut m, mut s) = (0.0, [0.0; 3]);
        for a in idx {
            m += p.m[a];
            for k in 0..3 {
                s[k] += p.m[a] * bnd.wrap(k, p.x[a][k] - c0[k]);
            }
        }
        [0, 1, 2].map(|k| s[k] / m)
    };
    let core = com(&mut order.iter().take(k).copied());
    let all = com(&mut (0..p.len()));
    let offset = (0..3).map(|i| (core[i] - all[i]).powi(2)).sum::<f64>().sqrt();
    ([0, 1, 2].map(|i| c0[i] + core[i]), offset)
}

fn numbers(label: &str, tr: &Trace, t_ff: f64, unit_density: f64, p: &Particles, bnd: &Boundary) -> CollapseNumbers {
    let ratio = |d: &crate::diagnostics::Diagnostics| d.momentum / d.momentum_scale.max(1e-300);
    let last = tr.last();
    let l0 = tr.diags[0].angular_momentum;
    CollapseNumbers {
        label: label.to_string(),
        particles: tr.particles,
        steps: tr.steps,
        wall: tr.wall,
        t: last.t,
        t_over_tff: last.t / t_ff,
        rho_max_cgs: tr.diags.iter().map(|d| d.rho_max).fold(0.0, f64::max) * unit_density,
        // at the blocks' ends, where the velocities are the kicked ones
        momentum_max: tr.synced_diags().map(ratio).fold(0.0, f64::max),
        momentum_end: tr.synced_diags().last().map_or(f64::NAN, ratio),
        div_b_mean_max: tr.diags.iter().map(|d| d.div_b_mean).fold(0.0, f64::max),
        div_b_max_max: tr.diags.iter().map(|d| d.div_b_max).fold(0.0, f64::max),
        angular_momentum_change: (last.angular_momentum - l0).abs() / l0.max(1e-300),
        core_offset: dense_core(p, bnd).1,
        failure: tr.failure.clone(),
    }
}

/// Runs both at each resolution; `wall_budget` seconds at most per run.
pub fn run(opt: &StudyOptions) -> Result<CollapseStudy, String> {
    let (resolutions, budget): (&[usize], f64) = if opt.quick { (&[16], 120.0) } else { (&[24, 32], 480.0) };
    run_at(opt, resolutions, budget)
}

pub fn run_at(opt: &StudyOptions, resolutions: &[usize], wall_budget: f64) -> Result<CollapseStudy, String> {
    let mut rep = Report::new(
        opt.out.as_deref(),
        "The magnetised cloud-core collapse, with and without cleaning",
    )?;
    rep.text(
        "The `collapse` scene (Phantom's `sphereinbox` defaults, SPEC.md 6.7: 1 M_sun, R = 4e16 cm, \
         mass-to-flux ratio 5, field anti-aligned with the rotation, barotropic EOS, self-gravity by \
         the octree at opening angle 0.5) with damped constrained cleaning (sigma = 1, psi/c_h) and \
         without cleaning (the Borve B(div B) correction alone). Each run stops at the first-core \
         density 1e-10 g/cm^3, at the scene's end (1.21 free-fall times) or at its wall budget, with \
         the scene's individual time steps. Momentum is |sum m v| / sum m|v|.",
    );
    let mut out = CollapseStudy {
        report: None,
        lines: Vec::new(),
        runs: Vec::new(),
    };
    let mut rows = Vec::new();
    for &res in resolutions {
        let [(la, a), (lb, b)] = with_and_without(res)?;
        let units = a.physics.units.ok_or("the collapse scene has units")?;
        let t_ff = crate::setups::gravitating::sphere_in_box_free_fall_time(units);
        let bnd = a.domain.bnd;
        let mut to = TraceOptions::to(a.t_end);
        to.stop_density = Some(FIRST_CORE_G_CM3 / units.density_g_cm3());
        to.wall_budget = Some(wall_budget);
        to.keep_last = true;
        opt.say(&format!("collapse {res}: {la}, {} particles", a.particles.len()));
        let mut ta = trace::<3>(&la, a, &to);
        // the run without cleaning to the same time (or as far as it gets), for maps at
        // matching times
        let t_match = ta.last().t;
        let mut tb_opt = to.clone();
        tb_opt.t_end = t_match;
        tb_opt.stop_density = None;
        tb_opt.wall_budget = Some(2.0 * wall_budget);
        opt.say(&format!("collapse {res}: {lb}, to t = {t_match:.4}"));
        let mut tb = trace::<3>(&lb, b, &tb_opt);
        let pa = ta.kept.pop().ok_or("the cleaned run keeps its last state")?.1;
        let pb = tb.kept.pop().ok_or("the uncleaned run keeps its last state")?.1;
        // where the momentum error both share comes from: cleaning without the Borve term,
        // whose symmetric div B is not zero across the sphere's 30:1 density jump even for
        // the uniform initial field (the study only; the tests run the two above)
        let floor = if opt.out.is_some() {
            let [(_, mut c), _] = with_and_without(res)?;
            c.physics.borve = None;
            let mut tc_opt = tb_opt.clone();
            tc_opt.keep_last = false;
            opt.say(&format!(
                "collapse {res}: cleaning without the Borve term, to t = {t_match:.4}"
            ));
            let tc = trace::<3>("cleaning, no Borve term", c, &tc_opt);
            Some(
                tc.synced_diags()
                    .map(|d| d.momentum / d.momentum_scale.max(1e-300))
                    .fold(0.0, f64::max),
            )
        } else {
            None
        };
        let na = numbers(&la, &ta, t_ff, units.density_g_cm3(), &pa, &bnd);
        let nb = numbers(&lb, &tb, t_ff, units.density_g_cm3(), &pb, &bnd);
        for n in [&na, &nb] {
            rows.push(vec![
                res.to_string(),
                n.particles.to_string(),
                n.label.clone(),
                format!("{:.3} ({:.3} t_ff)", n.t, n.t_over_tff),
                format!("{:.2e}", n.rho_max_cgs),
                format!("{:.2e}", n.momentum_max),
                format!("{:.2e}", n.momentum_end),
                format!("{:.3} / {:.2}", n.div_b_mean_max, n.div_b_max_max),
                format!("{:.1e}", n.angular_momentum_change),
                format!("{:.3}", n.core_offset),
                format!("{} ({:.0} s)", n.steps, n.wall),
                n.failure.clone().unwrap_or_else(|| "-".into()),
            ]);
        }
        let ratio = nb.momentum_max / na.momentum_max.max(1e-300);
        out.lines.push(format!(
            "collapse res {res} ({} particles): to t = {:.3} ({:.3} t_ff), rho_max {:.2e} g/cm^3; max momentum error {:.2e} with cleaning, {:.2e} without: ratio {ratio:.2}{}",
            na.particles,
            na.t,
            na.t_over_tff,
            na.rho_max_cgs,
            na.momentum_max,
            nb.momentum_max,
            floor.map_or(String::new(), |f| format!("; with cleaning and no Borve term {f:.2e}"))
        ));
        if rep.enabled() {
            plots(&mut rep, res, &ta, &tb, t_ff, units.density_g_cm3())?;
            maps(&mut rep, res, &[(&la, &pa), (&lb, &pb)], &bnd, t_match)?;
        }
        out.runs.push((res, na, nb));
    }
    rep.section("Summary");
    rep.table(
        &[
            "resolution",
            "particles",
            "run",
            "reached t",
            "max rho (g/cm^3)",
            "max momentum error",
            "final momentum error",
            "max of mean / max h|div B|/|B|",
            "|dL|/L",
            "dense-core offset",
            "steps (wall)",
            "stopped by",
        ],
        &rows,
    );
    for l in &out.lines {
        rep.text(l);
    }
    out.report = rep.finish()?;
    Ok(out)
}

/// A quantity of one diagnostics row.
type Of<'a> = dyn Fn(&crate::diagnostics::Diagnostics) -> f64 + 'a;

fn plots(rep: &mut Report, res: usize, a: &Trace, b: &Trace, t_ff: f64, unit_density: f64) -> Result<(), String> {
    let series =
        |tr: &Trace, f: &Of<'_>| -> Vec<(f64, f64)> { tr.synced_diags().map(|d| (d.t / t_ff, f(d))).collect() };
    let panels: [(&str, &str, &Of<'_>); 4] = [
        ("momentum", "|Σ m v| / Σ m|v|", &|d| {
            d.momentum / d.momentum_scale.max(1e-300)
        }),
        ("divb", "mean h|∇·B|/|B|", &|d| d.div_b_mean),
        ("density", "max ρ (g/cm³)", &|d| d.rho_max * unit_density),
        ("angular", "|L|", &|d| d.angular_momentum),
    ];
    let mut names = Vec::new();
    for (key, ylabel, f) in panels {
        let name = format!("collapse_{res}_{key}.png");
        let mut curves = vec![
            Curve {
                label: a.label.clone(),
                points: series(a, f),
                dots: false,
            },
            Curve {
                label: b.label.clone(),
                points: series(b, f),
                dots: false,
            },
        ];
        if key == "divb" {
            curves.push(Curve {
                label: format!("{}, max", a.label),
                points: series(a, &|d| d.div_b_max),
                dots: false,
            });
            curves.push(Curve {
                label: format!("{}, max", b.label),
                points: series(b, &|d| d.div_b_max),
                dots: false,
            });
        }
        if let Some(path) = rep.file(&name) {
            pictures::curves_plot(
                &path,
                &format!("{ylabel}, resolution {res}"),
                "t / t_ff",
                ylabel,
                [false, key != "angular"],
                &curves,
                &[],
            )?;
        }
        names.push((name, ylabel.to_string()));
    }
    rep.section(&format!("Resolution {res}: {} particles", a.particles));
    rep.figures_row(&names[..2], "Momentum error and divergence error against time");
    rep.figures_row(&names[2..], "Largest density and angular momentum against time");
    Ok(())
}

/// Face-on (xy) and edge-on (xz) slices of log density through the densest 1%'s centre.
fn maps(rep: &mut Report, res: usize, runs: &[(&String, &Particles)], bnd: &Boundary, t: f64) -> Result<(), String> {
    let mut names = Vec::new();
    for (i, (label, p)) in runs.iter().enumerate() {
        let (c, _) = dense_core(p, bnd);
        // a window 40 smoothing lengths of the densest particles across, at least 0.2
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_by(|&a, &b| p.rho[b].total_cmp(&p.rho[a]));
        let h_core = p.h[order[(p.len() / 200).min(p.len() - 1)]];
        let w = (20.0 * h_core).max(0.1);
        for (view, swap) in [("face-on", false), ("edge-on", true)] {
            let mut q = (*p).clone();
            for x in q.x.iter_mut() {
                let mut d = [0, 1, 2].map(|k| bnd.wrap(k, x[k] - c[k]));
                if swap {
                    d = [d[0], d[2], d[1]];
                }
                *x = d;
            }
            let domain = Domain::open([-w, -w, -w], [w, w, w]);
            let name = format!(
                "collapse_{res}_{}_{view}.png",
                if i == 0 { "cleaned" } else { "uncleaned" }
            );
            if let Some(path) = rep.file(&name) {
                let title = format!("log ρ, {label}, {view}, t = {t:.3}");
                pictures::map_png(
                    &path,
                    &q,
                    3,
                    &domain,
                    &q.rho,
                    Scale::Log10 { decades: 4.0 },
                    &title,
                    "log ρ",
                )?;
            }
            names.push((name, format!("{label}, {view}")));
        }
    }
    rep.figures_row(
        &names,
        &format!("Density slices through the dense core at t = {t:.3} (code units of 1e16 cm)"),
    );
    Ok(())
}
