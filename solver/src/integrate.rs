//! Kick-drift-kick leapfrog with a global timestep (SPEC.md 5, Phantom's sequence without
//! the velocity-error iteration): every evolved variable (v, u, B/rho, the cleaning field,
//! alpha) gets the same kicks.
use crate::config::*;
use crate::derivs::{evaluate, Domain, SolverError, Workspace};
use crate::plan::Plan;
use crate::particles::Particles;
use crate::kernels::KernelKind;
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

/// A running simulation: particles, time, and everything the loops need. Its kernel is
/// `numerics.kernel`; the plan of its scheme is made from `physics` (`plan`).
pub struct Simulation<const D: usize> {
    pub p: Particles,
    pub physics: Physics,
    pub numerics: Numerics,
    pub domain: Domain,
    pub t: f64,
    pub steps: u64,
    pub ws: Workspace,
    pub extensions: Vec<Box<dyn Extension<D>>>,
    /// the scheme of `physics` and `numerics.kernel`, and the two it was made from (remade
    /// when either changes)
    plan: (Plan, Physics, KernelKind),
    /// the half-step values, kept between steps so that a step allocates nothing
    half: Vec<HalfStep>,
}

impl<const D: usize> Simulation<D> {
    /// Set up, with the kernel `numerics.kernel`, and evaluate the first derivatives.
    pub fn new(p: Particles, physics: Physics, numerics: Numerics, domain: Domain) -> Result<Self, SolverError> {
        let plan = (Plan::new(&physics, numerics.kernel, D)?, physics.clone(), numerics.kernel);
        let mut s = Simulation {
            p,
            physics,
            numerics,
            domain,
            t: 0.0,
            steps: 0,
            ws: Workspace::default(),
            extensions: Vec::new(),
            plan,
            half: Vec::new(),
        };
        s.domain.wrap_positions(&mut s.p.x);
        if let Some(v) = &s.physics.viscosity {
            s.p.alpha.iter_mut().for_each(|a| *a = v.alpha);
        }
        s.evaluate()?;
        Ok(s)
    }

    /// The scheme the run simulates (`crate::plan`).
    pub fn plan(&mut self) -> Result<&Plan, SolverError> {
        if self.plan.1 != self.physics || self.plan.2 != self.numerics.kernel {
            self.plan = (
                Plan::new(&self.physics, self.numerics.kernel, D)?,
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

    pub fn evaluate(&mut self) -> Result<(), SolverError> {
        let plan = *self.plan()?;
        evaluate::<D>(&mut self.p, &self.physics, &plan, &self.numerics, &self.domain, &mut self.ws)?;
        for e in &mut self.extensions {
            e.add_rates(plan.kernel, &mut self.p, self.ws.force_list(), &self.domain)?;
        }
        Ok(())
    }

    /// Plug in an extension and re-evaluate the rates with it.
    pub fn add_extension(&mut self, e: Box<dyn Extension<D>>) -> Result<(), SolverError> {
        self.extensions.push(e);
        self.evaluate()
    }

    /// Bytes held by the run's arrays: particles, workspace (with the neighbour list), half step.
    pub fn bytes(&self) -> usize {
        self.p.bytes() + self.ws.bytes() + self.half.capacity() * std::mem::size_of::<HalfStep>()
    }

    /// Global timestep: Courant (with the cleaning speed), force and cleaning criteria.
    pub fn timestep(&self) -> f64 {
        let p = &self.p;
        let c = self.numerics.courant;
        let fc = self.numerics.force_factor;
        let over = self.physics.cleaning.as_ref().map(|c| c.over_clean).unwrap_or(1.0);
        let clean = self.physics.cleaning.is_some();
        // a minimum is exact in any order: the same dt with any number of threads
        (0..p.len())
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|a| {
                let mut dt = f64::INFINITY;
                let h = p.h[a];
                let vs = p.vsig_max[a].max(p.vwave[a]);
                if vs > 0.0 {
                    dt = dt.min(c * h / vs);
                }
                if clean {
                    let ch = p.c_h[a].max(over * p.vwave[a]);
                    if ch > 0.0 {
                        dt = dt.min(c * h / ch);
                    }
                }
                let acc = (p.dvdt[a][0].powi(2) + p.dvdt[a][1].powi(2) + p.dvdt[a][2].powi(2)).sqrt();
                if acc > 0.0 {
                    dt = dt.min(fc * (h / acc).sqrt());
                }
                dt
            })
            .reduce(|| f64::INFINITY, f64::min)
    }

    /// Re-sort the particles along a Hilbert curve (`crate::ordering`). The rates move with
    /// their particles, so the step goes on as before; the neighbour list, which names
    /// particles by place, is rebuilt at the next evaluation.
    pub fn reorder(&mut self) {
        let t = Instant::now();
        let order = crate::ordering::hilbert_order::<D>(&self.p.x);
        self.p
            .permute(&order)
            .expect("hilbert_order gives a permutation of the particles");
        self.ws.forget_list();
        self.ws.times.neighbours += t.elapsed().as_secs_f64();
    }

    /// One KDK step of size dt.
    pub fn step(&mut self, dt: f64) -> Result<(), SolverError> {
        // by the step count and the state, which a snapshot keeps: a restarted run re-sorts
        // at the same steps
        if self.numerics.reorder_every > 0 && self.steps % self.numerics.reorder_every == 0 {
            let t = Instant::now();
            let scattered = crate::ordering::scattered_share::<D>(&self.p.x, &self.p.h, self.radius(), &self.domain.bnd);
            self.ws.times.neighbours += t.elapsed().as_secs_f64();
            if scattered > crate::ordering::SCATTERED_LIMIT {
                self.reorder();
            }
        }
        let t0 = Instant::now();
        let hdt = 0.5 * dt;
        let ev = self.plan()?.evolved;
        let (mhd, clean, energy, mm) = (ev.b, ev.psi, ev.u, ev.alpha);
        let n = self.p.len();
        self.half.resize(n, HalfStep::default());
        let domain = &self.domain;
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
            ..
        } = &mut self.p;
        let (dvdt, dudt, dbevol, dpsi, dalpha, rho, drhodt, d2hdt2) =
            (&*dvdt, &*dudt, &*dbevol, &*dpsi, &*dalpha, &*rho, &*drhodt, &*d2hdt2);
        // half kick, drift, and prediction of the end-of-step values with the old rates
        (
            self.half.par_chunks_mut(CHUNK),
            x.par_chunks_mut(CHUNK),
            v.par_chunks_mut(CHUNK),
            u.par_chunks_mut(CHUNK),
            bevol.par_chunks_mut(CHUNK),
            psi_ev.par_chunks_mut(CHUNK),
            alpha.par_chunks_mut(CHUNK),
            h.par_chunks_mut(CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (half, x, v, u, bevol, psi_ev, alpha, h))| {
                for i in 0..half.len() {
                    let a = c * CHUNK + i;
                    let hs = &mut half[i];
                    for k in 0..3 {
                        hs.v[k] = v[i][k] + hdt * dvdt[a][k];
                    }
                    for k in 0..D {
                        x[i][k] += dt * hs.v[k];
                    }
                    for k in 0..3 {
                        v[i][k] = hs.v[k] + hdt * dvdt[a][k];
                    }
                    if energy {
                        hs.u = u[i] + hdt * dudt[a];
                        u[i] = hs.u + hdt * dudt[a];
                    }
                    if mhd {
                        for k in 0..3 {
                            hs.bevol[k] = bevol[i][k] + hdt * dbevol[a][k];
                            bevol[i][k] = hs.bevol[k] + hdt * dbevol[a][k];
                        }
                    }
                    if clean {
                        hs.psi = psi_ev[i] + hdt * dpsi[a];
                        psi_ev[i] = hs.psi + hdt * dpsi[a];
                    }
                    if let Some((lo, hi)) = mm {
                        hs.alpha = (alpha[i] + hdt * dalpha[a]).clamp(lo, hi);
                        alpha[i] = (hs.alpha + hdt * dalpha[a]).clamp(lo, hi);
                    }
                    // predicted h from the continuity equation, as the iteration's first guess:
                    // to second order with the last step's d^2h/dt^2 (2D Orszag-Tang, 20 steps:
                    // 1.29 -> 1.00 density evaluations per particle), else to first order
                    let dhdt = rate_of_h::<D>(h[i], rho[a], drhodt[a]);
                    hs.hdot = dhdt;
                    let first = h[i] + dt * dhdt;
                    let second = first + 0.5 * dt * dt * d2hdt2[a];
                    let near = |hp: f64| hp > 0.5 * h[i] && hp < 2.0 * h[i];
                    if near(second) {
                        h[i] = second;
                    } else if near(first) {
                        h[i] = first;
                    }
                }
                domain.wrap_positions(x);
            });
        self.ws.times.integrate += t0.elapsed().as_secs_f64();
        self.evaluate()?;
        let t1 = Instant::now();
        let p = &mut self.p;
        let (dvdt, dudt, dbevol, dpsi, dalpha) = (&p.dvdt, &p.dudt, &p.dbevol, &p.dpsi, &p.dalpha);
        let (h, rho, drhodt) = (&p.h, &p.rho, &p.drhodt);
        // corrector: second half kick with the new rates; d^2h/dt^2 from the rates of h at
        // the step's two ends
        (
            self.half.par_chunks(CHUNK),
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
                    d2hdt2[i] = (rate_of_h::<D>(h[a], rho[a], drhodt[a]) - hs.hdot) / dt;
                    for k in 0..3 {
                        v[i][k] = hs.v[k] + hdt * dvdt[a][k];
                    }
                    if energy {
                        u[i] = hs.u + hdt * dudt[a];
                    }
                    if mhd {
                        for k in 0..3 {
                            bevol[i][k] = hs.bevol[k] + hdt * dbevol[a][k];
                        }
                    }
                    if clean {
                        psi_ev[i] = hs.psi + hdt * dpsi[a];
                    }
                    if let Some((lo, hi)) = mm {
                        alpha[i] = (hs.alpha + hdt * dalpha[a]).clamp(lo, hi);
                    }
                }
            });
        self.t += dt;
        self.steps += 1;
        self.ws.times.integrate += t1.elapsed().as_secs_f64();
        Ok(())
    }
}

impl<const D: usize> Simulation<D> {
    /// One KDK step of the cleaning subsystem alone (TPB16's machine-precision test): the
    /// fluid is frozen (positions, velocities, u fixed) and only B/rho and psi evolve.
    pub fn cleaning_step(&mut self, dt: f64) -> Result<(), SolverError> {
        let hdt = 0.5 * dt;
        let n = self.p.len();
        let mut half_b = self.p.bevol.clone();
        let mut half_psi = self.p.psi_ev.clone();
        for a in 0..n {
            for k in 0..3 {
                half_b[a][k] += hdt * self.p.dbevol[a][k];
                self.p.bevol[a][k] = half_b[a][k] + hdt * self.p.dbevol[a][k];
            }
            half_psi[a] += hdt * self.p.dpsi[a];
            self.p.psi_ev[a] = half_psi[a] + hdt * self.p.dpsi[a];
        }
        self.evaluate()?;
        for a in 0..n {
            for k in 0..3 {
                self.p.bevol[a][k] = half_b[a][k] + hdt * self.p.dbevol[a][k];
            }
            self.p.psi_ev[a] = half_psi[a] + hdt * self.p.dpsi[a];
        }
        self.t += dt;
        self.steps += 1;
        Ok(())
    }
}

/// dh/dt from the continuity equation, h ~ rho^(-1/d): the h predictor's rate at either
/// end of a step (one expression for both, so the same bits).
#[inline(always)]
fn rate_of_h<const D: usize>(h: f64, rho: f64, drhodt: f64) -> f64 {
    -h / (D as f64 * rho) * drhodt
}

/// The half-kicked evolved values of one particle, kept for the corrector.
#[derive(Clone, Copy, Debug, Default)]
struct HalfStep {
    v: [f64; 3],
    u: f64,
    bevol: [f64; 3],
    psi: f64,
    alpha: f64,
    /// dh/dt at the step's start (continuity), for the next step's d^2h/dt^2
    hdot: f64,
}

/// Particles per parallel work item of the integrator.
const CHUNK: usize = 2048;
