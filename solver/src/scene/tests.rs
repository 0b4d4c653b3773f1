use super::*;

fn err(text: &str) -> String {
    parse(text, "test.toml").unwrap_err().0
}

const GOOD: &str = r#"
[scene]
name = "t"
dimension = 2
end_time = 0.1
[setup]
problem = "orszag_tang"
resolution = 16
[eos]
type = "adiabatic"
gamma = 1.4
[physics]
mhd = true
[physics.cleaning]
sigma = 0.2
"#;

#[test]
fn every_builtin_scene_parses_and_builds() {
    for (name, text) in BUILTIN {
        let s = parse(text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let setup = build_setup(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(setup.particles.len() > 10, "{name}");
        assert_eq!(setup.dim, s.dim(), "{name}");
    }
}

#[test]
fn only_the_named_effects_are_on() {
    let s = parse(GOOD, "t").unwrap();
    assert!(s.physics.mhd && s.physics.cleaning.is_some());
    assert!(s.physics.viscosity.is_none() && s.physics.resistivity.is_none() && s.physics.conductivity.is_none());
    assert!(s.physics.borve.is_none());
}

#[test]
fn unknown_keys_are_rejected_with_their_line() {
    let e = err(&GOOD.replace("sigma = 0.2", "sigma = 0.2\nsigmaa = 1"));
    assert!(e.contains("line 16") && e.contains("sigmaa"), "{e}");
}

#[test]
fn out_of_range_values_name_the_key_and_what_is_allowed() {
    let cases = [
        ("gamma = 1.4", "gamma = 1.0", "eos.gamma"),
        ("sigma = 0.2", "sigma = -1", "physics.cleaning.sigma"),
        ("resolution = 16", "resolution = 0", "setup.resolution"),
        ("end_time = 0.1", "end_time = -1", "scene.end_time"),
        ("[eos]", "[numerics]\nhfact = 9\n[eos]", "numerics.hfact"),
        ("dimension = 2", "dimension = 1", "scene.dimension"),
        ("problem = \"orszag_tang\"", "problem = \"orszag\"", "setup.problem"),
        ("type = \"adiabatic\"", "type = \"polytropic\"", "eos.type"),
        ("mhd = true", "mhd = false", "physics.cleaning"),
    ];
    for (from, to, key) in cases {
        let text = GOOD.replace(from, to);
        assert_ne!(text, GOOD, "case {key} did not change the scene");
        let e = err(&text);
        assert!(e.contains(key), "{key}: {e}");
    }
}

#[test]
fn malformed_toml_is_reported_with_its_line() {
    let e = err("[scene\nname = 1");
    assert!(e.contains("line 1"), "{e}");
}
