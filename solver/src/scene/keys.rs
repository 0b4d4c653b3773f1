//! Every key of a scene file: its type, default, allowed values and meaning. The validation
//! in `build.rs` reads the allowed choices from here, `docs/scenes.md` is rendered from it,
//! and `tests.rs` checks it against the schema that serde reads (`schema.rs`).

/// One key of a scene file.
pub struct Key {
    /// dotted path, `table.key`
    pub path: &'static str,
    pub ty: &'static str,
    pub default: Default,
    pub allowed: Allowed,
    pub doc: &'static str,
}

/// What a key takes when a scene leaves it out.
pub enum Default {
    /// the scene must give it (in its table, if the table is optional)
    Required,
    /// this TOML value
    Value(&'static str),
    /// absent, or a value that depends on other keys (said how)
    Derived(&'static str),
}

/// The values a key accepts.
pub enum Allowed {
    Any,
    /// one of these strings
    Choices(&'static [&'static str]),
    /// a range or rule, as text
    Rule(&'static str),
}

use Allowed::*;
use Default::*;

pub const KEYS: &[Key] = &[
    Key { path: "scene.name", ty: "string", default: Required, allowed: Rule("letters, digits, `_`, `-`, `.`; names the output folder `runs/<name>/`"), doc: "the run's name" },
    Key { path: "scene.dimension", ty: "integer", default: Required, allowed: Rule("1, 2 or 3 (as the set-up allows)"), doc: "number of spatial dimensions" },
    Key { path: "scene.end_time", ty: "float", default: Required, allowed: Rule(">= 0"), doc: "simulated time at which the run stops (code units)" },
    Key { path: "scene.description", ty: "string", default: Value("\"\""), allowed: Any, doc: "free text, kept in snapshots" },
    Key { path: "setup.problem", ty: "string", default: Required, allowed: Choices(PROBLEMS), doc: "the initial conditions; `snapshot` restarts from `setup.file`" },
    Key { path: "setup.resolution", ty: "integer", default: Derived("required unless `problem = \"snapshot\"`"), allowed: Rule("4 to 4096"), doc: "particles across x (per row); for `brio_wu`, particles in [-0.5, 0.5]; for `evrard`, `polytrope` and `sphere_in_box`, lattice points across the sphere's diameter" },
    Key { path: "setup.moving", ty: "bool", default: Derived("false"), allowed: Rule("`divergence_advection`, `density_jump` only"), doc: "v = (1, 1, 0) if true" },
    Key { path: "setup.field", ty: "float", default: Derived("3 in 2D, 10 in 3D"), allowed: Rule("`mhd_blast` only"), doc: "the field strength B_x outside the blast (code units)" },
    Key { path: "setup.file", ty: "string", default: Derived("required with `problem = \"snapshot\"`"), allowed: Rule("a snapshot written by `spmhd run`"), doc: "the snapshot to restart from" },
    Key { path: "numerics.kernel", ty: "string", default: Value("\"M4\""), allowed: Choices(KERNELS), doc: "the smoothing kernel" },
    Key { path: "numerics.hfact", ty: "float", default: Derived("the kernel's: M4 1.2, M6 1.0, WendlandC2 1.3, WendlandC4 1.5"), allowed: Rule("0.5 to 3"), doc: "h = hfact (m/rho)^(1/d)" },
    Key { path: "numerics.courant", ty: "float", default: Value("0.3"), allowed: Rule("(0, 1]"), doc: "Courant factor of the time step" },
    Key { path: "numerics.force_factor", ty: "float", default: Value("0.25"), allowed: Rule("> 0"), doc: "factor of the force criterion of the time step" },
    Key { path: "numerics.h_tolerance", ty: "float", default: Value("0.0001"), allowed: Rule("(0, 0.01]"), doc: "relative tolerance of the h iteration" },
    Key { path: "numerics.time_steps", ty: "string", default: Value("\"global\""), allowed: Choices(&["global", "individual"]), doc: "`global`: every particle on the smallest step of any (the default: where the steps span little, as in the shock tubes and the blast, individual steps save no updates and cost their substeps); `individual`: each on its own power-of-two step, within one level of its neighbours', evaluated only when due, the pairs across levels kicked as pairs (pays where the steps span a wide range: a collapse). Both conserve momentum to round-off" },
    Key { path: "numerics.reorder_every", ty: "integer", default: Value("16"), allowed: Rule(">= 0"), doc: "steps between checks of the particles' order in memory (re-sorted along a Hilbert curve when they have scattered); 0 never" },
    Key { path: "eos.type", ty: "string", default: Required, allowed: Choices(&["adiabatic", "isothermal", "barotropic"]), doc: "equation of state; `barotropic` is Phantom's piecewise polytrope (`ieos = 8`, SPEC.md 2.4) and needs `[units]`" },
    Key { path: "eos.gamma", ty: "float", default: Derived("required with `type = \"adiabatic\"`"), allowed: Rule("> 1"), doc: "adiabatic index" },
    Key { path: "eos.sound_speed", ty: "float", default: Derived("required with `type = \"isothermal\"`"), allowed: Rule("> 0"), doc: "isothermal sound speed (code units)" },
    Key { path: "eos.sound_speed_cm_s", ty: "float", default: Derived("required with `type = \"barotropic\"`"), allowed: Rule("> 0"), doc: "the isothermal sound speed c_s0 below the first critical density (cm/s)" },
    Key { path: "eos.critical_densities_g_cm3", ty: "array of 4 floats", default: Derived("Phantom's: [1e-14, 1e-10, 1e-3, 1e-1]"), allowed: Rule("increasing, > 0; barotropic only"), doc: "the densities rho_1..rho_4 where the polytropic index changes (g/cm^3; Phantom's defaults)" },
    Key { path: "eos.gammas", ty: "array of 4 floats", default: Derived("Phantom's: [1.4, 1.1, 5/3, 1.1]"), allowed: Rule(">= 1; barotropic only"), doc: "the index gamma above each critical density (Phantom's defaults)" },
    Key { path: "eos.medium_sound_speed_cm_s", ty: "float", default: Derived("absent: no warm medium"), allowed: Rule("> sound_speed_cm_s; barotropic only, with `medium_density_g_cm3`"), doc: "the warm medium's isothermal sound speed (cm/s), below medium_density (1 - medium_width)" },
    Key { path: "eos.medium_density_g_cm3", ty: "float", default: Derived("absent: no warm medium"), allowed: Rule("> 0, below the first critical density"), doc: "rho_0: where the join from the medium reaches c_s0 (g/cm^3; Phantom's rhocrit0)" },
    Key { path: "eos.medium_width", ty: "float", default: Derived("0.5 (Phantom's drhocrit)"), allowed: Rule("(0, 1); with a warm medium"), doc: "the join's width, a fraction of rho_0 (Phantom's drhocrit)" },
    Key { path: "units.length_cm", ty: "float", default: Derived("absent: dimensionless code units"), allowed: Rule("> 0; with `mass_g`"), doc: "the code's length unit (cm); the time unit is sqrt(L^3/(G M)) (G = 1), snapshots carry all units" },
    Key { path: "units.mass_g", ty: "float", default: Derived("absent: dimensionless code units"), allowed: Rule("> 0; with `length_cm`"), doc: "the code's mass unit (g; 1.98840987e33 is a solar mass)" },
    Key { path: "physics.mhd", ty: "bool", default: Value("false"), allowed: Any, doc: "ideal MHD (evolves B/rho); the magnetised set-ups need it" },
    Key { path: "physics.euler_potentials", ty: "bool", default: Value("false"), allowed: Rule("needs `mhd`, no `[physics.cleaning]`; 2D `orszag_tang` only"), doc: "B = grad alpha x grad beta from advected potentials instead of evolving B" },
    Key { path: "physics.borve", ty: "string", default: Derived("absent: no correction"), allowed: Choices(&["always", "beta_ramp"]), doc: "the Borve et al. B(div B) source-term correction: everywhere, or Phantom's ramp in plasma beta (1 below 2, 0 above 10)" },
    Key { path: "physics.cleaning.sigma", ty: "float", default: Required, allowed: Rule(">= 0"), doc: "damping of the cleaning wave, tau = h/(sigma c_h); 0 is undamped" },
    Key { path: "physics.cleaning.over_clean", ty: "float", default: Value("1.0"), allowed: Rule(">= 1"), doc: "c_h = over_clean x v_fast" },
    Key { path: "physics.cleaning.form", ty: "string", default: Value("\"psi_over_ch\""), allowed: Choices(&["psi_over_ch", "psi"]), doc: "evolve psi/c_h (Tricco, Price & Bate 2016) or psi (Tricco & Price 2012)" },
    Key { path: "physics.cleaning.speed", ty: "string", default: Value("\"per_particle\""), allowed: Choices(&["per_particle", "global"]), doc: "c_h per particle, or the maximum over all particles" },
    Key { path: "physics.cleaning.div_b", ty: "string", default: Value("\"difference\""), allowed: Choices(DIV_B), doc: "the div B that drives psi: `difference` (with the symmetric grad psi; conjugate), `symmetric` (with the difference grad psi; conjugate), `non_conjugate` (both difference: Price & Monaghan 2005)" },
    Key { path: "physics.viscosity.alpha", ty: "float", default: Value("1.0"), allowed: Rule("> 0"), doc: "the viscosity parameter; with a switch, its maximum" },
    Key { path: "physics.viscosity.beta", ty: "float", default: Value("2.0"), allowed: Rule("> 0"), doc: "the quadratic (beta) term of the signal speed" },
    Key { path: "physics.viscosity.switch", ty: "string", default: Value("\"none\""), allowed: Choices(&["none", "morris_monaghan", "cullen_dehnen"]), doc: "constant alpha, the Morris & Monaghan (1997) switch or the Cullen & Dehnen (2010) switch in Phantom's form" },
    Key { path: "physics.viscosity.alpha_min", ty: "float", default: Derived("0.1 for `morris_monaghan` (ndspmhd), 0 for `cullen_dehnen` (Phantom)"), allowed: Rule("0 to alpha; with a switch only"), doc: "the switch's lowest alpha" },
    Key { path: "physics.resistivity.alpha_b", ty: "float", default: Value("1.0"), allowed: Rule("> 0"), doc: "the artificial resistivity's parameter; with a switch, its maximum" },
    Key { path: "physics.resistivity.switch", ty: "string", default: Value("\"none\""), allowed: Choices(&["none", "tricco_price"]), doc: "constant alpha_B, or Tricco & Price (2013): alpha_B = min(h\\|grad B\\|/\\|B\\|, 1)" },
    Key { path: "physics.resistivity.signal", ty: "string", default: Value("\"phantom\""), allowed: Choices(RESISTIVITY_SIGNAL), doc: "signal speed: `phantom` \\|v_ab x rhat\\|; `ndspmhd` \\|v_a - v_b\\|; `tp13` (v*_a + v*_b)/2 + \\|v_ab . rhat\\|, v* the fast speed along rhat; `wave` (v_wave,a + v_wave,b)/2 + \\|v_ab . rhat\\|" },
    Key { path: "physics.conductivity.alpha_u", ty: "float", default: Value("1.0"), allowed: Rule("> 0; adiabatic EOS only"), doc: "artificial thermal conductivity, v_sig = sqrt(\\|P_a - P_b\\|/rho_ab)" },
    Key { path: "physics.gravity.opening_angle", ty: "float", default: Value("0.5"), allowed: Rule("(0, 1]; 3D only"), doc: "self-gravity by an octree (G = 1, kernel softening with grad-h terms): a node is taken whole when its radius is below this fraction of its distance" },
    Key { path: "output.every", ty: "float", default: Value("0.1"), allowed: Rule("> 0"), doc: "simulated time between snapshots and diagnostics rows" },
    Key { path: "output.pictures", ty: "bool", default: Value("true"), allowed: Any, doc: "write PNG pictures at the end" },
    Key { path: "output.snapshots", ty: "bool", default: Value("true"), allowed: Any, doc: "write HDF5 snapshots" },
];

pub const PROBLEMS: &[&str] = &[
    "orszag_tang",
    "brio_wu",
    "alfven_wave",
    "divergence_advection",
    "density_jump",
    "mhd_blast",
    "evrard",
    "polytrope",
    "sphere_in_box",
    "snapshot",
];
pub const KERNELS: &[&str] = &["M4", "M6", "WendlandC2", "WendlandC4"];
/// the force loop's `div_b` values (a test checks them against `DivBOperator::ALL`)
pub const DIV_B: &[&str] = &["difference", "symmetric", "non_conjugate"];
/// the force loop's `resistivity_speed` values (checked against `ResistivitySignal::ALL`)
pub const RESISTIVITY_SIGNAL: &[&str] = &["phantom", "ndspmhd", "tp13", "wave"];

/// The key at `path`.
pub fn key(path: &str) -> &'static Key {
    KEYS.iter()
        .find(|k| k.path == path)
        .unwrap_or_else(|| panic!("scene key `{path}` is not in scene::keys::KEYS"))
}

/// The choices of the key at `path` (empty if it is not a choice).
pub fn choices(path: &str) -> &'static [&'static str] {
    match key(path).allowed {
        Choices(c) => c,
        _ => &[],
    }
}

/// `docs/scenes.md`.
pub fn markdown() -> String {
    let mut s = String::from(
        "# Scene files\n\n\
         A scene is a TOML file: `[scene]`, `[setup]`, `[numerics]`, `[eos]`, `[physics]` \
         (each effect a table of its own, present only if the scene asks for it) and `[output]`. \
         Unknown keys are errors. Units are code units with mu0 = 1. The built-in scenes are in \
         `scenes/`; `spmhd validate FILE` checks one without running it.\n\n\
         This page is generated from `solver/src/scene/keys.rs`, which the validation reads; \
         `SPMHD_WRITE_DOCS=1 cargo test -p spmhd --lib scene` rewrites it.\n",
    );
    let mut table = "";
    for k in KEYS {
        let (t, name) = k.path.rsplit_once('.').expect("table.key");
        if t != table {
            table = t;
            s += &format!("\n## `[{t}]`\n\n| key | type | default | allowed | meaning |\n|---|---|---|---|---|\n");
        }
        let default = match k.default {
            Required => "required".to_string(),
            Value(v) => format!("`{v}`"),
            Derived(d) => d.to_string(),
        };
        let allowed = match k.allowed {
            Any => "any".to_string(),
            Choices(c) => c.iter().map(|c| format!("`\"{c}\"`")).collect::<Vec<_>>().join(", "),
            Rule(r) => r.to_string(),
        };
        s += &format!("| `{name}` | {} | {default} | {allowed} | {} |\n", k.ty, k.doc);
    }
    s
}
