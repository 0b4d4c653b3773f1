//! Kick-drift-kick leapfrog with a global timestep (SPEC.md 5, Phantom's sequence without
//! the velocity-error iteration): every evolved variable (v, u, B/rho, the cleaning field,
//! alpha) gets the same kicks.
use crate::config::*;
use crate::derivs::{evaluate, Domain, SolverError, Workspace};
use crate::particles::Particles;
use crate::rt::{Kernel, NeighbourList};
use std::time::Instant;

/// A research operator plugged in from outside the solver: it runs after the solver's own
/// loops at every derivative evaluation, on the same neighbour list (every pair within
/// R max(h_a, h_b) and some beyond it: skip those by distance, as generated loops do), and adds to the rates
/// (for example a generated loop for a physical resistivity). The solver's loops are not
/// edited to add one.
pub trait Extension<K: Kernel, const D: usize>: Send {
    fn name(&self) -> &str;
    fn add_rates(&mut self, p: &mut Particles, nl: &NeighbourList, domain: &Domain) -> Result<(), SolverError>;
}

/// A running simulation: particles, time, and everything the loops need.
pub struct Simulation<K: Kernel, const D: usize> {
    pub p: Particles,
    pub physics: Physics,
    pub numerics: Numerics,
    pub domain: Domain,
    pub t: f64,
    pub steps: u64,
    pub ws: Workspace,
    pub extensions: Vec<Box<dyn Extension<K, D>>>,
    _k: std::marker::PhantomData<K>,
}

impl<K: Kernel, const D: usize> Simulation<K, D> {
    /// Set up and evaluate the first derivatives.
    pub fn new(p: Particles, physics: Physics, numerics: Numerics, domain: Domain) -> Result<Self, SolverError> {
        let mut s = Simulation {
            p,
            physics,
            numerics,
            domain,
            t: 0.0,
            steps: 0,
            ws: Workspace::default(),
            extensions: Vec::new(),
            _k: Default::default(),
        };
        s.domain.wrap_positions(&mut s.p.x);
        if let Some(v) = &s.physics.viscosity {
            s.p.alpha.iter_mut().for_each(|a| *a = v.alpha);
        }
        s.evaluate()?;
        Ok(s)
    }

    pub fn evaluate(&mut self) -> Result<(), SolverError> {
        evaluate::<K, D>(&mut self.p, &self.physics, &self.numerics, &self.domain, &mut self.ws)?;
        for e in &mut self.extensions {
            e.add_rates(&mut self.p, self.ws.force_list(), &self.domain)?;
        }
        Ok(())
    }

    /// Plug in an extension and re-evaluate the rates with it.
    pub fn add_extension(&mut self, e: Box<dyn Extension<K, D>>) -> Result<(), SolverError> {
        self.extensions.push(e);
        self.evaluate()
    }

    /// Global timestep: Courant (with the cleaning speed), force and cleaning criteria.
    pub fn timestep(&self) -> f64 {
        let p = &self.p;
        let c = self.numerics.courant;
        let fc = self.numerics.force_factor;
        let over = self.physics.cleaning.as_ref().map(|c| c.over_clean).unwrap_or(1.0);
        let mut dt = f64::INFINITY;
        for a in 0..p.len() {
            let h = p.h[a];
            let vs = p.vsig_max[a].max(p.vwave[a]);
            if vs > 0.0 {
                dt = dt.min(c * h / vs);
            }
            if self.physics.cleaning.is_some() {
                let ch = p.c_h[a].max(over * p.vwave[a]);
                if ch > 0.0 {
                    dt = dt.min(c * h / ch);
                }
            }
            let acc = (p.dvdt[a][0].powi(2) + p.dvdt[a][1].powi(2) + p.dvdt[a][2].powi(2)).sqrt();
            if acc > 0.0 {
                dt = dt.min(fc * (h / acc).sqrt());
            }
        }
        dt
    }

    /// One KDK step of size dt.
    pub fn step(&mut self, dt: f64) -> Result<(), SolverError> {
        let t0 = Instant::now();
        let hdt = 0.5 * dt;
        // with Euler potentials B is derived, not evolved
        let mhd = self.physics.mhd && !self.physics.euler_potentials;
        let clean = self.physics.cleaning.is_some();
        let energy = matches!(self.physics.eos, Eos::Adiabatic { .. });
        let mm = match &self.physics.viscosity {
            Some(Viscosity {
                switch: ViscositySwitch::MorrisMonaghan { alpha_min, alpha_max },
                ..
            }) => Some((*alpha_min, *alpha_max)),
            _ => None,
        };
        let p = &mut self.p;
        let n = p.len();
        // half kick, drift, and prediction of the end-of-step values with the old rates
        let mut half = Half {
            v: p.v.clone(),
            u: p.u.clone(),
            bevol: p.bevol.clone(),
            psi: p.psi_ev.clone(),
            alpha: p.alpha.clone(),
        };
        for a in 0..n {
            for k in 0..3 {
                half.v[a][k] += hdt * p.dvdt[a][k];
            }
            for k in 0..D {
                p.x[a][k] += dt * half.v[a][k];
            }
            for k in 0..3 {
                p.v[a][k] = half.v[a][k] + hdt * p.dvdt[a][k];
            }
            if energy {
                half.u[a] += hdt * p.dudt[a];
                p.u[a] = half.u[a] + hdt * p.dudt[a];
            }
            if mhd {
                for k in 0..3 {
                    half.bevol[a][k] += hdt * p.dbevol[a][k];
                    p.bevol[a][k] = half.bevol[a][k] + hdt * p.dbevol[a][k];
                }
            }
            if clean {
                half.psi[a] += hdt * p.dpsi[a];
                p.psi_ev[a] = half.psi[a] + hdt * p.dpsi[a];
            }
            if let Some((lo, hi)) = mm {
                half.alpha[a] = (half.alpha[a] + hdt * p.dalpha[a]).clamp(lo, hi);
                p.alpha[a] = (half.alpha[a] + hdt * p.dalpha[a]).clamp(lo, hi);
            }
            // predicted h from the continuity equation, as the iteration's first guess
            let dhdt = -p.h[a] / (D as f64 * p.rho[a]) * p.drhodt[a];
            let hp = p.h[a] + dt * dhdt;
            if hp > 0.5 * p.h[a] && hp < 2.0 * p.h[a] {
                p.h[a] = hp;
            }
        }
        self.domain.wrap_positions(&mut p.x);
        self.ws.times.integrate += t0.elapsed().as_secs_f64();
        self.evaluate()?;
        let t1 = Instant::now();
        let p = &mut self.p;
        // corrector: second half kick with the new rates
        for a in 0..n {
            for k in 0..3 {
                p.v[a][k] = half.v[a][k] + hdt * p.dvdt[a][k];
            }
            if energy {
                p.u[a] = half.u[a] + hdt * p.dudt[a];
            }
            if mhd {
                for k in 0..3 {
                    p.bevol[a][k] = half.bevol[a][k] + hdt * p.dbevol[a][k];
                }
            }
            if clean {
                p.psi_ev[a] = half.psi[a] + hdt * p.dpsi[a];
            }
            if let Some((lo, hi)) = mm {
                p.alpha[a] = (half.alpha[a] + hdt * p.dalpha[a]).clamp(lo, hi);
            }
        }
        self.t += dt;
        self.steps += 1;
        self.ws.times.integrate += t1.elapsed().as_secs_f64();
        Ok(())
    }
}

impl<K: Kernel, const D: usize> Simulation<K, D> {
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

struct Half {
    v: Vec<[f64; 3]>,
    u: Vec<f64>,
    bevol: Vec<[f64; 3]>,
    psi: Vec<f64>,
    alpha: Vec<f64>,
}
