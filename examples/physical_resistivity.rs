//! Research prototyping from outside the solver: a physical resistivity eta laplacian(B),
//! written as a DSL operator in this file, plugged into the solver's loops as an
//! `Extension` (no solver code edited), and run on a small problem with and without it.
//!
//!     cargo run --release -p spmhd-examples --example physical_resistivity
use sphdsl_macros::sph_ops;
use spmhd::derivs::{Domain, SolverError};
use spmhd::integrate::{Extension, Simulation};
use spmhd::kernels::KernelKind;
use spmhd::particles::Particles;
use spmhd::rt::NeighbourList;
use spmhd::setups::problems;

sph_ops! {
    fields { x: vecd, h: scalar, m: scalar, B: vec3, rho: scalar }
    params { eta }

    /// A physical (Ohmic) resistivity with constant eta.
    loop ohmic {
        /// \frac{d(B/\rho)_a}{dt} = \frac{\eta}{\rho_a}(\nabla^2 B)_a,\quad (\nabla^2 B)_a = -2\sum_b \frac{m_b}{\rho_b}(B_a - B_b)\frac{F_{ab}(h_a)}{|r_{ab}|} \ (Brookshaw 1985)
        op laplacian_b {
            out dbevol: vec3;
            sum dbevol -= 2 * m[b] / rho[b] * (B[a] - B[b]) * F(h[a]) / r;
            post dbevol = eta * dbevol / rho[a];
        }
    }
}

struct Ohmic {
    eta: f64,
    out: Vec<ohmic::Out>,
}

impl<const D: usize> Extension<D> for Ohmic {
    fn name(&self) -> &str {
        "ohmic resistivity"
    }
    fn add_rates(
        &mut self,
        kernel: KernelKind,
        p: &mut Particles,
        nl: &NeighbourList,
        dom: &Domain,
    ) -> Result<(), SolverError> {
        self.out.resize(p.len(), Default::default());
        let inp = ohmic::Inputs {
            x: &p.x,
            h: &p.h,
            m: &p.m,
            B: &p.b,
            rho: &p.rho,
        };
        // the run's kernel, as a type for the generated loop
        spmhd::with_kernel!(kernel, K => ohmic::run::<K, D>(
            &ohmic::Effects {},
            &inp,
            &ohmic::Params { eta: self.eta },
            &dom.bnd,
            nl,
            &mut self.out,
        ))?;
        for (a, o) in self.out.iter().enumerate() {
            for k in 0..3 {
                p.dbevol[a][k] += o.dbevol[k];
            }
        }
        Ok(())
    }
}

/// Magnetic energy of the wave (E_mag minus the uniform B_par = 1 part) at t = 0 and t_end.
fn run(eta: Option<f64>, t_end: f64) -> (f64, f64) {
    let s = problems::alfven_wave_2d(24);
    let mut sim = Simulation::<2>::new(s.particles, s.physics.clone(), s.numerics.clone(), s.domain.clone()).unwrap();
    if let Some(eta) = eta {
        sim.add_extension(Box::new(Ohmic { eta, out: Vec::new() })).unwrap();
    }
    let mass: f64 = sim.p.m.iter().sum();
    let wave = |sim: &Simulation<2>| spmhd::diagnostics::compute(&sim.p, &sim.physics, sim.t).e_mag - 0.5 * mass;
    let w0 = wave(&sim);
    while sim.t < t_end {
        let dt = sim.timestep().min(t_end - sim.t);
        sim.step(dt).unwrap();
    }
    (w0, wave(&sim))
}

fn main() {
    let (eta, t_end) = (0.005, 0.5);
    println!("Circularly polarised Alfven wave, 2D, 24 particles across, to t = {t_end}");
    let (w0, ideal) = run(None, t_end);
    let (_, resistive) = run(Some(eta), t_end);
    let k = 2.0 * std::f64::consts::PI;
    println!("wave magnetic energy at t = 0:              {w0:.6e}");
    println!(
        "at t = {t_end}, ideal MHD:                    {ideal:.6e}  (ratio {:.4})",
        ideal / w0
    );
    println!(
        "at t = {t_end}, with eta = {eta} (extension): {resistive:.6e}  (ratio {:.4})",
        resistive / w0
    );
    println!("the operator's effect, resistive / ideal:    {:.4}", resistive / ideal);
    println!(
        "analytic Ohmic decay exp(-eta k^2 t):        {:.4}",
        (-eta * k * k * t_end).exp()
    );
}
