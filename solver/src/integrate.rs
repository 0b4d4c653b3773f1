//! Kick-drift-kick leapfrog (SPEC.md 5, Phantom's sequence without the velocity-error
//! iteration): every evolved variable (v, u, B/rho, the cleaning field, alpha) gets the same
//! kicks. Each particle is kicked on its own step of the time-step hierarchy (`crate::blocks`):
//! with global steps, all on one.
use crate::blocks::{self, Blocks};
use crate::config::*;
use crate::derivs::{evaluate, Domain, SolverError, Workspace};
use crate::kernels::KernelKind;
use crate::ordering::{hilbert_order, scattered_share};
use crate::pair_kicks::{pair_kicks, Kick, PairForces};
use crate::particles::Particles;
use crate::plan::{AlphaUpdate, Plan};
use crate::rt::NeighbourList;
use rayon::prelude::*;
use std::time::Instant;

/// A research operator plugged in from outside the solver: it runs after the solver's own
/// loops at every derivative evaluation, on the same neighbour list (every pair within
/// R max(h_a, h_b) and some beyond it: skip those by distance, as generated loops do), and adds to the rates
/// (for example a generated loop for a physical resistivity, run with the run's kernel:
/// `with_kernel!(kernel, K => my_loop::run::<K, D>(..))`). The solver's loops are not edited
/// to add one.
pub trait Extension<const D: usize>: Send {
    fn name(&self) -> &str;
    fn add_rates(
        &mut self,
        kernel: KernelKind,
        p: &mut Particles,
        nl: &NeighbourList,
        domain: &Domain,
    ) -> Result<(), SolverError>;
}

/// A running simulation in D dimensions: the state and its advance (a `Run`, which it
/// derefs to: `sim.p`, `sim.t`, `sim.timestep()`), plus the extensions plugged into it.
/// Its methods are thin: the work is in `Run`, compiled once in this crate for every
/// dimension, so that a crate that steps a `Simulation<D>` does not compile the solver again.
pub struct Simulation<const D: usize> {
    run: Run,
    pub extensions: Vec<Box<dyn Extension<D>>>,
}

impl<const D: usize> std::ops::Deref for Simulation<D> {
    type Target = Run;
    fn deref(&self) -> &Run {
        &self.run
    }
}

impl<const D: usize> std::ops::DerefMut for Simulation<D> {
    fn deref_mut(&mut self) -> &mut Run {
        &mut self.run
    }
}

impl<const D: usize> Simulation<D> {
    /// Set up, with the kernel `numerics.kernel`, and evaluate the first derivatives. With
    /// the Cullen-Dehnen switch, twice (Phantom's start-up): the second has the accelerations
    /// that D(div v)/Dt needs, and alpha starts at the larger of alpha_min and its target.
    pub fn new(p: Particles, physics: Physics, numerics: Numerics, domain: Domain) -> Result<Self, SolverError> {
        let mut s = Simulation {
            run: Run::new(D, p, physics, numerics, domain)?,
            extensions: Vec::new(),
        };
        s.evaluate()?;
        if s.run.plan()?.evolved.alpha == Some(AlphaUpdate::Target) {
            s.evaluate()?;
            let p = &mut s.run.p;
            p.alpha.iter_mut().zip(&p.alpha_loc).for_each(|(a, &t)| *a = a.max(t));
        }
        Ok(s)
    }

    /// Every derivative: the solver's loops, then the extensions'.
    pub fn evaluate(&mut self) -> Result<(), SolverError> {
        self.evaluate_due(None)
    }

    /// The derivatives of the particles due (`None`: all).
    fn evaluate_due(&mut self, due: Option<&[u32]>) -> Result<(), SolverError> {
        self.run.evaluate_loops(due)?;
        if self.run.numerics.time_steps == TimeSteps::Individual {
            self.run.keep_loop_inputs(due);
        }
        let kernel = self.run.numerics.kernel;
        if due.is_some() && !self.extensions.is_empty() {
            return Err(SolverError::Variant(format!(
                "the extension `{}` adds rates to every particle: it needs `time_steps = \"global\"`",
                self.extensions[0].name()
            )));
        }
        for e in &mut self.extensions {
            e.add_rates(kernel, &mut self.run.p, self.run.ws.force_list(), &self.run.domain)?;
        }
        Ok(())
    }

    /// The run without its extensions (its state, to keep).
    pub fn into_run(self) -> Run {
        self.run
    }

    /// Plug in an extension and re-evaluate the rates with it.
    pub fn add_extension(&mut self, e: Box<dyn Extension<D>>) -> Result<(), SolverError> {
        self.extensions.push(e);
        self.evaluate()
    }

    /// One KDK step of size dt for every particle (a block of one global step).
    pub fn step(&mut self, dt: f64) -> Result<(), SolverError> {
        self.substep(Some(dt), f64::INFINITY, true)
    }

    /// One step towards the time `limit` (not beyond it) in the run's time-step scheme: a
    /// global step of the smallest particle step, or the substep to the next tick at which a
    /// particle is due. Returns the time advanced.
    pub fn advance(&mut self, limit: f64) -> Result<f64, SolverError> {
        let t = self.run.t;
        if limit <= t || limit.is_nan() {
            return Err(SolverError::Variant(format!(
                "cannot step towards t = {limit}: the run is already at t = {t}"
            )));
        }
        match self.run.numerics.time_steps {
            TimeSteps::Global => {
                let dt = self.run.checked_timestep()?.min(limit - t).max(1e-300);
                self.step(dt)?;
            }
            TimeSteps::Individual => self.substep(None, limit, true)?,
        }
        Ok(self.run.t - t)
    }

    /// One substep of the cleaning subsystem alone with individual time steps (the fluid
    /// frozen, as in `cleaning_step`), towards the time `limit`. Returns the time advanced.
    pub fn cleaning_advance(&mut self, limit: f64) -> Result<f64, SolverError> {
        let t = self.run.t;
        self.substep(None, limit, false)?;
        Ok(self.run.t - t)
    }

    /// One KDK step of the cleaning subsystem alone (TPB16's machine-precision test): the
    /// fluid is frozen (positions, velocities, u fixed) and only B/rho and psi evolve.
    pub fn cleaning_step(&mut self, dt: f64) -> Result<(), SolverError> {
        self.substep(Some(dt), f64::INFINITY, false)
    }

    /// One substep of the hierarchy (`Run::begin_substep`), the derivatives of the particles
    /// due, and their second half kick.
    fn substep(&mut self, global_dt: Option<f64>, limit: f64, fluid: bool) -> Result<(), SolverError> {
        let sub = self.run.begin_substep(global_dt, limit, fluid)?;
        self.evaluate_due(sub.due.as_deref())?;
        self.run.finish_substep(&sub)
    }
}

/// The state of a run and what advances it, in any dimension (`dim`): particles, time, the
/// plan of its scheme and the work space its loops keep.
pub struct Run {
    dim: usize,
    pub p: Particles,
    pub physics: Physics,
    pub numerics: Numerics,
    pub domain: Domain,
    pub t: f64,
    pub steps: u64,
    pub ws: Workspace,
    /// the scheme of `physics` and `numerics.kernel`, and the two it was made from (remade
    /// when either changes)
    plan: (Plan, Physics, KernelKind),
    /// each particle's half-kicked values of its current step
    pub half: Vec<HalfStep>,
    /// where each particle's step stands in the time-step hierarchy
    pub blocks: Blocks,
    /// particle updates (evaluations of one particle's rates) since the run began
    pub updates: u64,
    /// the first timestep `checked_timestep` gave (0 before it)
    first_dt: f64,
}

/// The closing weights of the pair kicks still to be given at a tick: each particle's own
/// in half ticks (zero for one not due) of the block of `block_length` they belong to.
#[derive(Clone, Copy)]
struct Closing<'a> {
    half_ticks: &'a [i64],
    block_length: f64,
}

/// One substep in flight: the tick it ends at and the particles due there (`None`: all).
pub struct Substep {
    at: u64,
    pub due: Option<Vec<u32>>,
    /// a global step (every particle on one step: no pair kicks)
    global: bool,
    /// the time the substep was to go no further than
    limit: f64,
    /// what is kicked, and whether the fluid moves (not for the cleaning subsystem alone)
    ev: crate::plan::Evolved,
    fluid: bool,
}

/// A timestep this fraction of the run's first means the run has gone unstable. A collapse
/// stiffens legitimately: `collapse_small`'s step falls from 0.075 at the start to 9e-7 at
/// 1.8e-5 g/cm^3 (1.2e-5x); its central blow-up beyond then took it to 9e-13 within 12 steps.
pub const DT_COLLAPSE: f64 = 1e-9;

/// `$f::<D>($args)` for the run's dimension.
macro_rules! in_dim {
    ($dim:expr, $f:ident($($arg:expr),*)) => {
        match $dim {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            _ => $f::<3>($($arg),*),
        }
    };
}

impl Run {
    fn new(
        dim: usize,
        p: Particles,
        physics: Physics,
        numerics: Numerics,
        domain: Domain,
    ) -> Result<Self, SolverError> {
        if !(1..=3).contains(&dim) {
            return Err(SolverError::Variant(format!("no solver in {dim}D (1, 2 or 3)")));
        }
        let plan = (
            Plan::new(&physics, numerics.kernel, dim)?,
            physics.clone(),
            numerics.kernel,
        );
        let n = p.len();
        let mut s = Run {
            dim,
            p,
            physics,
            numerics,
            domain,
            t: 0.0,
            steps: 0,
            ws: Workspace::default(),
            plan,
            half: vec![HalfStep::default(); n],
            blocks: Blocks::new(n),
            updates: 0,
            first_dt: 0.0,
        };
        if s.numerics.time_steps == TimeSteps::Individual && dim == 3 {
            s.ws.margin = crate::derivs::INDIVIDUAL_MARGIN_3D;
        }
        s.domain.wrap_positions(&mut s.p.x);
        if let Some(v) = &s.physics.viscosity {
            // Cullen-Dehnen starts at alpha_min and rises to its target (`Simulation::new`)
            let start = match v.switch {
                ViscositySwitch::CullenDehnen { alpha_min, .. } => alpha_min,
                _ => v.alpha,
            };
            s.p.alpha.iter_mut().for_each(|a| *a = start);
        }
        Ok(s)
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The scheme the run simulates (`crate::plan`).
    pub fn plan(&mut self) -> Result<&Plan, SolverError> {
        if self.plan.1 != self.physics || self.plan.2 != self.numerics.kernel {
            self.plan = (
                Plan::new(&self.physics, self.numerics.kernel, self.dim)?,
                self.physics.clone(),
                self.numerics.kernel,
            );
        }
        Ok(&self.plan.0)
    }

    /// The support radius of the run's kernel, in h.
    pub fn radius(&self) -> f64 {
        self.numerics.kernel.radius()
    }

    /// The derivatives of the solver's own loops (a `Simulation` adds its extensions'), of
    /// the particles `due` (`None`: all).
    pub fn evaluate_loops(&mut self, due: Option<&[u32]>) -> Result<(), SolverError> {
        let plan = *self.plan()?;
        let Run {
            p,
            physics,
            numerics,
            domain,
            ws,
            ..
        } = self;
        in_dim!(self.dim, evaluate(p, physics, &plan, numerics, domain, ws, due))?;
        if let Some(g) = &physics.gravity {
            if self.dim != 3 {
                return Err(SolverError::Variant(format!(
                    "self-gravity is 3D only; this run is {}D",
                    self.dim
                )));
            }
            let t = Instant::now();
            let method = crate::gravity::Method::Tree { theta: g.opening_angle };
            crate::with_kernel!(numerics.kernel, K => crate::gravity::add_accelerations::<K>(p, &domain.bnd, ws.force_list(), method, due));
            ws.times.gravity += t.elapsed().as_secs_f64();
        }
        Ok(())
    }

    /// Build the neighbour list from the positions and h of a snapshot's `list_origin`, as
    /// the run that wrote it had built its own (a restart).
    pub fn rebuild_list_from(&mut self, origin: crate::derivs::ListOrigin<'_>) {
        let (r, dom, ws) = (self.radius(), &self.domain, &mut self.ws);
        match self.dim {
            1 => ws.rebuild_list_from::<1>(origin, dom, r),
            2 => ws.rebuild_list_from::<2>(origin, dom, r),
            _ => ws.rebuild_list_from::<3>(origin, dom, r),
        }
    }

    /// Mean number of neighbours within R max(h_a, h_b) (a statistic).
    pub fn mean_neighbours(&self) -> f64 {
        let (x, h, r, bnd) = (&self.p.x, &self.p.h, self.radius(), &self.domain.bnd);
        let ws = &self.ws;
        match self.dim {
            1 => ws.mean_neighbours::<1>(x, h, r, bnd),
            2 => ws.mean_neighbours::<2>(x, h, r, bnd),
            _ => ws.mean_neighbours::<3>(x, h, r, bnd),
        }
    }

    /// Bytes held by the run's arrays: particles, workspace (with the neighbour list), half step.
    pub fn bytes(&self) -> usize {
        self.p.bytes() + self.ws.bytes() + self.half.capacity() * std::mem::size_of::<HalfStep>() + self.blocks.bytes()
    }

    /// Global timestep: Courant (with the cleaning speed), force and cleaning criteria.
    pub fn timestep(&self) -> f64 {
        // a minimum is exact in any order: the same dt with any number of threads
        (0..self.p.len())
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|a| self.particle_timestep(a))
            .reduce(|| f64::INFINITY, f64::min)
    }

    /// The particle updates a step of `dt` would take if every particle stepped on the step
    /// its own criteria allow now, unlimited by its neighbours: (unrounded, the sum of
    /// min(dt / dt_a, 1); rounded, with dt_a rounded down to dt times a power of two). Summed
    /// over a global run's steps, an estimate of the fewest updates an individual-step
    /// scheme, and a power-of-two one built on the smallest step, could make on that run.
    pub fn updates_at_own_steps(&self, dt: f64) -> (f64, f64) {
        (0..self.p.len())
            .map(|a| {
                let own = self.particle_timestep(a);
                let mut rounded = dt;
                while 2.0 * rounded <= own && rounded < dt * blocks::TICKS as f64 {
                    rounded *= 2.0;
                }
                ((dt / own).min(1.0), dt / rounded)
            })
            .fold((0.0, 0.0), |s, x| (s.0 + x.0, s.1 + x.1))
    }

    /// The timestep particle a allows.
    fn particle_timestep(&self, a: usize) -> f64 {
        let p = &self.p;
        let c = self.numerics.courant;
        let mut dt = f64::INFINITY;
        let h = p.h[a];
        let vs = p.vsig_max[a].max(p.vwave[a]);
        if vs > 0.0 {
            dt = dt.min(c * h / vs);
        }
        if let Some(cl) = &self.physics.cleaning {
            let ch = p.c_h[a].max(cl.over_clean * p.vwave[a]);
            if ch > 0.0 {
                dt = dt.min(c * h / ch);
            }
        }
        let acc = (p.dvdt[a][0].powi(2) + p.dvdt[a][1].powi(2) + p.dvdt[a][2].powi(2)).sqrt();
        if acc > 0.0 {
            dt = dt.min(self.numerics.force_factor * (h / acc).sqrt());
        }
        dt
    }

    /// The timestep, or an error once it has collapsed to `DT_COLLAPSE` of the run's first:
    /// then the run is unstable somewhere (the error names the particle and its state).
    pub fn checked_timestep(&mut self) -> Result<f64, SolverError> {
        let dt = self.timestep();
        self.check_collapse(dt, |run| {
            (0..run.p.len())
                .min_by(|&a, &b| run.particle_timestep(a).total_cmp(&run.particle_timestep(b)))
                .unwrap_or(0)
        })?;
        Ok(dt)
    }

    /// An error if `dt`, the smallest step of a particle (`which` finds it), is not finite or
    /// has fallen below `DT_COLLAPSE` of the run's first.
    fn check_collapse(&mut self, dt: f64, which: impl Fn(&Run) -> usize) -> Result<(), SolverError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SolverError::NonFinite {
                particle: which(self),
                quantity: "timestep",
                value: dt,
            });
        }
        if self.first_dt == 0.0 {
            self.first_dt = dt;
        }
        if dt < DT_COLLAPSE * self.first_dt {
            let a = which(self);
            let p = &self.p;
            let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            return Err(SolverError::TimestepCollapse {
                particle: a,
                dt,
                first_dt: self.first_dt,
                state: format!(
                    "h = {:.3e}, rho = {:.3e}, |v| = {:.3e}, |dv/dt| = {:.3e}, v_sig = {:.3e}, |B| = {:.3e}",
                    p.h[a],
                    p.rho[a],
                    norm(p.v[a]),
                    norm(p.dvdt[a]),
                    p.vsig_max[a],
                    norm(p.b[a])
                ),
            });
        }
        Ok(())
    }

    /// Re-sort the particles along a Hilbert curve (`crate::ordering`). The rates move with
    /// their particles, so the step goes on as before; the neighbour list, which names
    /// particles by place, is rebuilt at the next evaluation.
    pub fn reorder(&mut self) {
        let t = Instant::now();
        let order = in_dim!(self.dim, hilbert_order(&self.p.x));
        self.p
            .permute(&order)
            .expect("hilbert_order gives a permutation of the particles");
        if self.half.len() == order.len() {
            self.half = order.iter().map(|&i| self.half[i as usize]).collect();
        }
        if self.blocks.level.len() == order.len() {
            self.blocks.permute(&order);
        }
        self.ws.forget_list();
        self.ws.times.neighbours += t.elapsed().as_secs_f64();
    }

    /// The first half of a substep: a new block if the last is over (with the re-sort where
    /// due), new steps for the particles whose step ended (their levels, the limiter, the
    /// neighbours it wakes, their first half kick), the drift of every particle to the next
    /// tick at which one is due and the prediction of every evolved value there. With
    /// `global_dt`, a block of one step of that size for all; else the block is at most as
    /// long as the longest particle step and ends no later than `limit`.
    fn begin_substep(&mut self, global_dt: Option<f64>, limit: f64, fluid: bool) -> Result<Substep, SolverError> {
        let n = self.p.len();
        if self.blocks.level.len() != n {
            self.blocks = Blocks::new(n);
        }
        self.half.resize(n, HalfStep::default());
        if global_dt.is_some() && !self.blocks.synced() {
            return Err(SolverError::Variant(format!(
                "the run is in the middle of a block of individual time steps (it began at t = {}): continue it with `time_steps = \"individual\"`",
                self.blocks.t0
            )));
        }
        if self.blocks.over() || global_dt.is_some() {
            // a global step may follow a block of individual ones that none has stepped
            // into: it drops that block's pair kicks
            if global_dt.is_some() {
                self.half.iter_mut().for_each(|hs| hs.open_pairs = [0.0; 4]);
            }
            self.begin_block(global_dt, limit, fluid, None)?;
        } else {
            let end = self.blocks.time_at(blocks::TICKS);
            if self.blocks.tick == 0 && limit < end * (1.0 - 1e-12) {
                return Err(SolverError::Variant(format!(
                    "the block of individual steps that began at t = {} runs to t = {end}, beyond the time t = {limit} asked for: a run with individual steps goes on towards times that do not fall",
                    self.blocks.t0
                )));
            }
            self.new_steps_in_block(fluid, None)?;
        }
        if fluid && self.blocks.tick == 0 {
            self.resort_at_block_start(global_dt.is_some());
        }
        let t0 = Instant::now();
        let mut ev = self.plan()?.evolved;
        if !fluid {
            (ev.u, ev.alpha) = (false, None);
        }
        let at = self.blocks.next_tick();
        let (domain, blocks, pairs) = (&self.domain, &self.blocks, global_dt.is_none());
        in_dim!(
            self.dim,
            kick_drift(&mut self.p, &mut self.half, ev, fluid, domain, blocks, at, pairs)
        );
        let due: Vec<u32> = (0..n as u32).filter(|&a| self.blocks.end[a as usize] == at).collect();
        self.ws.times.integrate += t0.elapsed().as_secs_f64();
        Ok(Substep {
            at,
            due: (due.len() < n).then_some(due),
            global: global_dt.is_some(),
            limit,
            ev,
            fluid,
        })
    }

    /// A new block at the current time: every particle starts a step.
    /// `close`: the own closing weights of the pair kicks at this tick, if they are still
    /// to be given (`Run::pair_pass`).
    fn begin_block(
        &mut self,
        global_dt: Option<f64>,
        limit: f64,
        fluid: bool,
        close: Option<Closing<'_>>,
    ) -> Result<(), SolverError> {
        let n = self.p.len();
        let length = match global_dt {
            Some(dt) => {
                self.blocks.begin_block(self.t, dt);
                self.blocks.level.iter_mut().for_each(|l| *l = 0);
                dt
            }
            None => {
                // each particle's step, at most twice its last
                let dts: Vec<f64> = (0..n)
                    .into_par_iter()
                    .with_min_len(CHUNK)
                    .map(|a| self.particle_timestep(a).min(2.0 * self.blocks.last_step(a)))
                    .collect();
                let smallest = dts.iter().copied().fold(f64::INFINITY, f64::min);
                self.check_collapse(smallest, |_| {
                    (0..n).min_by(|&a, &b| dts[a].total_cmp(&dts[b])).unwrap_or(0)
                })?;
                let longest = dts.iter().copied().fold(0.0, f64::max);
                let length = longest.min(limit - self.t).max(1e-300);
                self.blocks.begin_block(self.t, length);
                for (a, &dt) in dts.iter().enumerate() {
                    self.blocks.level[a] = blocks::level_for(dt, length, a)?;
                }
                let all: Vec<u32> = (0..n as u32).collect();
                blocks::limit_levels(&mut self.blocks.level, &all, self.ws.force_list());
                length
            }
        };
        for a in 0..n {
            self.blocks.end[a] = blocks::ticks_of(self.blocks.level[a]);
            self.blocks.planned[a] = self.blocks.end[a];
        }
        debug_assert!(length > 0.0);
        if global_dt.is_none() && fluid {
            self.pair_pass(&vec![true; n], close, true);
        }
        Ok(())
    }

    /// At a block's start, before any particle steps into it: re-sort the particles where
    /// due, by the step count (global steps; individual ones at every block) and the state,
    /// which a snapshot keeps, so that a restarted run re-sorts at the same steps. (A block
    /// begun where the last substep ended is re-sorted here, at the next one, so that the
    /// neighbour list stays valid between substeps.)
    fn resort_at_block_start(&mut self, global: bool) {
        let every = self.numerics.reorder_every;
        if every > 0 && (!global || self.steps.is_multiple_of(every)) {
            let t = Instant::now();
            let (x, h, r, bnd) = (&self.p.x, &self.p.h, self.radius(), &self.domain.bnd);
            let scattered = in_dim!(self.dim, scattered_share(x, h, r, bnd));
            self.ws.times.neighbours += t.elapsed().as_secs_f64();
            if scattered > crate::ordering::SCATTERED_LIMIT {
                self.reorder();
            }
        }
    }

    /// New steps, in mid-block, for the particles whose step ends now; and the neighbours
    /// they leave more than one level coarser cut short.
    fn new_steps_in_block(&mut self, fluid: bool, close: Option<Closing<'_>>) -> Result<(), SolverError> {
        let starting = self.blocks.starting();
        if starting.is_empty() {
            return Ok(());
        }
        let tick = self.blocks.tick;
        let length = self.blocks.length;
        let dts: Vec<f64> = starting
            .par_iter()
            .with_min_len(CHUNK)
            .map(|&a| {
                self.particle_timestep(a as usize)
                    .min(2.0 * self.blocks.last_step(a as usize))
            })
            .collect();
        let smallest = dts.iter().copied().fold(f64::INFINITY, f64::min);
        self.check_collapse(smallest, |_| {
            let i = (0..dts.len()).min_by(|&i, &j| dts[i].total_cmp(&dts[j])).unwrap_or(0);
            starting.get(i).map_or(0, |&a| a as usize)
        })?;
        let aligned = blocks::coarsest_at(tick);
        for (&a, &dt) in starting.iter().zip(&dts) {
            self.blocks.level[a as usize] = blocks::level_for(dt, length, a as usize)?.max(aligned);
        }
        let nl = self.ws.force_list();
        blocks::limit_levels(&mut self.blocks.level, &starting, nl);
        let mut mask = vec![false; self.p.len()];
        starting.iter().for_each(|&a| mask[a as usize] = true);
        let woken = blocks::to_wake(&self.blocks, &mask, nl);
        let ev = self.plan.0.evolved;
        for (b, level) in woken {
            self.wake(b as usize, level, ev, fluid);
        }
        for &a in &starting {
            let a = a as usize;
            self.blocks.start[a] = tick;
            self.blocks.end[a] = tick + blocks::ticks_of(self.blocks.level[a]);
            self.blocks.planned[a] = self.blocks.end[a];
        }
        if fluid {
            self.pair_pass(&mask, close, true);
        }
        Ok(())
    }

    /// Keep the velocity, u and alpha the last evaluation saw (`HalfStep::loop_v`) of the
    /// particles it evaluated (`due`; `None`: all). The others' stay as they were until their
    /// next evaluation.
    pub fn keep_loop_inputs(&mut self, due: Option<&[u32]>) {
        let p = &self.p;
        self.half.resize(p.len(), HalfStep::default());
        let keep =
            |(a, hs): (usize, &mut HalfStep)| (hs.loop_v, hs.loop_u, hs.loop_alpha) = (p.v[a], p.u[a], p.alpha[a]);
        match due {
            Some(due) => due.iter().for_each(|&a| keep((a as usize, &mut self.half[a as usize]))),
            None => self.half.par_iter_mut().enumerate().with_min_len(CHUNK).for_each(keep),
        }
    }

    /// Swap v, u and alpha of the particles `which` with those their last evaluation saw:
    /// twice, and all is as it was.
    fn swap_loop_inputs(&mut self, which: &[bool]) {
        let (p, half) = (&mut self.p, &mut self.half);
        for (a, _) in which.iter().enumerate().filter(|(_, &w)| w) {
            let hs = &mut half[a];
            std::mem::swap(&mut p.v[a], &mut hs.loop_v);
            std::mem::swap(&mut p.u[a], &mut hs.loop_u);
            std::mem::swap(&mut p.alpha[a], &mut hs.loop_alpha);
        }
    }

    /// The pair kicks at this tick (`crate::pair_kicks`), where the particles `due` end a
    /// step and start the next (their levels set, if `opening`): the closing weights `close`
    /// (`None`: given before), with the forces of the values their last evaluation saw. A
    /// particle due has its own closing kick from `kick_correct` and the difference added to
    /// its velocity; its own opening kick comes from `kick_drift`, and the difference is kept
    /// for it (`HalfStep::open_pairs`). A neighbour in mid-step gets its share, and each
    /// keeps what its prediction needs (`HalfStep::pair_own`).
    fn pair_pass(&mut self, due: &[bool], close: Option<Closing<'_>>, opening: bool) {
        let t = Instant::now();
        let n = due.len();
        let open: Vec<i64> = (0..n)
            .map(|a| {
                if opening && due[a] {
                    self.blocks.first_half_ticks(a)
                } else {
                    0
                }
            })
            .collect();
        let none;
        let (close, close_length) = match close {
            Some(c) => (c.half_ticks, c.block_length),
            None => {
                none = vec![0; n];
                (&none[..], 0.0)
            }
        };
        // a restart from a snapshot that keeps no list has none: one from the positions
        if self.ws.force_list().len() != n {
            let (x, h) = (self.p.x.clone(), self.p.h.clone());
            self.rebuild_list_from(crate::derivs::ListOrigin { x: &x, h: &h });
        }
        // the particles due were corrected since their evaluation
        self.swap_loop_inputs(due);
        let f = PairForces::new(
            &self.plan.0.force,
            crate::derivs::force_inputs(&self.p),
            &self.physics,
            &self.domain.bnd,
            self.ws.force_list(),
            self.plan.0.kernel.radius(),
        );
        let bl = &self.blocks;
        let close_span = |q: i64| blocks::quarter_ticks_of(close_length, q);
        let kicks = pair_kicks(&f, due, close, &open, close_span, |q| bl.quarter_ticks(q));
        self.swap_loop_inputs(due);
        let (tick, energy) = (self.blocks.tick, self.plan.0.evolved.u);
        if opening {
            for (hs, _) in self.half.iter_mut().zip(due).filter(|(_, &d)| d) {
                (hs.open_pairs, hs.pair_own, hs.pair_rate, hs.pair_kick) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
                hs.pair_tick = tick;
            }
        }
        for (a, mut k) in kicks {
            let a = a as usize;
            if !energy {
                (k.close[3], k.open[3], k.open_rate[3]) = (0.0, 0.0, 0.0);
            }
            let own = self.blocks.half_ticks(self.blocks.first_half_ticks(a));
            let hs = &mut self.half[a];
            if due[a] {
                for c in 0..3 {
                    self.p.v[a][c] += k.close[c];
                }
                self.p.u[a] += k.close[3];
                if opening {
                    // its pairs' first half kicks: its own weight's and these
                    (hs.open_pairs, hs.pair_own, hs.pair_rate) = (k.open, k.open_rate, k.open_rate);
                    for c in 0..4 {
                        hs.pair_kick[c] = k.open[c] + own * k.open_rate[c];
                    }
                }
            } else {
                for c in 0..3 {
                    hs.v[c] += k.close[c] + k.open[c];
                }
                hs.u += k.close[3] + k.open[3];
                if opening {
                    (hs.pair_rate, hs.pair_kick, hs.pair_tick) = (k.open_rate, k.open, tick);
                }
            }
        }
        self.ws.times.integrate += t.elapsed().as_secs_f64();
    }

    /// Cut particle b's step short, to end at the next tick of `level`: the first half kicks
    /// of B/rho, psi and alpha become those of the shorter step; v and u keep theirs, and
    /// their second half kick is the shorter step less it (`Blocks::closing_half_ticks`).
    fn wake(&mut self, b: usize, level: u8, ev: crate::plan::Evolved, fluid: bool) {
        let bl = &mut self.blocks;
        let end = blocks::next_on(level, bl.tick).min(bl.end[b]);
        bl.level[b] = level;
        if end == bl.end[b] {
            return;
        }
        // half the step's shortening; v and u keep their first half kick, which their
        // closing weights complete (`crate::pair_kicks`)
        let cut = 0.5 * (bl.span(bl.end[b] - bl.start[b]) - bl.span(end - bl.start[b]));
        bl.end[b] = end;
        let (p, hs) = (&mut self.p, &mut self.half[b]);
        if ev.b {
            for k in 0..3 {
                hs.bevol[k] -= cut * p.dbevol[b][k];
            }
        }
        if ev.psi {
            hs.psi -= cut * p.dpsi[b];
        }
        if let (Some(AlphaUpdate::Rate { min, max }), true) = (ev.alpha, fluid) {
            hs.alpha = (hs.alpha - cut * p.dalpha[b]).clamp(min, max);
        }
    }
}

/// Every particle to tick `at` of the block: the first half kick of those whose step starts
/// now, the drift of all with their half-step velocity, the prediction of every evolved value
/// at `at` with the rates of the step's start, and the predicted h of those due at `at`; with
/// `pairs` (individual steps), also h and the density of those in mid-step, and v and u
/// with their pairs on other levels extrapolated apart. Without `fluid`, positions,
/// velocities and h stay as they are.
#[allow(clippy::too_many_arguments)]
fn kick_drift<const D: usize>(
    p: &mut Particles,
    half: &mut [HalfStep],
    ev: crate::plan::Evolved,
    fluid: bool,
    domain: &Domain,
    bl: &Blocks,
    at: u64,
    pairs: bool,
) {
    let (mhd, clean, energy, mm) = (ev.b, ev.psi, ev.u, ev.alpha);
    let Particles {
        x,
        v,
        u,
        bevol,
        psi_ev,
        alpha,
        h,
        dvdt,
        dudt,
        dbevol,
        dpsi,
        dalpha,
        rho,
        drhodt,
        d2hdt2,
        alpha_loc,
        cs,
        ..
    } = p;
    let (dvdt, dudt, dbevol, dpsi, dalpha, drhodt, d2hdt2) =
        (&*dvdt, &*dudt, &*dbevol, &*dpsi, &*dalpha, &*drhodt, &*d2hdt2);
    let (alpha_loc, cs) = (&*alpha_loc, &*cs);
    let drift = bl.span(at - bl.tick);
    (
        half.par_chunks_mut(CHUNK),
        x.par_chunks_mut(CHUNK),
        v.par_chunks_mut(CHUNK),
        u.par_chunks_mut(CHUNK),
        bevol.par_chunks_mut(CHUNK),
        psi_ev.par_chunks_mut(CHUNK),
        alpha.par_chunks_mut(CHUNK),
        h.par_chunks_mut(CHUNK),
        rho.par_chunks_mut(CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (half, x, v, u, bevol, psi_ev, alpha, h, rho))| {
            for i in 0..half.len() {
                let a = c * CHUNK + i;
                let hs = &mut half[i];
                let (start, end) = (bl.start[a], bl.end[a]);
                let dt = bl.span(end - start);
                let hdt = 0.5 * dt;
                if start == bl.tick {
                    // the step starts: its first half kick
                    // with the pair kicks' difference from its own (`Run::pair_pass`)
                    if fluid {
                        for k in 0..3 {
                            hs.v[k] = v[i][k] + hdt * dvdt[a][k] + hs.open_pairs[k];
                        }
                    }
                    if energy {
                        hs.u = u[i] + hdt * dudt[a] + hs.open_pairs[3];
                    }
                    hs.open_pairs = [0.0; 4];
                    if mhd {
                        for k in 0..3 {
                            hs.bevol[k] = bevol[i][k] + hdt * dbevol[a][k];
                        }
                    }
                    if clean {
                        hs.psi = psi_ev[i] + hdt * dpsi[a];
                    }
                    match mm {
                        Some(AlphaUpdate::Rate { min, max }) => hs.alpha = (alpha[i] + hdt * dalpha[a]).clamp(min, max),
                        Some(AlphaUpdate::Target) => {
                            // up to the target, else an implicit decay towards it over
                            // h/(0.1 c_s), with the values of the last evaluation (Phantom)
                            let (target, decay) = (alpha_loc[a], 0.1 * cs[a] / h[i]);
                            alpha[i] = if alpha[i] < target {
                                target
                            } else {
                                (alpha[i] + dt * target * decay) / (1.0 + dt * decay)
                            };
                        }
                        None => {}
                    }
                    hs.hdot = rate_of_h::<D>(h[i], rho[i], drhodt[a]);
                    (hs.h0, hs.rho0) = (h[i], rho[i]);
                }
                // the values at `at`, predicted with the step's first rates
                let w = bl.span(at - start) - hdt;
                // v's and u's first half kick was for the planned step (`wake` leaves it)
                let wv = bl.span(at - start) - bl.half_ticks(bl.first_half_ticks(a));
                if fluid {
                    for k in 0..D {
                        x[i][k] += drift * hs.v[k];
                    }
                    for k in 0..3 {
                        v[i][k] = hs.v[k] + wv * (dvdt[a][k] - hs.pair_own[k]) - hs.pair_kick[k]
                            + bl.span(at - hs.pair_tick) * hs.pair_rate[k];
                    }
                }
                if energy {
                    u[i] = hs.u + wv * (dudt[a] - hs.pair_own[3]) - hs.pair_kick[3]
                        + bl.span(at - hs.pair_tick) * hs.pair_rate[3];
                }
                if mhd {
                    for k in 0..3 {
                        bevol[i][k] = hs.bevol[k] + w * dbevol[a][k];
                    }
                }
                if clean {
                    psi_ev[i] = hs.psi + w * dpsi[a];
                }
                if let Some(AlphaUpdate::Rate { min, max }) = mm {
                    alpha[i] = (hs.alpha + w * dalpha[a]).clamp(min, max);
                }
                if fluid && end == at {
                    // predicted h from the continuity equation, as the iteration's first
                    // guess: to second order with the last step's d^2h/dt^2 (2D Orszag-Tang,
                    // 20 steps: 1.29 -> 1.00 density evaluations per particle), else to first
                    let h0 = hs.h0;
                    let first = h0 + dt * hs.hdot;
                    let second = first + 0.5 * dt * dt * d2hdt2[a];
                    let near = |hp: f64| hp > 0.5 * h0 && hp < 2.0 * h0;
                    if near(second) {
                        h[i] = second;
                    } else if near(first) {
                        h[i] = first;
                    }
                } else if fluid && pairs {
                    // in mid-step: h and the density it stands for, to first order, as
                    // the particles due see them
                    let hp = hs.h0 + bl.span(at - start) * hs.hdot;
                    if hp > 0.5 * hs.h0 && hp < 2.0 * hs.h0 {
                        h[i] = hp;
                        rho[i] = hs.rho0 * (hs.h0 / hp).powi(D as i32);
                    }
                }
            }
            domain.wrap_positions(x);
        });
}

impl Run {
    /// The second half of a substep, with the new rates: the corrector of the particles due.
    /// With individual steps, their next steps too where they can be set now (not at the
    /// time the substep was to reach, where the next block's length waits for the next
    /// substep's limit), so that one pass of pair kicks gives both half kicks of this tick.
    fn finish_substep(&mut self, sub: &Substep) -> Result<(), SolverError> {
        let t1 = Instant::now();
        let n = self.p.len();
        let pairs = !sub.global && sub.fluid;
        // with pair kicks: the particles due and their own closing weights, before their
        // steps change
        let (mut due, mut close) = (Vec::new(), Vec::new());
        if pairs {
            due = match &sub.due {
                Some(list) => {
                    let mut mask = vec![false; n];
                    list.iter().for_each(|&a| mask[a as usize] = true);
                    mask
                }
                None => vec![true; n],
            };
            close = (0..n)
                .map(|a| {
                    if due[a] {
                        self.blocks.closing_half_ticks(a, sub.at)
                    } else {
                        0
                    }
                })
                .collect();
        }
        in_dim!(
            self.dim,
            kick_correct(&mut self.p, &self.half, sub.ev, sub.fluid, &self.blocks, sub.at)
        );
        self.blocks.tick = sub.at;
        self.t = self.blocks.time_at(sub.at);
        self.steps += 1;
        self.updates += sub.due.as_ref().map_or(self.p.len(), |d| d.len()) as u64;
        self.ws.times.integrate += t1.elapsed().as_secs_f64();
        if pairs {
            // the closing weights in this block's ticks, which a new block's replace
            let close = Some(Closing {
                half_ticks: &close,
                block_length: self.blocks.length,
            });
            if !self.blocks.over() {
                self.new_steps_in_block(sub.fluid, close)?;
            } else if self.t < sub.limit * (1.0 - 1e-12) {
                self.begin_block(None, sub.limit, sub.fluid, close)?;
            } else {
                self.pair_pass(&due, close, false);
            }
        }
        Ok(())
    }
}

/// The corrector of every evolved value of the particles due at tick `at`, with the new
/// rates; d^2h/dt^2 from the rates of h at the step's two ends.
fn kick_correct<const D: usize>(
    p: &mut Particles,
    half: &[HalfStep],
    ev: crate::plan::Evolved,
    fluid: bool,
    bl: &Blocks,
    at: u64,
) {
    let (mhd, clean, energy, mm) = (ev.b, ev.psi, ev.u, ev.alpha);
    let (dvdt, dudt, dbevol, dpsi, dalpha) = (&p.dvdt, &p.dudt, &p.dbevol, &p.dpsi, &p.dalpha);
    let (h, rho, drhodt) = (&p.h, &p.rho, &p.drhodt);
    (
        half.par_chunks(CHUNK),
        p.v.par_chunks_mut(CHUNK),
        p.u.par_chunks_mut(CHUNK),
        p.bevol.par_chunks_mut(CHUNK),
        p.psi_ev.par_chunks_mut(CHUNK),
        p.alpha.par_chunks_mut(CHUNK),
        p.d2hdt2.par_chunks_mut(CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (half, v, u, bevol, psi_ev, alpha, d2hdt2))| {
            for (i, hs) in half.iter().enumerate() {
                let a = c * CHUNK + i;
                if bl.end[a] != at {
                    continue;
                }
                let dt = bl.span(at - bl.start[a]);
                let hdt = 0.5 * dt;
                // v's and u's: the step less their first half kick, which was for the
                // planned step (a woken particle's is longer: `crate::pair_kicks`)
                let vdt = bl.half_ticks(bl.closing_half_ticks(a, at));
                if fluid {
                    d2hdt2[i] = (rate_of_h::<D>(h[a], rho[a], drhodt[a]) - hs.hdot) / dt;
                    for k in 0..3 {
                        v[i][k] = hs.v[k] + vdt * dvdt[a][k];
                    }
                }
                if energy {
                    u[i] = hs.u + vdt * dudt[a];
                }
                if mhd {
                    for k in 0..3 {
                        bevol[i][k] = hs.bevol[k] + hdt * dbevol[a][k];
                    }
                }
                if clean {
                    psi_ev[i] = hs.psi + hdt * dpsi[a];
                }
                if let Some(AlphaUpdate::Rate { min, max }) = mm {
                    alpha[i] = (hs.alpha + hdt * dalpha[a]).clamp(min, max);
                }
            }
        });
}

/// dh/dt from the continuity equation, h ~ rho^(-1/d): the h predictor's rate at either
/// end of a step (one expression for both, so the same bits).
#[inline(always)]
fn rate_of_h<const D: usize>(h: f64, rho: f64, drhodt: f64) -> f64 {
    -h / (D as f64 * rho) * drhodt
}

/// The half-kicked evolved values of one particle, kept for the corrector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HalfStep {
    pub v: [f64; 3],
    pub u: f64,
    pub bevol: [f64; 3],
    pub psi: f64,
    pub alpha: f64,
    /// dh/dt at the step's start (continuity), for the next step's d^2h/dt^2
    pub hdot: f64,
    /// the velocity, u and alpha of the last evaluation, which the corrector changes: the
    /// pair kicks after it evaluate forces again with them (`Run::pair_pass`)
    pub loop_v: [f64; 3],
    pub loop_u: f64,
    pub loop_alpha: f64,
    /// the prediction of v and u with pair kicks (`crate::pair_kicks`): the part of the
    /// step's first rates from the partners whose pair weight is not the particle's own,
    /// which the pair kicks deliver and the extrapolation with the step's rates leaves out;
    /// and the last tick of such kicks, those partners' rates then and the first half kick
    /// they gave, from which that part is extrapolated instead (each `[v_x, v_y, v_z, u]`)
    pub pair_own: Kick,
    /// the pair kicks' first half kick of a step about to start, beyond its own
    /// (`Run::pair_pass`), which `kick_drift` adds
    pub open_pairs: Kick,
    pub pair_rate: Kick,
    pub pair_kick: Kick,
    pub pair_tick: u64,
    /// h and the density at the step's start, from which a particle in mid-step has them
    /// predicted
    pub h0: f64,
    pub rho0: f64,
}

/// Particles per parallel work item of the integrator.
const CHUNK: usize = 2048;
