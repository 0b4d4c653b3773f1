//! The scene file's layout, as serde reads it (unknown keys rejected everywhere).
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub scene: SceneSection,
    pub setup: SetupSection,
    #[serde(default)]
    pub numerics: NumericsSection,
    pub eos: EosSection,
    #[serde(default)]
    pub units: Option<UnitsSection>,
    #[serde(default)]
    pub physics: PhysicsSection,
    #[serde(default)]
    pub output: OutputSection,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneSection {
    pub name: String,
    /// 1, 2 or 3
    pub dimension: usize,
    /// simulated time at which the run stops (code units)
    pub end_time: f64,
    #[serde(default)]
    pub description: String,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SetupSection {
    /// orszag_tang, brio_wu, alfven_wave, divergence_advection, density_jump, mhd_blast, snapshot
    pub problem: String,
    /// particles across x (per row); for brio_wu, particles in [-0.5, 0.5]
    #[serde(default)]
    pub resolution: Option<usize>,
    /// divergence_advection / density_jump: v = (1, 1, 0) if true
    #[serde(default)]
    pub moving: Option<bool>,
    /// mhd_blast: the field strength B_x outside (code units)
    #[serde(default)]
    pub field: Option<f64>,
    /// problem = "snapshot": the file to start from
    #[serde(default)]
    pub file: Option<String>,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NumericsSection {
    #[serde(default = "d_kernel")]
    pub kernel: String,
    /// h = hfact (m/rho)^(1/d); default: the kernel's M4-equivalent value
    #[serde(default)]
    pub hfact: Option<f64>,
    #[serde(default = "d_courant")]
    pub courant: f64,
    #[serde(default = "d_force")]
    pub force_factor: f64,
    #[serde(default = "d_htol")]
    pub h_tolerance: f64,
    /// steps between checks of the particles' order in memory; a check re-sorts them along a
    /// Hilbert curve (cache locality; results change only by rounding) when more than 10% of
    /// them are not neighbours of the next one; 0 never re-sorts
    #[serde(default = "d_reorder")]
    pub reorder_every: u64,
    /// "global" or "individual"
    #[serde(default = "d_time_steps")]
    pub time_steps: String,
}

fn d_kernel() -> String {
    "M4".into()
}
fn d_courant() -> f64 {
    0.3
}
fn d_force() -> f64 {
    0.25
}
fn d_htol() -> f64 {
    1e-4
}
fn d_time_steps() -> String {
    "global".into()
}
fn d_reorder() -> u64 {
    crate::config::Numerics::default().reorder_every
}

impl Default for NumericsSection {
    fn default() -> Self {
        NumericsSection {
            kernel: d_kernel(),
            hfact: None,
            courant: d_courant(),
            force_factor: d_force(),
            h_tolerance: d_htol(),
            reorder_every: d_reorder(),
            time_steps: d_time_steps(),
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EosSection {
    /// "adiabatic" or "isothermal"
    #[serde(rename = "type")]
    pub kind: String,
    #[serde(default)]
    pub gamma: Option<f64>,
    #[serde(default)]
    pub sound_speed: Option<f64>,
    /// barotropic: c_s0, and the warm medium's c_s and density (cgs)
    #[serde(default)]
    pub sound_speed_cm_s: Option<f64>,
    #[serde(default)]
    pub medium_sound_speed_cm_s: Option<f64>,
    #[serde(default)]
    pub medium_density_g_cm3: Option<f64>,
    #[serde(default)]
    pub medium_width: Option<f64>,
    #[serde(default)]
    pub critical_densities_g_cm3: Option<Vec<f64>>,
    #[serde(default)]
    pub gammas: Option<Vec<f64>>,
}

/// What the code units are in cgs (G = 1).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UnitsSection {
    pub length_cm: f64,
    pub mass_g: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GravitySection {
    #[serde(default = "d_opening")]
    pub opening_angle: f64,
}

fn d_opening() -> f64 {
    crate::config::Gravity::default().opening_angle
}

#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSection {
    #[serde(default)]
    pub mhd: bool,
    /// B = grad alpha x grad beta from advected potentials, instead of evolving B
    #[serde(default)]
    pub euler_potentials: bool,
    /// "always" (f = 1) or "beta_ramp" (Phantom)
    #[serde(default)]
    pub borve: Option<String>,
    #[serde(default)]
    pub cleaning: Option<CleaningSection>,
    #[serde(default)]
    pub viscosity: Option<ViscositySection>,
    #[serde(default)]
    pub resistivity: Option<ResistivitySection>,
    #[serde(default)]
    pub conductivity: Option<ConductivitySection>,
    #[serde(default)]
    pub gravity: Option<GravitySection>,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CleaningSection {
    /// damping; 0 = undamped hyperbolic cleaning
    pub sigma: f64,
    #[serde(default = "one")]
    pub over_clean: f64,
    /// "psi_over_ch" (TPB16, default) or "psi" (TP12)
    #[serde(default = "d_form")]
    pub form: String,
    /// "per_particle" (default) or "global"
    #[serde(default = "d_speed")]
    pub speed: String,
    /// "difference" (default), "symmetric" or "non_conjugate"
    #[serde(default = "d_divb")]
    pub div_b: String,
}

fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn d_form() -> String {
    "psi_over_ch".into()
}
fn d_speed() -> String {
    "per_particle".into()
}
fn d_divb() -> String {
    crate::config::DivBOperator::default().name().into()
}
fn d_none() -> String {
    "none".into()
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ViscositySection {
    #[serde(default = "one")]
    pub alpha: f64,
    #[serde(default = "two")]
    pub beta: f64,
    /// "none" or "morris_monaghan"
    #[serde(default = "d_none")]
    pub switch: String,
    #[serde(default)]
    pub alpha_min: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ResistivitySection {
    #[serde(default = "one")]
    pub alpha_b: f64,
    /// "none" or "tricco_price"
    #[serde(default = "d_none")]
    pub switch: String,
    /// the signal speed: "phantom" (|v_ab x rhat|, the default), "ndspmhd", "tp13" or "wave"
    #[serde(default = "d_signal")]
    pub signal: String,
}

fn d_signal() -> String {
    crate::config::ResistivitySignal::default().name().into()
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ConductivitySection {
    #[serde(default = "one")]
    pub alpha_u: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// simulated time between snapshots and diagnostics rows
    #[serde(default = "d_every")]
    pub every: f64,
    /// write PNG pictures at the end
    #[serde(default = "d_true")]
    pub pictures: bool,
    /// write snapshots
    #[serde(default = "d_true")]
    pub snapshots: bool,
}

fn d_every() -> f64 {
    0.1
}
fn d_true() -> bool {
    true
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            every: d_every(),
            pictures: true,
            snapshots: true,
        }
    }
}
