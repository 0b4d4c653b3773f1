//! From a parsed scene file to a validated scene and its initial conditions.
use super::schema::*;
use super::SceneError;
use crate::config::*;
use crate::kernels::KernelKind;
use crate::setups::{gravitating, problems, Setup};

/// A validated scene: the file as written, plus the physics and numerics it implies.
#[derive(Debug, Clone)]
pub struct Scene {
    pub file: SceneFile,
    pub physics: Physics,
    pub numerics: Numerics,
    /// the TOML text it came from (stored in snapshots)
    pub text: String,
}

fn bad(origin: &str, key: &str, msg: impl std::fmt::Display) -> SceneError {
    SceneError(format!("{origin}: `{key}` {msg}"))
}

/// `value` if it is one of the choices `keys.rs` lists for `key`.
fn choice(origin: &str, key: &str, value: &str) -> Result<&'static str, SceneError> {
    let allowed = super::keys::choices(key);
    allowed.iter().copied().find(|a| *a == value).ok_or_else(|| {
        bad(
            origin,
            key,
            format!(
                "is \"{value}\"; allowed: {}",
                allowed
                    .iter()
                    .map(|a| format!("\"{a}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })
}

fn positive(origin: &str, key: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(origin, key, format!("is {v}; it must be a positive number")))
    }
}

impl Scene {
    pub fn from_file(file: SceneFile, origin: &str) -> Result<Scene, SceneError> {
        let text = toml::to_string(&file).unwrap_or_default();
        let s = &file.scene;
        // the name is a folder under the output directory: never a path out of it
        let name_ok = !s.name.is_empty()
            && !s.name.starts_with('.')
            && s.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if !name_ok {
            return Err(bad(
                origin,
                "scene.name",
                format!(
                    "is \"{}\"; it names the output folder runs/<name>/, so it may hold letters, digits, `_`, `-` and `.` (not first)",
                    s.name
                ),
            ));
        }
        if !(1..=3).contains(&s.dimension) {
            return Err(bad(
                origin,
                "scene.dimension",
                format!("is {}; it must be 1, 2 or 3", s.dimension),
            ));
        }
        if !(s.end_time.is_finite() && s.end_time >= 0.0) {
            return Err(bad(
                origin,
                "scene.end_time",
                format!("is {}; it must be zero or positive", s.end_time),
            ));
        }
        // numerics
        let n = &file.numerics;
        let kernel = KernelKind::parse(choice(origin, "numerics.kernel", &n.kernel)?).expect("a kernel's own name");
        let hfact = n.hfact.unwrap_or(kernel.default_hfact());
        if !(hfact.is_finite() && (0.5..=3.0).contains(&hfact)) {
            return Err(bad(
                origin,
                "numerics.hfact",
                format!("is {hfact}; allowed range 0.5 to 3 (M4: 1.2, M6: 1.0, C2: 1.3, C4: 1.5)"),
            ));
        }
        let courant = positive(origin, "numerics.courant", n.courant)?;
        if courant > 1.0 {
            return Err(bad(
                origin,
                "numerics.courant",
                format!("is {courant}; it must be at most 1 (default 0.3)"),
            ));
        }
        let force_factor = positive(origin, "numerics.force_factor", n.force_factor)?;
        let h_tol = positive(origin, "numerics.h_tolerance", n.h_tolerance)?;
        if h_tol > 1e-2 {
            return Err(bad(
                origin,
                "numerics.h_tolerance",
                format!("is {h_tol}; it must be at most 1e-2 (default 1e-4)"),
            ));
        }
        // units: both keys, positive
        let units = match &file.units {
            None => None,
            Some(u) => Some(Units {
                length_cm: positive(origin, "units.length_cm", u.length_cm)?,
                mass_g: positive(origin, "units.mass_g", u.mass_g)?,
            }),
        };
        // equation of state
        let e = &file.eos;
        let kind = choice(origin, "eos.type", &e.kind)?;
        if kind != "barotropic" {
            for (key, given) in [
                ("eos.sound_speed_cm_s", e.sound_speed_cm_s.is_some()),
                ("eos.critical_densities_g_cm3", e.critical_densities_g_cm3.is_some()),
                ("eos.gammas", e.gammas.is_some()),
                ("eos.medium_sound_speed_cm_s", e.medium_sound_speed_cm_s.is_some()),
                ("eos.medium_density_g_cm3", e.medium_density_g_cm3.is_some()),
                ("eos.medium_width", e.medium_width.is_some()),
            ] {
                if given {
                    return Err(bad(origin, key, "is only for `type = \"barotropic\"`"));
                }
            }
        }
        let eos = match kind {
            "barotropic" => barotropic(origin, e, units.as_ref())?,
            "adiabatic" => {
                let gamma = e.gamma.ok_or_else(|| {
                    bad(
                        origin,
                        "eos.gamma",
                        "is missing; an adiabatic EOS needs gamma > 1 (for example 1.6666667)",
                    )
                })?;
                if !(gamma.is_finite() && gamma > 1.0) {
                    return Err(bad(
                        origin,
                        "eos.gamma",
                        format!("is {gamma}; it must be greater than 1"),
                    ));
                }
                if e.sound_speed.is_some() {
                    return Err(bad(origin, "eos.sound_speed", "is only for `type = \"isothermal\"`"));
                }
                Eos::Adiabatic { gamma }
            }
            _ => {
                let cs = e.sound_speed.ok_or_else(|| {
                    bad(
                        origin,
                        "eos.sound_speed",
                        "is missing; an isothermal EOS needs a sound speed > 0",
                    )
                })?;
                if e.gamma.is_some() {
                    return Err(bad(origin, "eos.gamma", "is only for `type = \"adiabatic\"`"));
                }
                Eos::Isothermal {
                    cs: positive(origin, "eos.sound_speed", cs)?,
                }
            }
        };
        // physics: each effect only if named
        let p = &file.physics;
        let gravity = match &p.gravity {
            None => None,
            Some(g) => {
                if s.dimension != 3 {
                    return Err(bad(
                        origin,
                        "physics.gravity",
                        format!("is 3D only; this scene is {}D", s.dimension),
                    ));
                }
                let t = g.opening_angle;
                if !(t.is_finite() && t > 0.0 && t <= 1.0) {
                    return Err(bad(
                        origin,
                        "physics.gravity.opening_angle",
                        format!("is {t}; it must be in (0, 1] (default 0.5)"),
                    ));
                }
                Some(Gravity { opening_angle: t })
            }
        };
        let needs_mhd = |key: &str| -> Result<(), SceneError> {
            if p.mhd {
                Ok(())
            } else {
                Err(bad(origin, key, "needs `physics.mhd = true`"))
            }
        };
        let borve = match &p.borve {
            None => None,
            Some(b) => {
                needs_mhd("physics.borve")?;
                Some(match choice(origin, "physics.borve", b)? {
                    "always" => Borve::Always,
                    _ => Borve::BetaRamp,
                })
            }
        };
        let cleaning = match &p.cleaning {
            None => None,
            Some(c) => {
                needs_mhd("physics.cleaning")?;
                if !(c.sigma.is_finite() && c.sigma >= 0.0) {
                    return Err(bad(
                        origin,
                        "physics.cleaning.sigma",
                        format!(
                            "is {}; it must be >= 0 (0 = undamped; 2D optimum 0.2-0.3, 3D 0.8-1.2)",
                            c.sigma
                        ),
                    ));
                }
                if !(c.over_clean.is_finite() && c.over_clean >= 1.0) {
                    return Err(bad(
                        origin,
                        "physics.cleaning.over_clean",
                        format!("is {}; it must be >= 1", c.over_clean),
                    ));
                }
                Some(Cleaning {
                    sigma: c.sigma,
                    over_clean: c.over_clean,
                    form: match choice(origin, "physics.cleaning.form", &c.form)? {
                        "psi" => CleaningForm::Psi,
                        _ => CleaningForm::PsiOverCh,
                    },
                    speed: match choice(origin, "physics.cleaning.speed", &c.speed)? {
                        "global" => CleaningSpeed::Global,
                        _ => CleaningSpeed::PerParticle,
                    },
                    // the force loop's own values (`effect div_b` in force_ops.rs)
                    div_b: DivBOperator::parse(choice(origin, "physics.cleaning.div_b", &c.div_b)?)
                        .expect("one of its own names"),
                })
            }
        };
        let viscosity = match &p.viscosity {
            None => None,
            Some(v) => {
                let alpha = positive(origin, "physics.viscosity.alpha", v.alpha)?;
                let beta = positive(origin, "physics.viscosity.beta", v.beta)?;
                let switch = choice(origin, "physics.viscosity.switch", &v.switch)?;
                // a switch's alpha ranges from alpha_min (ndspmhd's 0.1 for Morris-Monaghan,
                // Phantom's 0 for Cullen-Dehnen) to alpha
                let alpha_min = |default: f64| -> Result<f64, SceneError> {
                    let alpha_min = v.alpha_min.unwrap_or(default);
                    if !(0.0..=alpha).contains(&alpha_min) {
                        return Err(bad(
                            origin,
                            "physics.viscosity.alpha_min",
                            format!("is {alpha_min}; it must be between 0 and alpha = {alpha}"),
                        ));
                    }
                    Ok(alpha_min)
                };
                let switch = match switch {
                    "morris_monaghan" => ViscositySwitch::MorrisMonaghan {
                        alpha_min: alpha_min(0.1)?,
                        alpha_max: alpha,
                    },
                    "cullen_dehnen" => ViscositySwitch::CullenDehnen {
                        alpha_min: alpha_min(0.0)?,
                        alpha_max: alpha,
                    },
                    _ => {
                        if v.alpha_min.is_some() {
                            return Err(bad(
                                origin,
                                "physics.viscosity.alpha_min",
                                "is only for a switch (`switch = \"morris_monaghan\"` or `\"cullen_dehnen\"`)",
                            ));
                        }
                        ViscositySwitch::Constant
                    }
                };
                Some(Viscosity { alpha, beta, switch })
            }
        };
        let resistivity = match &p.resistivity {
            None => None,
            Some(r) => {
                needs_mhd("physics.resistivity")?;
                Some(Resistivity {
                    alpha_b: positive(origin, "physics.resistivity.alpha_b", r.alpha_b)?,
                    switch: match choice(origin, "physics.resistivity.switch", &r.switch)? {
                        "tricco_price" => ResistivitySwitch::TriccoPrice,
                        _ => ResistivitySwitch::Constant,
                    },
                    signal: ResistivitySignal::parse(choice(origin, "physics.resistivity.signal", &r.signal)?)
                        .expect("one of its own names"),
                })
            }
        };
        let conductivity = match &p.conductivity {
            None => None,
            Some(c) => {
                if matches!(eos, Eos::Isothermal { .. }) {
                    return Err(bad(
                        origin,
                        "physics.conductivity",
                        "needs an adiabatic EOS (there is no thermal energy to conduct)",
                    ));
                }
                Some(positive(origin, "physics.conductivity.alpha_u", c.alpha_u)?)
            }
        };
        let physics = Physics {
            eos,
            mhd: p.mhd,
            borve,
            cleaning,
            viscosity,
            resistivity,
            conductivity,
            gradients: false,
            euler_potentials: p.euler_potentials,
            gravity,
            units,
        };
        if p.euler_potentials {
            needs_mhd("physics.euler_potentials")?;
            if p.cleaning.is_some() {
                return Err(bad(
                    origin,
                    "physics.euler_potentials",
                    "replaces divergence cleaning: remove `[physics.cleaning]` or set `euler_potentials = false`",
                ));
            }
            if !(file.setup.problem == "orszag_tang" && s.dimension == 2) {
                return Err(bad(origin, "physics.euler_potentials", format!("needs the potentials of the initial field: the built-in setups provide them for `orszag_tang` in 2D, not `{}` in {}D", file.setup.problem, s.dimension)));
            }
        }
        let numerics = Numerics {
            kernel,
            hfact,
            h_tol,
            courant,
            force_factor,
            reorder_every: n.reorder_every,
            time_steps: TimeSteps::parse(choice(origin, "numerics.time_steps", &n.time_steps)?)
                .ok_or_else(|| bad(origin, "numerics.time_steps", "has no time-step scheme"))?,
        };
        // output and setup
        positive(origin, "output.every", file.output.every)?;
        let prob = choice(origin, "setup.problem", &file.setup.problem)?;
        let dims: &[usize] = match prob {
            "orszag_tang" => &[2, 3],
            "brio_wu" => &[1],
            "alfven_wave" => &[2, 3],
            "divergence_advection" | "density_jump" => &[2],
            "mhd_blast" => &[2, 3],
            "evrard" | "polytrope" | "sphere_in_box" => &[3],
            _ => &[1, 2, 3],
        };
        if !dims.contains(&s.dimension) {
            return Err(bad(
                origin,
                "scene.dimension",
                format!("is {}; the `{prob}` setup exists in {dims:?}D", s.dimension),
            ));
        }
        if prob == "snapshot" {
            if file.setup.file.is_none() {
                return Err(bad(
                    origin,
                    "setup.file",
                    "is missing; `problem = \"snapshot\"` starts from the snapshot file named there",
                ));
            }
        } else {
            match file.setup.resolution {
                None => {
                    return Err(bad(
                        origin,
                        "setup.resolution",
                        "is missing; give the number of particles across x (for example 64)",
                    ))
                }
                Some(r) if r < 4 => {
                    return Err(bad(
                        origin,
                        "setup.resolution",
                        format!("is {r}; it must be at least 4"),
                    ))
                }
                Some(r) if r > 4096 => return Err(bad(origin, "setup.resolution", format!("is {r}; at most 4096"))),
                _ => {}
            }
        }
        if file.setup.moving.is_some() && !matches!(prob, "divergence_advection" | "density_jump") {
            return Err(bad(origin, "setup.moving", format!("is not a parameter of `{prob}`")));
        }
        if file.setup.field.is_some() && prob != "mhd_blast" {
            return Err(bad(origin, "setup.field", format!("is not a parameter of `{prob}`")));
        }
        if prob == "sphere_in_box" && units.is_none() {
            return Err(bad(
                origin,
                "units",
                "is missing; `sphere_in_box` is set up in cgs (add `[units]` with `length_cm = 1e16`, `mass_g = 1.98840987e33`)",
            ));
        }
        if matches!(
            prob,
            "orszag_tang"
                | "brio_wu"
                | "alfven_wave"
                | "divergence_advection"
                | "density_jump"
                | "mhd_blast"
                | "sphere_in_box"
        ) && !p.mhd
        {
            return Err(bad(
                origin,
                "physics.mhd",
                format!("must be true for the magnetised `{prob}` setup"),
            ));
        }
        Ok(Scene {
            file,
            physics,
            numerics,
            text,
        })
    }

    pub fn dim(&self) -> usize {
        self.file.scene.dimension
    }
}

/// Initial conditions of a scene (snapshots are read by `io::snapshot`).
pub fn build_setup(scene: &Scene) -> Result<Setup, SceneError> {
    let st = &scene.file.setup;
    let res = st.resolution.unwrap_or(0);
    let d = scene.dim();
    let mut s = match st.problem.as_str() {
        "orszag_tang" if d == 2 => problems::orszag_tang_2d(res),
        "orszag_tang" => problems::orszag_tang_3d(res),
        "brio_wu" => problems::brio_wu(res),
        "alfven_wave" if d == 2 => problems::alfven_wave_2d(res),
        "alfven_wave" => problems::alfven_wave_3d(res),
        "divergence_advection" => problems::divergence_advection(res, st.moving.unwrap_or(false), false),
        "density_jump" => problems::divergence_advection(res, st.moving.unwrap_or(false), true),
        "mhd_blast" if d == 2 => problems::mhd_blast_2d(res, st.field.unwrap_or(3.0)),
        "mhd_blast" => problems::mhd_blast_3d(res, st.field.unwrap_or(10.0)),
        "evrard" => gravitating::evrard(res),
        "polytrope" => gravitating::polytrope(res),
        "sphere_in_box" => {
            gravitating::sphere_in_box(res, scene.physics.units.expect("checked: sphere_in_box has units"))
        }
        "snapshot" => return super::restart::setup_from_snapshot(scene).map_err(SceneError),
        other => {
            return Err(SceneError(format!(
                "setup `{other}` is read from a snapshot, not built"
            )))
        }
    };
    // the scene's choices replace the setup's defaults
    let gamma_setup = match s.physics.eos {
        Eos::Adiabatic { gamma } => Some(gamma),
        _ => None,
    };
    s.physics = scene.physics.clone();
    s.numerics = scene.numerics.clone();
    s.t_end = scene.file.scene.end_time;
    s.name = scene.file.scene.name.clone();
    // h from the scene's hfact
    let hf = scene.numerics.hfact / 1.2;
    s.particles.h.iter_mut().for_each(|h| *h *= hf);
    // the thermal energy was set with the setup's gamma: keep the pressure if gamma differs
    if let (Some(g0), Eos::Adiabatic { gamma }) = (gamma_setup, &scene.physics.eos) {
        if (g0 - gamma).abs() > 0.0 {
            s.particles.u.iter_mut().for_each(|u| *u *= (g0 - 1.0) / (gamma - 1.0));
        }
    }
    Ok(s)
}

/// Phantom's barotropic EOS from its cgs keys, in the scene's code units.
fn barotropic(origin: &str, e: &super::schema::EosSection, units: Option<&Units>) -> Result<Eos, SceneError> {
    let u = units.ok_or_else(|| {
        bad(
            origin,
            "eos.type",
            "`barotropic` has its densities and speeds in cgs: add `[units]` with `length_cm` and `mass_g`",
        )
    })?;
    if e.gamma.is_some() || e.sound_speed.is_some() {
        let key = if e.gamma.is_some() {
            "eos.gamma"
        } else {
            "eos.sound_speed"
        };
        return Err(bad(
            origin,
            key,
            "is not a key of `type = \"barotropic\"` (it takes `sound_speed_cm_s`)",
        ));
    }
    let cs = e.sound_speed_cm_s.ok_or_else(|| {
        bad(
            origin,
            "eos.sound_speed_cm_s",
            "is missing; a barotropic EOS needs c_s0 in cm/s (Phantom's cloud core: 21888)",
        )
    })?;
    let mut b = Barotropic::phantom(
        positive(origin, "eos.sound_speed_cm_s", cs)? / u.velocity_cm_s(),
        u.density_g_cm3(),
    );
    let four = |key: &str, v: &Option<Vec<f64>>| -> Result<Option<[f64; 4]>, SceneError> {
        match v {
            None => Ok(None),
            Some(v) => <[f64; 4]>::try_from(v.as_slice())
                .map(Some)
                .map_err(|_| bad(origin, key, format!("has {} values; it takes 4", v.len()))),
        }
    };
    if let Some(r) = four("eos.critical_densities_g_cm3", &e.critical_densities_g_cm3)? {
        if !(r[0] > 0.0 && r.windows(2).all(|w| w[0] < w[1]) && r.iter().all(|x| x.is_finite())) {
            return Err(bad(
                origin,
                "eos.critical_densities_g_cm3",
                format!("is {r:?}; they must be positive and increasing"),
            ));
        }
        b.rho = r.map(|x| x / u.density_g_cm3());
    }
    if let Some(g) = four("eos.gammas", &e.gammas)? {
        if !g.iter().all(|x| x.is_finite() && *x >= 1.0) {
            return Err(bad(origin, "eos.gammas", format!("is {g:?}; each must be >= 1")));
        }
        b.gamma = g;
    }
    match (e.medium_sound_speed_cm_s, e.medium_density_g_cm3) {
        (None, None) => {
            if e.medium_width.is_some() {
                return Err(bad(
                    origin,
                    "eos.medium_width",
                    "is only for a warm medium (`medium_sound_speed_cm_s` and `medium_density_g_cm3`)",
                ));
            }
        }
        (Some(c), Some(r)) => {
            let c = positive(origin, "eos.medium_sound_speed_cm_s", c)?;
            if c <= cs {
                return Err(bad(
                    origin,
                    "eos.medium_sound_speed_cm_s",
                    format!("is {c}; the warm medium must be hotter than c_s0 = {cs}"),
                ));
            }
            let rho0 = positive(origin, "eos.medium_density_g_cm3", r)? / u.density_g_cm3();
            if rho0 >= b.rho[0] {
                return Err(bad(
                    origin,
                    "eos.medium_density_g_cm3",
                    format!("is {r}; it must be below the first critical density"),
                ));
            }
            let drho = e.medium_width.unwrap_or(0.5);
            if !(drho > 0.0 && drho < 1.0) {
                return Err(bad(
                    origin,
                    "eos.medium_width",
                    format!("is {drho}; it must be in (0, 1) (default 0.5)"),
                ));
            }
            b.medium = Some(WarmMedium {
                cs: c / u.velocity_cm_s(),
                rho0,
                drho,
            });
        }
        (Some(_), None) => {
            return Err(bad(
                origin,
                "eos.medium_density_g_cm3",
                "is missing; a warm medium needs its density too",
            ))
        }
        (None, Some(_)) => {
            return Err(bad(
                origin,
                "eos.medium_sound_speed_cm_s",
                "is missing; a warm medium needs its sound speed too",
            ))
        }
    }
    Ok(Eos::Barotropic(b))
}
