//! What a run simulates: the physics switches and numerical parameters, in code units
//! (mu0 = 1, magnetic pressure B^2/2). Every effect is opt-in; `Physics::default()` is pure
//! adiabatic hydrodynamics with no dissipation.
use crate::kernels::KernelKind;

#[derive(Clone, Debug, PartialEq)]
pub enum Eos {
    /// P = (gamma - 1) rho u
    Adiabatic { gamma: f64 },
    /// P = cs^2 rho
    Isothermal { cs: f64 },
    /// P = c^2(rho) rho, Phantom's piecewise polytrope (`ieos = 8`)
    Barotropic(Barotropic),
}

/// Phantom's barotropic EOS (`eos_barotropic.f90`, SPEC.md 2.4), in code units: P/rho =
/// c_s0^2 up to `rho[0]`, then (rho/rho_i)^(gamma_i - 1) from each `rho[i]`, continuous at
/// every break; below, optionally, a warm medium at `cs_medium` up to rho_0 (1 - drho), joined
/// to c_s0^2 at rho_0 by a power law (Phantom's log-linear join).
#[derive(Clone, Debug, PartialEq)]
pub struct Barotropic {
    pub cs0: f64,
    /// the critical densities rho_1..rho_4 (Phantom's 1e-14, 1e-10, 1e-3, 1e-1 g/cm^3)
    pub rho: [f64; 4],
    /// the indices above each (Phantom's 1.4, 1.1, 5/3, 1.1)
    pub gamma: [f64; 4],
    /// the warm medium: its sound speed, rho_0 and the join's width drho (Phantom's 0.5)
    pub medium: Option<WarmMedium>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct WarmMedium {
    pub cs: f64,
    pub rho0: f64,
    pub drho: f64,
}

impl Barotropic {
    /// Phantom's defaults (densities in g/cm^3, converted with `unit_density` in g/cm^3).
    pub fn phantom(cs0: f64, unit_density: f64) -> Self {
        Barotropic {
            cs0,
            rho: [1e-14, 1e-10, 1e-3, 1e-1].map(|r| r / unit_density),
            gamma: [1.4, 1.1, 5.0 / 3.0, 1.1],
            medium: None,
        }
    }

    /// The branches' constants, in the order the primitives loop reads them: rho_T, rho_0,
    /// rho_1..rho_4, c_med^2, the join's exponent, c_s0^2, k_2, k_3, k_4 (P/rho at rho_2..rho_4).
    pub fn constants(&self) -> [f64; 12] {
        let k0 = self.cs0 * self.cs0;
        let [r1, r2, r3, r4] = self.rho;
        let [g1, g2, g3, _] = self.gamma;
        let k2 = k0 * (r2 / r1).powf(g1 - 1.0);
        let k3 = k2 * (r3 / r2).powf(g2 - 1.0);
        let k4 = k3 * (r4 / r3).powf(g3 - 1.0);
        let (rho_t, rho_0, k_med, e_join) = match &self.medium {
            Some(m) => {
                let rho_t = m.rho0 * (1.0 - m.drho);
                let k_med = m.cs * m.cs;
                (rho_t, m.rho0, k_med, (k0 / k_med).ln() / (m.rho0 / rho_t).ln())
            }
            None => (0.0, 0.0, k0, 0.0),
        };
        [rho_t, rho_0, r1, r2, r3, r4, k_med, e_join, k0, k2, k3, k4]
    }

    /// P/rho and the sound speed at rho, written out by hand: the twin the tests check the
    /// primitives loop's `barotropic_eos` against (the solver runs the loop's).
    pub fn pressure_over_density(&self, rho: f64) -> (f64, f64) {
        let [rho_t, rho_0, r1, r2, r3, r4, k_med, e_join, k0, k2, k3, k4] = self.constants();
        let [g1, g2, g3, g4] = self.gamma;
        let (c2, g) = if rho < rho_t {
            (k_med, 1.0)
        } else if rho < rho_0 {
            (k_med * (rho / rho_t).powf(e_join), 1.0)
        } else if rho < r1 {
            (k0, 1.0)
        } else if rho < r2 {
            (k0 * (rho / r1).powf(g1 - 1.0), g1)
        } else if rho < r3 {
            (k2 * (rho / r2).powf(g2 - 1.0), g2)
        } else if rho < r4 {
            (k3 * (rho / r3).powf(g3 - 1.0), g3)
        } else {
            (k4 * (rho / r4).powf(g4 - 1.0), g4)
        };
        (c2, (g * c2).sqrt())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ViscositySwitch {
    /// alpha fixed
    Constant,
    /// Morris & Monaghan 1997: d alpha/dt = -(alpha - alpha_min)/tau + max(-div v, 0)
    MorrisMonaghan { alpha_min: f64, alpha_max: f64 },
    /// Cullen & Dehnen 2010 in Phantom's form (SPEC.md 4.1): alpha jumps to a target set by
    /// D(div v)/Dt and a shear limiter where that is higher, and decays to it otherwise
    CullenDehnen { alpha_min: f64, alpha_max: f64 },
}

impl ViscositySwitch {
    /// The switch's range of alpha, or none for a fixed alpha.
    pub fn bounds(&self) -> Option<(f64, f64)> {
        match *self {
            ViscositySwitch::Constant => None,
            ViscositySwitch::MorrisMonaghan { alpha_min, alpha_max }
            | ViscositySwitch::CullenDehnen { alpha_min, alpha_max } => Some((alpha_min, alpha_max)),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Viscosity {
    pub alpha: f64,
    pub beta: f64,
    pub switch: ViscositySwitch,
}

impl Viscosity {
    /// Phantom's viscosity: beta = 2, the Cullen & Dehnen switch with alpha in [0, 1].
    pub fn cullen_dehnen() -> Self {
        Viscosity {
            alpha: 1.0,
            beta: 2.0,
            switch: ViscositySwitch::CullenDehnen {
                alpha_min: 0.0,
                alpha_max: 1.0,
            },
        }
    }

    /// The usual switched viscosity: beta = 2, Morris & Monaghan alpha in [0.1, 1], starting at 1.
    pub fn morris_monaghan() -> Self {
        Viscosity {
            alpha: 1.0,
            beta: 2.0,
            switch: ViscositySwitch::MorrisMonaghan {
                alpha_min: 0.1,
                alpha_max: 1.0,
            },
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ResistivitySwitch {
    Constant,
    /// Tricco & Price 2013: alpha_B = min(h |grad B| / |B|, 1)
    TriccoPrice,
}

/// The resistivity's signal speed: `Wave`, v_sig,B = (v_wave,a + v_wave,b)/2 + |v_ab . rhat|
/// (ndspmhd's TP13 branch), or `Phantom`, v_sig,B = |v_ab x rhat|. The force loop's own
/// effect, so a scene's choice is the loop's without a translation.
pub use crate::ops::force::ResistivitySpeed as ResistivitySignal;

#[derive(Clone, Debug, PartialEq)]
pub struct Resistivity {
    pub alpha_b: f64,
    pub switch: ResistivitySwitch,
    pub signal: ResistivitySignal,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Borve {
    /// f = 1 everywhere (Borve et al. 2001, ndspmhd imagforce = 6)
    Always,
    /// Phantom's plasma-beta ramp
    BetaRamp,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CleaningForm {
    /// evolve psi/c_h (Tricco, Price & Bate 2016): per-particle c_h creates no energy
    PsiOverCh,
    /// evolve psi (Tricco & Price 2012)
    Psi,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CleaningSpeed {
    /// c_h,a = f_over v_wave,a
    PerParticle,
    /// c_h = f_over max_a v_wave,a
    Global,
}

/// The div B of the psi equation and the grad psi of the induction equation: `Difference`
/// (difference div B, symmetric grad psi; conjugate, the default), `Symmetric` (symmetric
/// div B, difference grad psi; conjugate) or `NonConjugate` (both difference: Price &
/// Monaghan 2005). The force loop's own effect `div_b`.
pub use crate::ops::force::DivB as DivBOperator;

#[derive(Clone, Debug, PartialEq)]
pub struct Cleaning {
    pub sigma: f64,
    pub over_clean: f64,
    pub form: CleaningForm,
    pub speed: CleaningSpeed,
    pub div_b: DivBOperator,
}

impl Default for Cleaning {
    fn default() -> Self {
        Cleaning {
            sigma: 1.0,
            over_clean: 1.0,
            form: CleaningForm::PsiOverCh,
            speed: CleaningSpeed::PerParticle,
            div_b: DivBOperator::Difference,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Physics {
    pub eos: Eos,
    pub mhd: bool,
    pub borve: Option<Borve>,
    pub cleaning: Option<Cleaning>,
    pub viscosity: Option<Viscosity>,
    pub resistivity: Option<Resistivity>,
    /// alpha_u of the artificial conductivity
    pub conductivity: Option<f64>,
    /// also compute grad B, curl B, div v and curl v for output
    pub gradients: bool,
    /// B from Euler potentials (B = grad alpha x grad beta, both advected) instead of evolving B
    pub euler_potentials: bool,
    /// self-gravity (3D), G = 1 in code units
    pub gravity: Option<Gravity>,
    /// what the code units are in cgs (none: the scene is dimensionless); snapshots carry it
    pub units: Option<Units>,
}

/// Newton's constant in cgs (CODATA 2018).
pub const G_CGS: f64 = 6.674_30e-8;
/// The solar mass in g (IAU 2015 nominal G M_sun / G).
pub const M_SUN_G: f64 = 1.988_409_87e33;

/// Code units chosen from a mass and a length in cgs, with G = 1: the time unit is
/// sqrt(L^3 / (G M)); B is in units of sqrt(4 pi rho_u) v_u gauss (magnetic pressure B^2/2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    pub length_cm: f64,
    pub mass_g: f64,
}

impl Units {
    pub fn time_s(&self) -> f64 {
        (self.length_cm.powi(3) / (G_CGS * self.mass_g)).sqrt()
    }
    pub fn velocity_cm_s(&self) -> f64 {
        self.length_cm / self.time_s()
    }
    pub fn density_g_cm3(&self) -> f64 {
        self.mass_g / self.length_cm.powi(3)
    }
    pub fn field_gauss(&self) -> f64 {
        (4.0 * std::f64::consts::PI * self.density_g_cm3()).sqrt() * self.velocity_cm_s()
    }
}

/// Self-gravity by the octree (`crate::gravity`).
#[derive(Clone, Debug, PartialEq)]
pub struct Gravity {
    /// a node is taken whole when its radius about its centre of mass is below theta times
    /// its distance (and no member can be within either kernel's support)
    pub opening_angle: f64,
}

impl Default for Gravity {
    fn default() -> Self {
        // 0.5: median relative force errors 1.0e-3 on a uniform sphere, 3.0e-4 on a Plummer
        // sphere, 2.4e-3 periodic, against direct summation (tests/tests/gravity.rs)
        Gravity { opening_angle: 0.5 }
    }
}

impl Default for Physics {
    fn default() -> Self {
        Physics {
            eos: Eos::Adiabatic { gamma: 5.0 / 3.0 },
            mhd: false,
            borve: None,
            cleaning: None,
            viscosity: None,
            resistivity: None,
            conductivity: None,
            gradients: false,
            euler_potentials: false,
            gravity: None,
            units: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Numerics {
    pub kernel: KernelKind,
    pub hfact: f64,
    /// relative tolerance of the h iteration
    pub h_tol: f64,
    pub courant: f64,
    pub force_factor: f64,
    /// steps between checks of the particles' order in memory: a check re-sorts them along a
    /// Hilbert curve, for cache locality, when they have scattered (`crate::ordering`); 0 never
    pub reorder_every: u64,
    /// one step for all particles, or each on its own (`crate::blocks`)
    pub time_steps: TimeSteps,
}

/// How particles share time steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TimeSteps {
    /// every particle on the smallest step of any: the default, since it conserves momentum
    /// to round-off and costs nothing extra where the steps span less than a factor of 4
    #[default]
    Global,
    /// each particle on its own power-of-two fraction of a block (`crate::blocks`)
    Individual,
}

impl TimeSteps {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "global" => Some(TimeSteps::Global),
            "individual" => Some(TimeSteps::Individual),
            _ => None,
        }
    }
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            kernel: KernelKind::M4,
            hfact: 1.2,
            h_tol: 1e-4,
            courant: 0.3,
            force_factor: 0.25,
            reorder_every: 16,
            time_steps: TimeSteps::Global,
        }
    }
}

impl Physics {
    /// Whether the thermal energy evolves (an adiabatic EOS).
    pub fn evolves_energy(&self) -> bool {
        matches!(self.eos, Eos::Adiabatic { .. })
    }

    /// The range of alpha under a viscosity switch, or none (no switch).
    pub fn viscosity_switch_bounds(&self) -> Option<(f64, f64)> {
        self.viscosity.as_ref().and_then(|v| v.switch.bounds())
    }

    /// Full MHD with constrained cleaning and the usual dissipation, as in Phantom's defaults.
    pub fn mhd_default() -> Self {
        Physics {
            eos: Eos::Adiabatic { gamma: 5.0 / 3.0 },
            mhd: true,
            borve: Some(Borve::BetaRamp),
            cleaning: Some(Cleaning::default()),
            viscosity: Some(Viscosity {
                alpha: 1.0,
                beta: 2.0,
                switch: ViscositySwitch::Constant,
            }),
            resistivity: Some(Resistivity {
                alpha_b: 1.0,
                switch: ResistivitySwitch::Constant,
                signal: ResistivitySignal::Phantom,
            }),
            conductivity: Some(1.0),
            gradients: false,
            euler_potentials: false,
            gravity: None,
            units: None,
        }
    }

    /// Names of the effects this physics simulates, for the start-of-run summary.
    pub fn effect_names(&self) -> Vec<String> {
        let mut v = vec![match &self.eos {
            Eos::Adiabatic { gamma } => format!("adiabatic EOS (gamma = {gamma})"),
            Eos::Isothermal { cs } => format!("isothermal EOS (cs = {cs})"),
            Eos::Barotropic(b) => format!(
                "barotropic EOS (Phantom's piecewise polytrope: c_s0 = {}, rho_1..4 = {:?}, gamma = {:?}{})",
                b.cs0,
                b.rho,
                b.gamma,
                match &b.medium {
                    Some(m) => format!(", warm medium c_s = {} below {}", m.cs, m.rho0 * (1.0 - m.drho)),
                    None => String::new(),
                }
            ),
        }];
        if self.mhd && self.euler_potentials {
            v.push("ideal MHD with Euler potentials (B = grad alpha x grad beta, alpha and beta advected)".into());
        } else if self.mhd {
            v.push("ideal MHD (B/rho evolved)".into());
        }
        if let Some(b) = self.borve {
            v.push(format!("Borve B(div B) correction ({:?})", b));
        }
        if let Some(c) = &self.cleaning {
            v.push(format!(
                "divergence cleaning ({:?}, sigma = {}, over-cleaning = {}, c_h {:?}, div B {:?})",
                c.form, c.sigma, c.over_clean, c.speed, c.div_b
            ));
        }
        if let Some(vi) = &self.viscosity {
            v.push(format!(
                "artificial viscosity (alpha = {}, beta = {}, {:?})",
                vi.alpha, vi.beta, vi.switch
            ));
        }
        if let Some(r) = &self.resistivity {
            v.push(format!(
                "artificial resistivity (alpha_B = {}, {:?})",
                r.alpha_b, r.switch
            ));
        }
        if let Some(a) = self.conductivity {
            v.push(format!("artificial conductivity (alpha_u = {a})"));
        }
        if let Some(g) = &self.gravity {
            v.push(format!(
                "self-gravity (octree, opening angle {}, kernel softening with grad-h terms)",
                g.opening_angle
            ));
        }
        v
    }
}
