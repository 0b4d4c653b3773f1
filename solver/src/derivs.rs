//! One evaluation of all time derivatives: the loop driver. It owns no physics: it runs the
//! generated loops in order (h iteration with the density loop, primitives, force loop,
//! local rates) and moves their outputs into particle storage.
use crate::config::*;
use crate::neighbours::{filter_max_h, CellGrid, PairRule};
#[cfg(test)]
use crate::plan::LoopEffects;
use crate::plan::{Plan, PsiSource};

/// Margin on h of the neighbour list (its radius is R h_margin max(h_a, h_b)), kept across
/// steps while `relative_drift` shows that it still holds every pair. A particle whose h
/// outgrows it in the h iteration is searched on the grid, and the list is rebuilt after the
/// iteration.
/// - 3D: 1.02. In the Orszag-Tang slab the list is rebuilt every step at any margin up to 1.1,
///   so the margin need only cover how far the h iteration moves h from its prediction; a
///   wider one only lengthens the lists.
/// - 1D and 2D: 1.08, so that the list lasts two steps in the 2D Orszag-Tang run at 128 x 148:
///   7.9% fewer instructions per step than at 1.02, where it is rebuilt every step (callgrind
///   on `bench_steps --only 2d --threads 1 --steps 40`). At 64 x 74 it is still rebuilt every
///   step, and there the pass of `relative_drift` is wasted work.
pub const fn h_margin<const D: usize>() -> f64 {
    if D == 3 {
        1.02
    } else {
        1.08
    }
}
/// The 3D list's margin with individual time steps: a substep drifts every particle, and a
/// list rebuilt for a few particles due costs as much as one for all. `collapse_small` to
/// t = 8 (208 substeps, 2 threads, alternated twice with 1.02): neighbours 20% -> 11% of the
/// run, 22.62 and 22.20 s -> 21.90 and 21.27 s.
pub const INDIVIDUAL_MARGIN_3D: f64 = 1.1;
use crate::ops::{cleaning_rate, density, euler_potentials, force, primitives, switches};
use crate::particles::Particles;
use crate::rt::{Boundary, NeighbourList};
use rayon::prelude::*;

/// Particles per parallel work item of the copies into particle storage.
const COPY_CHUNK: usize = 2048;
/// Particles per parallel work item of the h iteration.
const DENSITY_CHUNK: usize = 64;
/// Particles per parallel work item of the force loop (small: the work per particle is large).
const FORCE_CHUNK: usize = 64;
use std::time::Instant;

/// Where a run is, for error messages and the cost line.
#[derive(Clone, Debug, Default)]
pub struct PhaseTimes {
    pub neighbours: f64,
    pub density: f64,
    pub force: f64,
    pub local: f64,
    /// self-gravity (`crate::gravity`)
    pub gravity: f64,
    pub integrate: f64,
    pub diagnostics: f64,
    pub output: f64,
    /// the run loop's copies of the last good state (`run::KEEP_EVERY`)
    pub keep: f64,
}

impl PhaseTimes {
    pub fn total(&self) -> f64 {
        self.neighbours
            + self.density
            + self.force
            + self.local
            + self.gravity
            + self.integrate
            + self.diagnostics
            + self.output
            + self.keep
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum SolverError {
    /// the h iteration failed for a particle
    SmoothingLength { particle: usize, h: f64, detail: String },
    /// a quantity became NaN or infinite
    NonFinite {
        particle: usize,
        quantity: &'static str,
        value: f64,
    },
    /// the time step collapsed: the run has gone unstable at `particle`
    TimestepCollapse {
        particle: usize,
        dt: f64,
        first_dt: f64,
        state: String,
    },
    /// an impossible loop variant
    Variant(String),
}

impl std::fmt::Display for SolverError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolverError::SmoothingLength { particle, h, detail } => {
                write!(
                    f,
                    "smoothing length iteration failed for particle {particle} (h = {h:e}): {detail}"
                )
            }
            SolverError::NonFinite {
                particle,
                quantity,
                value,
            } => {
                write!(f, "non-finite {quantity} = {value} at particle {particle}")
            }
            SolverError::TimestepCollapse { particle, dt, first_dt, state } => write!(
                f,
                "the time step fell to {dt:.3e}, {:.1e} of the run's first ({first_dt:.3e}), set by particle {particle} ({state}): the run has gone unstable there",
                dt / first_dt
            ),
            SolverError::Variant(s) => write!(f, "{s}"),
        }
    }
}
impl std::error::Error for SolverError {}

impl From<crate::rt::EffectError> for SolverError {
    fn from(e: crate::rt::EffectError) -> Self {
        SolverError::Variant(e.0)
    }
}

/// The geometry of a run: boundary and box.
#[derive(Clone, Debug, PartialEq)]
pub struct Domain {
    pub bnd: Boundary,
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl Domain {
    pub fn periodic_box(lo: [f64; 3], hi: [f64; 3], dim: usize) -> Self {
        let mut l = [None; 3];
        for k in 0..dim {
            l[k] = Some(hi[k] - lo[k]);
        }
        Domain {
            bnd: Boundary::new(l),
            lo,
            hi,
        }
    }
    pub fn open(lo: [f64; 3], hi: [f64; 3]) -> Self {
        Domain {
            bnd: Boundary::open(),
            lo,
            hi,
        }
    }
    /// Put positions on periodic axes back in the box.
    pub fn wrap_positions(&self, x: &mut [[f64; 3]]) {
        for k in 0..3 {
            let l = self.bnd.period[k];
            if l > 0.0 {
                for p in x.iter_mut() {
                    // most particles are inside: they keep their bits and skip the remainder
                    if p[k] >= self.lo[k] && p[k] < self.hi[k] {
                        continue;
                    }
                    p[k] = self.lo[k] + (p[k] - self.lo[k]).rem_euclid(l);
                    if p[k] >= self.hi[k] {
                        p[k] = self.lo[k];
                    }
                }
            }
        }
    }
}

/// The positions and smoothing lengths a neighbour list was built from
/// (`Workspace::list_origin`).
#[derive(Clone, Copy, Debug)]
pub struct ListOrigin<'a> {
    pub x: &'a [[f64; 3]],
    pub h: &'a [f64],
}

/// Work space kept between evaluations (neighbour lists, output buffers, timers).
#[derive(Default)]
pub struct Workspace {
    /// Verlet list kept across steps: every pair within R h_margin max(h_a, h_b) at its build
    pub cand: NeighbourList,
    // the positions and h the list was built from: the margin checks measure from them, and
    // a snapshot keeps them, so that a restart rebuilds this very list (`list_origin`)
    cand_x: Vec<[f64; 3]>,
    cand_h: Vec<f64>,
    /// per particle: a bound on how far any particle that may be its neighbour has moved
    /// relative to it since the list was built (`relative_drift`)
    drift: Vec<f64>,
    pub list_builds: usize,
    // the local loops' outputs, kept so that an evaluation allocates nothing
    switches_out: Vec<switches::Out>,
    cleaning_out: Vec<cleaning_rate::Out>,
    cleaning_div_v: Vec<f64>,
    h_new: Vec<f64>,
    pub times: PhaseTimes,
    pub h_iterations: usize,
    pub evaluations: usize,
    /// the list's margin on h instead of `h_margin` (0: `h_margin`)
    pub margin: f64,
}

impl Workspace {
    /// The margin on h of the neighbour list (`h_margin` unless set).
    pub fn margin<const D: usize>(&self) -> f64 {
        if self.margin > 0.0 {
            self.margin
        } else {
            h_margin::<D>()
        }
    }

    /// The list the force loop runs on: every pair within R max(h_a, h_b), and some more
    /// (the Verlet margin), which every pair loop skips by its own distance test.
    pub fn force_list(&self) -> &NeighbourList {
        &self.cand
    }

    /// Drop the neighbour list (after the particles were re-sorted: it names them by place;
    /// or at a restart from a snapshot that keeps no list); the next evaluation builds a new
    /// one.
    pub fn forget_list(&mut self) {
        self.cand = NeighbourList::default();
        self.cand_x.clear();
        self.cand_h.clear();
        self.drift.clear();
    }

    /// The positions and h the current neighbour list was built from (none if there is no
    /// list). The list is a function of them and the domain. Its extra candidates (the
    /// margin) decide how the lane forms group the pairs four by four, and so the bits of
    /// their sums: a snapshot keeps the origin, and a restart that rebuilds from it continues
    /// with the same bits, also where a straight run goes on with a list built steps before.
    pub fn list_origin(&self) -> Option<ListOrigin<'_>> {
        (!self.cand_x.is_empty() && self.cand.len() == self.cand_x.len()).then_some(ListOrigin {
            x: &self.cand_x,
            h: &self.cand_h,
        })
    }

    /// Build the neighbour list from the positions and h of a `list_origin` (a restart), for
    /// a kernel of support radius `radius` (in h).
    pub fn rebuild_list_from<const D: usize>(&mut self, origin: ListOrigin<'_>, dom: &Domain, radius: f64) {
        rebuild_verlet::<D>(self, origin.x, origin.h, dom, radius);
    }

    /// Bytes the workspace holds: the Verlet list, its positions and h, the local loops' outputs.
    pub fn bytes(&self) -> usize {
        self.cand.bytes()
            + self.cand_x.capacity() * std::mem::size_of::<[f64; 3]>()
            + self.cand_h.capacity() * 8
            + self.drift.capacity() * 8
            + self.switches_out.capacity() * std::mem::size_of::<switches::Out>()
            + self.cleaning_out.capacity() * std::mem::size_of::<cleaning_rate::Out>()
            + self.cleaning_div_v.capacity() * 8
            + self.h_new.capacity() * 8
    }

    /// Mean number of neighbours within R max(h_a, h_b) (a statistic; filters the list).
    pub fn mean_neighbours<const D: usize>(&self, x: &[[f64; 3]], h: &[f64], radius: f64, bnd: &Boundary) -> f64 {
        filter_max_h::<D>(&self.cand, x, h, radius, bnd).pairs() as f64 / x.len().max(1) as f64
    }
}

/// Evaluate every derivative for the current state, with the loops of `plan` (made from `ph`).
/// With `active` (individual time steps: the particles due, in increasing order), only those
/// get new h, density and rates; the others keep their last ones and enter as neighbours with
/// their predicted values.
pub fn evaluate<const D: usize>(
    p: &mut Particles,
    ph: &Physics,
    plan: &Plan,
    num: &Numerics,
    dom: &Domain,
    ws: &mut Workspace,
    active: Option<&[u32]>,
) -> Result<(), SolverError> {
    let var = &plan.effects;
    let radius = plan.kernel.radius();
    let n = p.len();
    let margin = ws.margin::<D>();
    ws.evaluations += 1;
    // --- h iteration with the density loop
    let t0 = Instant::now();
    // a Verlet list with a margin on h, rebuilt only when particles have moved or h has grown
    // too much for it: it seeds the h iteration and, filtered to the new h, serves the force loop
    let dmax = relative_drift::<D>(ws, &p.x, dom, radius);
    if !verlet_covers::<D>(ws, &p.h, radius) {
        if std::env::var("SPMHD_DEBUG_VERLET").is_ok() && dmax.is_finite() {
            let worst =
                p.h.iter()
                    .zip(&ws.cand_h)
                    .zip(&ws.drift)
                    .map(|((h, &h0), &d)| (radius * h + d) / (radius * margin * h0))
                    .fold(0.0, f64::max);
            let dworst = ws.drift.iter().copied().fold(0.0, f64::max);
            eprintln!("verlet rebuild: dmax = {dmax:e}, largest relative drift {dworst:e}, worst ratio {worst}");
        }
        rebuild_verlet::<D>(ws, &p.x, &p.h, dom, radius);
    }
    ws.times.neighbours += t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let dens_eval = &plan.density;
    let hfact = num.hfact;
    let tol = num.h_tol;
    let (with_div_v, with_curl_v, with_cd, with_grad_b) = (
        var.density.velocity_divergence,
        var.density.velocity_curl,
        var.density.cullen_dehnen,
        var.density.field_gradient,
    );
    if with_grad_b {
        // B of this evaluation, B/rho times the density each particle's h implies (as
        // Phantom's density loop takes it); the primitives replace it with the summed density's
        let Particles { b, bevol, m, h, .. } = &mut *p;
        b.par_iter_mut()
            .zip(bevol.par_iter().zip(m.par_iter().zip(h.par_iter())))
            .for_each(|(b, (be, (&m, &h)))| {
                let rho = rho_of_h::<D>(m, h, hfact);
                *b = [be[0] * rho, be[1] * rho, be[2] * rho];
            });
    }
    // the density outputs go straight into the particle storage, chunk by chunk; only the new
    // h waits in a buffer, since every particle's search reads the old h of the others
    let Particles {
        x,
        h,
        m,
        v,
        rho,
        omega,
        div_v,
        curl_v,
        ddivv_dt,
        dvdt,
        b,
        grad_b,
        ..
    } = &mut *p;
    // the accelerations of the last force evaluation (the Cullen-Dehnen switch's D(div v)/Dt)
    let inp = density::Inputs {
        x,
        h,
        m,
        v,
        acc: dvdt,
        B: b,
    };
    // a grid for the rare particle whose h outgrows its list, built by the first that needs it
    let grid = LazyGrid::<D> {
        grid: std::sync::OnceLock::new(),
        x,
        h,
        dom,
        min_cell: radius * margin,
    };
    let mut h_new = std::mem::take(&mut ws.h_new);
    h_new.resize(n, 0.0);
    let (cand, cand_h, drift) = (&ws.cand, &ws.cand_h, &ws.drift);
    // the list holds every b within R h_margin h_a0 - drift_a of a
    let solve = |a: usize| {
        let reach = margin * cand_h[a] - drift[a] / radius;
        solve_h::<D>(
            a,
            &inp,
            &dom.bnd,
            &grid,
            cand.of(a),
            reach,
            dens_eval,
            hfact,
            tol,
            radius,
        )
    };
    let mut its = 0;
    let stored = (with_div_v, with_curl_v, with_cd, with_grad_b);
    if let Some(act) = active {
        h_new.copy_from_slice(inp.h);
        let solved: Vec<_> = act
            .par_iter()
            .with_min_len(DENSITY_CHUNK)
            .map(|&a| solve(a as usize))
            .collect();
        let mut slots = DensitySlots {
            rho,
            omega,
            div_v,
            curl_v,
            ddivv_dt,
            grad_b,
        };
        for (&a, r) in act.iter().zip(solved) {
            // the first failure in particle order
            let (ha, o, it) = r?;
            let a = a as usize;
            h_new[a] = ha;
            slots.put(a, &o, stored);
            its += it;
        }
    } else {
        // per chunk: its h iterations, or the first particle that failed
        let chunks: Vec<Result<usize, SolverError>> = (
            h_new.par_chunks_mut(DENSITY_CHUNK),
            rho.par_chunks_mut(DENSITY_CHUNK),
            omega.par_chunks_mut(DENSITY_CHUNK),
            div_v.par_chunks_mut(DENSITY_CHUNK),
            curl_v.par_chunks_mut(DENSITY_CHUNK),
            ddivv_dt.par_chunks_mut(DENSITY_CHUNK),
            grad_b.par_chunks_mut(DENSITY_CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .map(|(c, (hn, rho, omega, div_v, curl_v, ddivv_dt, grad_b))| {
                let mut its = 0;
                let mut slots = DensitySlots {
                    rho,
                    omega,
                    div_v,
                    curl_v,
                    ddivv_dt,
                    grad_b,
                };
                for i in 0..hn.len() {
                    let (ha, o, it) = solve(c * DENSITY_CHUNK + i)?;
                    hn[i] = ha;
                    slots.put(i, &o, stored);
                    its += it;
                }
                Ok(its)
            })
            .collect();
        for r in chunks {
            // the first failure in particle order, whatever the thread count
            its += r?;
        }
    }
    ws.h_iterations += its;
    p.h.par_chunks_mut(COPY_CHUNK)
        .zip(h_new.par_chunks(COPY_CHUNK))
        .for_each(|(h, hn)| h.copy_from_slice(hn));
    ws.h_new = h_new;
    ws.times.density += t1.elapsed().as_secs_f64();
    let t3 = Instant::now();
    if !verlet_covers::<D>(ws, &p.h, radius) {
        // h grew beyond the list's margin
        rebuild_verlet::<D>(ws, &p.x, &p.h, dom, radius);
    }
    // the force loop runs on the Verlet list itself: its kernels skip pairs beyond
    // R max(h_a, h_b) (a distance test per extra candidate, cheaper than filtering a new list)
    ws.times.neighbours += t3.elapsed().as_secs_f64();
    // --- Euler potentials: B from the advected potentials, before the primitives
    if ph.mhd && ph.euler_potentials {
        let t = Instant::now();
        let eff = euler_potentials::Effects { planar: D < 3 };
        let inp = euler_potentials::Inputs {
            x: &p.x,
            h: &p.h,
            m: &p.m,
            rho: &p.rho,
            omega: &p.omega,
            alpha_ep: &p.alpha_ep,
            beta_ep: &p.beta_ep,
        };
        let mut out = vec![euler_potentials::Out::default(); n];
        crate::with_kernel!(plan.kernel, K => euler_potentials::run::<K, D>(
            &eff,
            &inp,
            &euler_potentials::Params {},
            &dom.bnd,
            ws.force_list(),
            &mut out,
        ))?;
        for (a, o) in out.iter().enumerate() {
            let r = p.rho[a];
            p.bevol[a] = [o.B[0] / r, o.B[1] / r, o.B[2] / r];
        }
        ws.times.local += t.elapsed().as_secs_f64();
    }
    // --- primitives (EOS, B, wave and cleaning speeds)
    let t2 = Instant::now();
    let cl = ph.cleaning.clone().unwrap_or_default();
    let mut par = primitives_params(&ph.eos, cl.over_clean);
    let mhd = ph.mhd;
    if var.primitives.global_c_h {
        // the wave speed first, without the global speed, to take its maximum
        let mut e = var.primitives;
        e.global_c_h = false;
        primitives_into::<D>(&e, &par, mhd, p)?;
        par.c_h_global = cl.over_clean * p.vwave.par_iter().cloned().reduce(|| 0.0, f64::max);
    }
    primitives_into::<D>(&var.primitives, &par, mhd, p)?;
    // switches that the force loop reads (alpha_B from this evaluation's grad B)
    let sw_out = &mut ws.switches_out;
    sw_out.resize(n, Default::default());
    let sw = &var.switches;
    if sw.tricco_price || sw.morris_monaghan || sw.cullen_dehnen {
        let (alpha_min, alpha_max) = ph.viscosity_switch_bounds().unwrap_or((0.0, 0.0));
        switches::run::<D>(
            sw,
            &switches::Inputs {
                h: &p.h,
                div_v: &p.div_v,
                curl_v: &p.curl_v,
                ddivv_dt: &p.ddivv_dt,
                grad_b: &p.grad_b,
                alpha: &p.alpha,
                cs: &p.cs,
                vwave: &p.vwave,
                B: &p.b,
            },
            &switches::Params { alpha_min, alpha_max },
            sw_out,
        )?;
    }
    // the switches' values are rates and targets of a step: the particles not due keep theirs
    match &ph.resistivity {
        Some(Resistivity {
            switch: ResistivitySwitch::TriccoPrice,
            ..
        }) => copy_due(&mut p.alpha_b, sw_out, active, |o| o.alpha_b),
        Some(Resistivity { alpha_b, .. }) => p.alpha_b.par_iter_mut().for_each(|x| *x = *alpha_b),
        None => {}
    }
    if var.switches.morris_monaghan {
        copy_due(&mut p.dalpha, sw_out, active, |o| o.dalpha);
    }
    if var.switches.cullen_dehnen {
        copy_due(&mut p.alpha_loc, sw_out, active, |o| o.alpha_loc);
    }
    ws.times.local += t2.elapsed().as_secs_f64();
    // --- force loop
    let t4 = Instant::now();
    let fpar = force_params(ph);
    let feval = &plan.force;
    // each chunk of particles evaluates its force outputs and writes them straight into the
    // particle storage, so no n-sized buffer of outputs is held
    let Particles {
        x,
        h,
        m,
        v,
        b,
        rho,
        omega,
        p: pressure,
        vwave,
        u,
        psi,
        alpha,
        alpha_b,
        f_borve,
        dvdt,
        dudt,
        drhodt,
        vsig_max,
        dbevol,
        div_b,
        div_b_sym,
        grad_b,
        curl_b,
        ..
    } = p;
    let finp = force::Inputs {
        x,
        h,
        m,
        v,
        B: b,
        rho,
        omega,
        P: pressure,
        vwave,
        u,
        psi,
        alpha,
        alpha_b,
        f_borve,
    };
    finp.check_len(n)?;
    let nl = &ws.cand;
    let eval_a = |a: usize| feval.eval(&finp, &fpar, &dom.bnd, &finp.load_a(a), nl.of(a));
    if let Some(act) = active {
        let outs: Vec<force::Out> = act
            .par_iter()
            .with_min_len(FORCE_CHUNK)
            .map(|&a| eval_a(a as usize))
            .collect();
        let mut slots = ForceSlots {
            dvdt,
            dudt,
            drhodt,
            vsig_max,
            dbevol,
            div_b,
            div_b_sym,
            grad_b,
            curl_b,
        };
        for (&a, o) in act.iter().zip(outs) {
            slots.put(a as usize, &o, mhd);
        }
    } else {
        (
            dvdt.par_chunks_mut(FORCE_CHUNK),
            dudt.par_chunks_mut(FORCE_CHUNK),
            drhodt.par_chunks_mut(FORCE_CHUNK),
            vsig_max.par_chunks_mut(FORCE_CHUNK),
            dbevol.par_chunks_mut(FORCE_CHUNK),
            div_b.par_chunks_mut(FORCE_CHUNK),
            div_b_sym.par_chunks_mut(FORCE_CHUNK),
            grad_b.par_chunks_mut(FORCE_CHUNK),
            curl_b.par_chunks_mut(FORCE_CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(
                |(c, (dvdt, dudt, drhodt, vsig, dbevol, div_b, div_b_sym, grad_b, curl_b))| {
                    let mut slots = ForceSlots {
                        dvdt,
                        dudt,
                        drhodt,
                        vsig_max: vsig,
                        dbevol,
                        div_b,
                        div_b_sym,
                        grad_b,
                        curl_b,
                    };
                    for i in 0..slots.dvdt.len() {
                        slots.put(i, &eval_a(c * FORCE_CHUNK + i), mhd);
                    }
                },
            );
    }
    ws.times.force += t4.elapsed().as_secs_f64();
    // --- cleaning field rate
    let t5 = Instant::now();
    if let (Some(c), Some(source), Some(rate_effects)) = (&ph.cleaning, plan.psi_source, &var.cleaning_rate) {
        let div_b_clean: &[f64] = match source {
            PsiSource::SymmetricDivB => &p.div_b_sym,
            PsiSource::DifferenceDivB => &p.div_b,
        };
        // div v from the force loop's continuity sum, as Phantom does
        let div_v = &mut ws.cleaning_div_v;
        div_v.resize(n, 0.0);
        div_v
            .par_iter_mut()
            .zip(&p.drhodt)
            .zip(&p.rho)
            .for_each(|((v, d), r)| *v = -d / r);
        let out = &mut ws.cleaning_out;
        out.resize(n, Default::default());
        cleaning_rate::run::<D>(
            rate_effects,
            &cleaning_rate::Inputs {
                psi_ev: &p.psi_ev,
                h: &p.h,
                div_b_clean,
                div_v,
                c_h: &p.c_h,
            },
            &cleaning_rate::Params { sigma: c.sigma },
            out,
        )?;
        copy_due(&mut p.dpsi, out, active, |o| o.dpsi);
    }
    ws.times.local += t5.elapsed().as_secs_f64();
    check_finite(p)?;
    Ok(())
}

/// Where the density loop's outputs are stored: the particle arrays, or a chunk of them.
struct DensitySlots<'a> {
    rho: &'a mut [f64],
    omega: &'a mut [f64],
    div_v: &'a mut [f64],
    curl_v: &'a mut [[f64; 3]],
    ddivv_dt: &'a mut [f64],
    grad_b: &'a mut [[f64; 9]],
}

impl DensitySlots<'_> {
    /// Store one particle's outputs at place i; `(div v, curl v, Cullen-Dehnen, grad B)`
    /// say which the loop computed.
    #[inline(always)]
    fn put(&mut self, i: usize, o: &density::Out, (div_v, curl_v, cd, grad_b): (bool, bool, bool, bool)) {
        self.rho[i] = o.rho;
        self.omega[i] = o.omega;
        if div_v {
            self.div_v[i] = o.div_v;
        }
        if curl_v {
            self.curl_v[i] = o.curl_v;
        }
        if cd {
            self.ddivv_dt[i] = o.ddivv_dt;
        }
        if grad_b {
            self.grad_b[i] = o.grad_b;
        }
    }
}

/// Where the force loop's outputs are stored: the particle arrays, or a chunk of them.
struct ForceSlots<'a> {
    dvdt: &'a mut [[f64; 3]],
    dudt: &'a mut [f64],
    drhodt: &'a mut [f64],
    vsig_max: &'a mut [f64],
    dbevol: &'a mut [[f64; 3]],
    div_b: &'a mut [f64],
    div_b_sym: &'a mut [f64],
    grad_b: &'a mut [[f64; 9]],
    curl_b: &'a mut [[f64; 3]],
}

impl ForceSlots<'_> {
    /// Store one particle's outputs at place i (the magnetic ones with `mhd`).
    #[inline(always)]
    fn put(&mut self, i: usize, o: &force::Out, mhd: bool) {
        self.dvdt[i] = o.dvdt;
        self.dudt[i] = o.dudt;
        self.drhodt[i] = o.drhodt;
        self.vsig_max[i] = o.vsig_max;
        if mhd {
            self.dbevol[i] = o.dbevol;
            self.div_b[i] = o.div_b;
            self.div_b_sym[i] = o.div_b_sym;
            self.grad_b[i] = o.grad_b;
            self.curl_b[i] = o.curl_b;
        }
    }
}

/// `dst[a] = f(out[a])` for the particles due (`active`), or for all.
fn copy_due<O: Sync>(dst: &mut [f64], out: &[O], active: Option<&[u32]>, f: impl Fn(&O) -> f64 + Sync) {
    match active {
        Some(act) => act.iter().for_each(|&a| dst[a as usize] = f(&out[a as usize])),
        None => dst.par_iter_mut().zip(out).for_each(|(x, o)| *x = f(o)),
    }
}

/// The force loop's inputs: slices of the particle storage.
/// The density a particle's h stands for, h = hfact (m/rho)^(1/D): the h iteration solves
/// for it, and the field estimate before the density loop uses it.
fn rho_of_h<const D: usize>(m: f64, h: f64, hfact: f64) -> f64 {
    m * (hfact / h).powi(D as i32)
}

/// The density loop's inputs from the particles (the accelerations of the last force
/// evaluation, and B as the particles hold it).
pub fn density_inputs(p: &Particles) -> density::Inputs<'_> {
    density::Inputs {
        x: &p.x,
        h: &p.h,
        m: &p.m,
        v: &p.v,
        acc: &p.dvdt,
        B: &p.b,
    }
}

/// The force loop's parameters from the physics: beta of the viscosity (2 without it, where
/// it multiplies nothing) and alpha_u of the conductivity.
pub fn force_params(ph: &Physics) -> force::Params {
    force::Params {
        beta_av: ph.viscosity.as_ref().map(|v| v.beta).unwrap_or(2.0),
        alpha_u: ph.conductivity.unwrap_or(0.0),
    }
}

pub fn force_inputs(p: &Particles) -> force::Inputs<'_> {
    force::Inputs {
        x: &p.x,
        h: &p.h,
        m: &p.m,
        v: &p.v,
        B: &p.b,
        rho: &p.rho,
        omega: &p.omega,
        P: &p.p,
        vwave: &p.vwave,
        u: &p.u,
        psi: &p.psi,
        alpha: &p.alpha,
        alpha_b: &p.alpha_b,
        f_borve: &p.f_borve,
    }
}

/// The primitives loop, written chunk by chunk straight into the particle storage (its
/// inputs, rho, u, B/rho and psi/c_h, are other fields than its outputs).
fn primitives_into<const D: usize>(
    eff: &primitives::Effects,
    par: &primitives::Params,
    mhd: bool,
    p: &mut Particles,
) -> Result<(), SolverError> {
    let f = primitives::select::<D>(eff)?;
    let f = |par: &primitives::Params, ai: &primitives::A| f.eval(par, ai);
    let n = p.len();
    let Particles {
        rho,
        u,
        bevol,
        psi_ev,
        p: pressure,
        cs,
        vwave,
        b,
        c_h,
        psi,
        f_borve,
        ..
    } = p;
    let inp = primitives::Inputs { rho, u, bevol, psi_ev };
    inp.check_len(n)?;
    (
        pressure.par_chunks_mut(COPY_CHUNK),
        cs.par_chunks_mut(COPY_CHUNK),
        vwave.par_chunks_mut(COPY_CHUNK),
        b.par_chunks_mut(COPY_CHUNK),
        c_h.par_chunks_mut(COPY_CHUNK),
        psi.par_chunks_mut(COPY_CHUNK),
        f_borve.par_chunks_mut(COPY_CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (pr, cs, vwave, b, c_h, psi, f_borve))| {
            for i in 0..pr.len() {
                let o = f(par, &inp.load_a(c * COPY_CHUNK + i));
                pr[i] = o.P;
                cs[i] = o.cs;
                vwave[i] = o.vwave;
                if mhd {
                    b[i] = o.B;
                    c_h[i] = o.c_h;
                    psi[i] = o.psi;
                    f_borve[i] = o.f_borve;
                }
            }
        });
    Ok(())
}

/// Newton-Raphson on rho_sum(h) = m (hfact/h)^d, steps limited to [0.8 h, 1.2 h] (Phantom),
/// with a bisection fallback; returns (h, density outputs at h, iterations).
#[allow(clippy::too_many_arguments)]
fn solve_h<const D: usize>(
    a: usize,
    inp: &density::Inputs,
    bnd: &Boundary,
    grid: &LazyGrid<D>,
    initial: &[u32],
    initial_reach: f64,
    eval: &density::Form,
    hfact: f64,
    tol: f64,
    radius: f64,
) -> Result<(f64, density::Out, usize), SolverError> {
    let mut ai = inp.load_a(a);
    let m = inp.m[a];
    let h0 = ai.h;
    // the step's list holds every particle within R h_margin h0
    // the step's list is used in place; a copy is made only when h outgrows it
    let mut cand: Vec<u32> = Vec::new();
    let mut owned = false;
    let mut cand_h = initial_reach;
    let gather = |h: f64, cand: &mut Vec<u32>, cand_h: &mut f64| {
        cand.clear();
        *cand_h = 1.25 * h;
        let r2max = (radius * *cand_h).powi(2);
        grid.get()
            .gather(inp.x, bnd, a, radius * *cand_h, |_, r2| r2 < r2max, cand);
    };
    let rhoh = |h: f64| rho_of_h::<D>(m, h, hfact);
    let mut h = h0;
    for it in 0..60 {
        if h > cand_h {
            gather(h, &mut cand, &mut cand_h);
            owned = true;
        }
        ai.h = h;
        let list: &[u32] = if owned { &cand } else { initial };
        let out = eval.eval(inp, &density::Params {}, bnd, &ai, list);
        let f = out.rho - rhoh(h);
        let fp = out.drhodh + D as f64 * rhoh(h) / h;
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take this branch: the negated comparison is true for it
        if !(fp > 0.0) || !f.is_finite() {
            break;
        }
        let hn = (h - f / fp).clamp(0.8 * h, 1.2 * h);
        if (hn - h).abs() < tol * h0 && out.omega > 0.0 {
            return Ok((h, out, it + 1));
        }
        h = hn;
    }
    // bisection on f(h) = rho_sum(h) - rho(h): negative for small h, positive for large h
    if !owned {
        cand = initial.to_vec();
    }
    let f_at = |h: f64, cand: &mut Vec<u32>, cand_h: &mut f64| {
        if h > *cand_h || h < 0.5 * *cand_h {
            gather(h, cand, cand_h);
        }
        let mut ai2 = ai;
        ai2.h = h;
        let out = eval.eval(inp, &density::Params {}, bnd, &ai2, cand);
        (out.rho - rhoh(h), out)
    };
    let (mut lo, mut hi) = (h0, h0);
    let mut k = 0;
    while f_at(lo, &mut cand, &mut cand_h).0 > 0.0 && k < 60 {
        lo *= 0.7;
        k += 1;
    }
    while f_at(hi, &mut cand, &mut cand_h).0 < 0.0 && k < 120 {
        hi *= 1.4;
        k += 1;
    }
    if k >= 120 {
        return Err(SolverError::SmoothingLength {
            particle: a,
            h: h0,
            detail: "no bracket for the root of rho(h)".into(),
        });
    }
    for it in 0..200 {
        let mid = 0.5 * (lo + hi);
        let (f, out) = f_at(mid, &mut cand, &mut cand_h);
        if (hi - lo) < tol * h0 {
            if out.omega > 0.0 && out.rho > 0.0 {
                return Ok((mid, out, 60 + it));
            }
            break;
        }
        if f > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Err(SolverError::SmoothingLength {
        particle: a,
        h: h0,
        detail: "neither Newton-Raphson nor bisection converged".into(),
    })
}

/// Largest displacement since the Verlet list was built (infinite if there is none).
fn verlet_drift<const D: usize>(ws: &Workspace, x: &[[f64; 3]], bnd: &Boundary) -> f64 {
    if ws.cand_x.len() != x.len() || ws.cand.len() != x.len() {
        return f64::INFINITY;
    }
    x.par_iter()
        .zip(&ws.cand_x)
        .map(|(a, b)| bnd.r2::<D>(a, b))
        .reduce(|| 0.0, f64::max)
        .sqrt()
}

/// Fill `ws.drift`: for each particle a, a bound on |d_a - d_b| (d the displacement since the
/// list was built) over every b that can be within R max(h_a, h_b) of a while the list covers
/// a. Returns the largest displacement dmax (infinite if there is no list).
///
/// Why it is enough: take a pair within R h_a now, with h_a >= h_b, and a list that covers a
/// (R h_a + drift_a <= R M h_a0, M = h_margin). At the build the pair was within
/// r_ab + |d_a - d_b| < R h_a + 2 dmax <= R M h_a0 + 2 dmax, so b is among the particles the
/// bound ranges over; then r_ab0 <= r_ab + |d_a - d_b| < R h_a + drift_a <= R M h_a0, and the
/// list holds the pair. The plain Verlet test takes 2 dmax for every particle: in the 2D
/// Orszag-Tang run, where neighbours move together, the bound here is 4 to 6 times smaller,
/// and a list with a margin of 1.08 lasts two steps where the plain test rebuilds it every step.
/// In 3D the plain test is used: in the Orszag-Tang slab the bound (over 3 x 3 x 3 cells at
/// least R M h wide) saves no rebuild at any margin up to 1.1, and would cost a pass a step.
fn relative_drift<const D: usize>(ws: &mut Workspace, x: &[[f64; 3]], dom: &Domain, radius: f64) -> f64 {
    let dmax = verlet_drift::<D>(ws, x, &dom.bnd);
    let margin = ws.margin::<D>();
    ws.drift.clear();
    if !dmax.is_finite() || dmax == 0.0 || D == 3 {
        ws.drift.resize(x.len(), 2.0 * dmax);
        return dmax;
    }
    let (x0, h0, bnd) = (&ws.cand_x, &ws.cand_h, &dom.bnd);
    let far = |i: usize| radius * margin * h0[i] + 2.0 * dmax;
    // cells as wide as the farthest reach, so that each cell's 3^D block holds every
    // particle within reach of its members (and the grid is a function of the list's origin
    // and the positions: a restart gets the same bounds)
    let far_max = radius * margin * h0.iter().copied().fold(0.0, f64::max) + 2.0 * dmax;
    let grid = CellGrid::<D>::build(x0, bnd, dom.lo, far_max);
    let moved = |i: usize| {
        let mut d = [0.0; 3];
        for k in 0..D {
            d[k] = bnd.wrap(k, x[i][k] - x0[i][k]);
        }
        d
    };
    grid.spread_bounds(moved, far, &mut ws.drift);
    // each bound is also at most 2 dmax (a box's corner can lie further)
    for d in ws.drift.iter_mut() {
        *d = d.min(2.0 * dmax);
    }
    dmax
}

/// Does the list still hold every pair within R max(h_a, h_b)? It does if for every a,
/// R h_a + drift_a <= R h_margin h_a0 (`relative_drift`).
fn verlet_covers<const D: usize>(ws: &Workspace, h: &[f64], radius: f64) -> bool {
    ws.drift.len() == h.len()
        && ws.cand_h.len() == h.len()
        && h.iter()
            .zip(&ws.cand_h)
            .zip(&ws.drift)
            .all(|((h, &h0), &d)| radius * h + d <= radius * ws.margin::<D>() * h0)
}

/// A cell grid built on first use, with cells R h_margin hmean wide.
struct LazyGrid<'a, const D: usize> {
    grid: std::sync::OnceLock<CellGrid<D>>,
    x: &'a [[f64; 3]],
    h: &'a [f64],
    dom: &'a Domain,
    /// cell size over the mean h
    min_cell: f64,
}

impl<const D: usize> LazyGrid<'_, D> {
    fn get(&self) -> &CellGrid<D> {
        self.grid.get_or_init(|| {
            let hmean = self.h.iter().sum::<f64>() / self.h.len().max(1) as f64;
            CellGrid::<D>::build(self.x, &self.dom.bnd, self.dom.lo, self.min_cell * hmean)
        })
    }
}

/// The Verlet list of positions `x` and smoothing lengths `h` (the particles' own, or a
/// snapshot's `list_origin`), for a kernel of support radius `radius`.
fn rebuild_verlet<const D: usize>(ws: &mut Workspace, x: &[[f64; 3]], h: &[f64], dom: &Domain, radius: f64) {
    let hmean = h.iter().sum::<f64>() / h.len().max(1) as f64;
    let margin = ws.margin::<D>();
    let grid = CellGrid::<D>::build(x, &dom.bnd, dom.lo, radius * hmean * margin);
    ws.cand = grid.list(h, radius * margin, &dom.bnd, PairRule::MaxH);
    // into the buffers already held: the list is rebuilt at most steps
    ws.cand_x.clear();
    ws.cand_x.extend_from_slice(x);
    ws.cand_h.clear();
    ws.cand_h.extend_from_slice(h);
    // nothing has moved since
    ws.drift.clear();
    ws.drift.resize(x.len(), 0.0);
    ws.list_builds += 1;
}

fn check_finite(p: &Particles) -> Result<(), SolverError> {
    let checks = |a: usize| -> [(&'static str, f64); 5] {
        [
            ("density", p.rho[a]),
            ("acceleration", p.dvdt[a][0] + p.dvdt[a][1] + p.dvdt[a][2]),
            ("du/dt", p.dudt[a]),
            ("d(B/rho)/dt", p.dbevol[a][0] + p.dbevol[a][1] + p.dbevol[a][2]),
            ("d(psi)/dt", p.dpsi[a]),
        ]
    };
    // the first bad particle, found in parallel (the lowest index: the report is deterministic),
    // a chunk at a time with one branch per particle (cheaper than rayon's find_first over
    // single particles)
    let n = p.len();
    let bad = (0..n.div_ceil(COPY_CHUNK))
        .into_par_iter()
        .filter_map(|c| {
            // `&`, not `&&`: every check of a particle without a branch between them, and
            // a check added to `checks` is in the scan without a change here
            (c * COPY_CHUNK..((c + 1) * COPY_CHUNK).min(n))
                .find(|&a| !checks(a).iter().fold(true, |ok, (_, v)| ok & v.is_finite()))
        })
        .find_first(|_| true);
    match bad.and_then(|a| checks(a).into_iter().find(|(_, v)| !v.is_finite()).map(|q| (a, q))) {
        Some((particle, (quantity, value))) => Err(SolverError::NonFinite {
            particle,
            quantity,
            value,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_density_loop_computes_only_the_velocity_gradients_a_run_reads() {
        let with_switch = |gradients: bool| {
            let mut ph = Physics::mhd_default();
            ph.gradients = gradients;
            if let Some(v) = ph.viscosity.as_mut() {
                v.switch = ViscositySwitch::MorrisMonaghan {
                    alpha_min: 0.1,
                    alpha_max: 1.0,
                };
            }
            ph
        };
        let dens = |ph: &Physics| {
            let d = LoopEffects::of(ph).density;
            (d.velocity_divergence, d.velocity_curl)
        };
        // fixed alpha, no gradients output: neither
        assert_eq!(dens(&Physics::mhd_default()), (false, false));
        // the Morris-Monaghan switch reads div v, and nothing reads curl v
        assert_eq!(dens(&with_switch(false)), (true, false));
        // the gradients output has both, with or without the switch
        assert_eq!(dens(&with_switch(true)), (true, true));
        let mut ph = Physics::mhd_default();
        ph.gradients = true;
        assert_eq!(dens(&ph), (true, true));
    }

    #[test]
    fn the_finite_check_names_the_first_bad_particle_in_index_order() {
        // three chunks of the scan; bad values in the last and the middle chunk
        let n = 2 * COPY_CHUNK + 100;
        let mut p = Particles::new(vec![[0.0; 3]; n], vec![1.0; n], vec![0.1; n]);
        p.rho.iter_mut().for_each(|r| *r = 1.0);
        assert!(check_finite(&p).is_ok(), "finite state refused");
        p.dbevol[2 * COPY_CHUNK + 7][1] = f64::INFINITY;
        p.dudt[COPY_CHUNK + 3] = f64::NAN;
        match check_finite(&p) {
            Err(SolverError::NonFinite { particle, quantity, .. }) => {
                assert_eq!((particle, quantity), (COPY_CHUNK + 3, "du/dt"));
            }
            other => panic!("expected a non-finite du/dt, got {other:?}"),
        }
    }
}

/// The primitives loop's parameters for an EOS (c_h_global 0: the caller sets it).
fn primitives_params(eos: &Eos, over_clean: f64) -> primitives::Params {
    let (gamma, cs_iso) = match eos {
        Eos::Adiabatic { gamma } => (*gamma, 0.0),
        Eos::Isothermal { cs } => (1.0, *cs),
        Eos::Barotropic(b) => (1.0, b.cs0),
    };
    let (k, g) = match eos {
        Eos::Barotropic(b) => (b.constants(), b.gamma),
        _ => ([0.0; 12], [1.0; 4]),
    };
    primitives::Params {
        gamma,
        cs_iso,
        over_clean,
        c_h_global: 0.0,
        baro_rho_t: k[0],
        baro_rho_0: k[1],
        baro_rho_1: k[2],
        baro_rho_2: k[3],
        baro_rho_3: k[4],
        baro_rho_4: k[5],
        baro_k_med: k[6],
        baro_e_join: k[7],
        baro_k0: k[8],
        baro_k2: k[9],
        baro_k3: k[10],
        baro_k4: k[11],
        baro_g1: g[0],
        baro_g2: g[1],
        baro_g3: g[2],
        baro_g4: g[3],
    }
}

#[cfg(test)]
mod barotropic_tests;
