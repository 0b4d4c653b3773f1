use super::*;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;

/// Particles with every field filled with distinct, awkward values (negative zero,
/// subnormals, values with all mantissa bits used), so that a field written to the wrong
/// place or converted on the way shows up.
fn awkward_particles(n: usize) -> Particles {
    let mut k = 0u64;
    let mut next = || {
        k += 1;
        let s = (k as f64 * 0.6180339887498949).fract();
        match k % 7 {
            0 => -0.0,
            1 => 5e-324 * k as f64,
            2 => -s * 1e300,
            _ => s * std::f64::consts::PI / (k as f64).sqrt(),
        }
    };
    let mut p = Particles::new(vec![[0.0; 3]; n], vec![0.0; n], vec![0.0; n]);
    macro_rules! fill {
        ($($f:ident),*) => { $( for e in p.$f.iter_mut() { *e = next(); } )* };
    }
    macro_rules! fill3 {
        ($($f:ident),*) => { $( for e in p.$f.iter_mut() { for c in e.iter_mut() { *c = next(); } } )* };
    }
    fill!(u, psi_ev, alpha, alpha_ep, beta_ep, m, h, rho, omega, div_v, p, cs, vwave, c_h, psi, f_borve, alpha_b);
    fill!(dudt, div_b, div_b_sym, drhodt, vsig_max, dpsi, dalpha, alpha_loc, ddivv_dt, d2hdt2);
    fill3!(x, v, bevol, curl_v, b, dvdt, dbevol, grad_b, curl_b);
    p
}

fn bits_equal(a: &Particles, b: &Particles) -> Result<(), String> {
    macro_rules! cmp {
        ($($f:ident),*) => { $(
            if a.$f.len() != b.$f.len() { return Err(format!("{}: length", stringify!($f))); }
            for (i, (x, y)) in a.$f.iter().zip(&b.$f).enumerate() {
                if x.to_bits() != y.to_bits() {
                    return Err(format!("{}[{i}]: {x:e} vs {y:e}", stringify!($f)));
                }
            }
        )* };
    }
    macro_rules! cmpn {
        ($($f:ident),*) => { $(
            if a.$f.len() != b.$f.len() { return Err(format!("{}: length", stringify!($f))); }
            for (i, (x, y)) in a.$f.iter().zip(&b.$f).enumerate() {
                for c in 0..x.len() {
                    if x[c].to_bits() != y[c].to_bits() {
                        return Err(format!("{}[{i}][{c}]: {:e} vs {:e}", stringify!($f), x[c], y[c]));
                    }
                }
            }
        )* };
    }
    cmp!(u, psi_ev, alpha, alpha_ep, beta_ep, m, h, rho, omega, div_v, p, cs, vwave, c_h, psi, f_borve, alpha_b);
    cmp!(dudt, div_b, div_b_sym, drhodt, vsig_max, dpsi, dalpha, alpha_loc, ddivv_dt, d2hdt2);
    cmpn!(x, v, bevol, curl_v, b, dvdt, dbevol, grad_b, curl_b);
    Ok(())
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spmhd-io-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sample_domain() -> Domain {
    Domain::periodic_box([-0.5, -0.25, 0.0], [0.5, 0.75, 0.0], 2)
}

const SCENE: &str = "[scene]\nname = \"test\"\ndimension = 2\n# a comment with \"quotes\" and unicode: \u{3c8}/c_h\n";

#[test]
fn round_trip_is_bit_exact_for_every_field() {
    let dir = tmpdir("roundtrip");
    let path = dir.join("snap.h5");
    let p = awkward_particles(257);
    let dom = sample_domain();
    write_snapshot(&path, &p, 0.123_456_789_012_345_68, 4242, 2, &dom, SCENE, None, None).unwrap();
    assert!(!tmp_path(&path).exists(), "the temporary file is renamed away");
    let s = read_snapshot(&path).unwrap();
    bits_equal(&p, &s.particles).unwrap();
    assert!(s.complete);
    assert_eq!(s.t.to_bits(), 0.123_456_789_012_345_68f64.to_bits());
    assert_eq!(s.step, 4242);
    assert_eq!(s.dim, 2);
    assert_eq!(s.domain, dom);
    assert_eq!(s.scene_text, SCENE);
    assert!(s.list_origin().is_none(), "written without a list, read without one");
    // an open box too, in 3D, with the origin of a neighbour list (other positions and h
    // than the particles' own, as after steps that reused the list)
    let dom3 = Domain::open([-1.0, -2.0, -3.0], [1.0, 2.0, 3.0]);
    let lx: Vec<[f64; 3]> = p.x.iter().map(|x| [x[0] - 1e-3, -x[1], x[2] * 0.5]).collect();
    let lh: Vec<f64> = p.h.iter().map(|h| h * 0.99).collect();
    let list = ListOrigin { x: &lx, h: &lh };
    write_snapshot(&path, &p, 1.0, 1, 3, &dom3, "", Some(list), None).unwrap();
    let s = read_snapshot(&path).unwrap();
    assert_eq!(s.domain, dom3);
    assert_eq!(s.dim, 3);
    assert_eq!(s.scene_text, "");
    let o = s.list_origin().expect("the list's origin is kept");
    let xbits = |v: &[[f64; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(xbits(o.x), xbits(&lx));
    assert_eq!(
        o.h.iter().map(|h| h.to_bits()).collect::<Vec<_>>(),
        lh.iter().map(|h| h.to_bits()).collect::<Vec<_>>()
    );
    // an origin for another number of particles is refused, not written
    let e = write_snapshot(
        &path,
        &p,
        1.0,
        1,
        3,
        &dom3,
        "",
        Some(ListOrigin { x: &lx[1..], h: &lh }),
        None,
    )
    .unwrap_err();
    assert!(e.contains("neighbour list") && e.contains("257 particles"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn empty_particle_set_round_trips() {
    let dir = tmpdir("empty");
    let path = dir.join("snap.h5");
    let p = Particles::new(vec![], vec![], vec![]);
    write_snapshot(
        &path,
        &p,
        0.0,
        0,
        1,
        &Domain::open([0.0; 3], [1.0, 0.0, 0.0]),
        "",
        None,
        None,
    )
    .unwrap();
    let s = read_snapshot(&path).unwrap();
    assert_eq!(s.particles.len(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn derived_fields_are_what_the_header_says() {
    let p = awkward_particles(10);
    let bytes = snapshot_bytes(&p, 0.5, 3, 2, &sample_domain(), SCENE, None, None).unwrap();
    let f = File::from_bytes(bytes).unwrap();
    let b = f
        .dataset("PartType0/MagneticFluxDensities")
        .unwrap()
        .read_f64()
        .unwrap();
    let e = f.dataset("PartType0/DivergenceError").unwrap().read_f64().unwrap();
    for a in 0..10 {
        for k in 0..3 {
            assert_eq!(b[3 * a + k].to_bits(), (p.rho[a] * p.bevol[a][k]).to_bits());
        }
        assert_eq!(e[a].to_bits(), div_b_error(&p, a).to_bits());
    }
    let ids = f.dataset("PartType0/ParticleIDs").unwrap().read_u64().unwrap();
    assert_eq!(ids, (0..10).collect::<Vec<u64>>());
    let h = f.group("Header").unwrap().attrs().unwrap();
    assert_eq!(h["Units"].as_str(), Some(UNITS));
    assert_eq!(h["NumPart_ThisFile"].to_i64s().unwrap()[0], 10);
    assert_eq!(h["BoxSize"].to_f64s().unwrap(), vec![1.0]);
}

#[test]
fn missing_truncated_and_foreign_files_are_errors_naming_the_file() {
    let dir = tmpdir("bad");
    // missing
    let missing = dir.join("nothing_here.h5");
    let e = read_snapshot(&missing).unwrap_err();
    assert!(e.contains("nothing_here.h5") && e.contains("cannot read"), "{e}");
    // not HDF5
    let text = dir.join("notes.h5");
    std::fs::write(&text, "this is a text file, not a snapshot\n").unwrap();
    let e = read_snapshot(&text).unwrap_err();
    assert!(e.contains("notes.h5") && e.contains("not an HDF5 file"), "{e}");
    // empty
    let empty = dir.join("empty.h5");
    std::fs::write(&empty, "").unwrap();
    let e = read_snapshot(&empty).unwrap_err();
    assert!(e.contains("empty.h5") && e.contains("empty"), "{e}");
    // HDF5 but not a snapshot
    let other = dir.join("other.h5");
    let mut fb = FileBuilder::new();
    fb.create_dataset("data").with_f64_data(&[1.0, 2.0]);
    std::fs::write(&other, fb.finish().unwrap()).unwrap();
    let e = read_snapshot(&other).unwrap_err();
    assert!(e.contains("other.h5") && e.contains("Header"), "{e}");
    // truncated at many lengths: always an error, never a panic or a wrong snapshot
    let good = snapshot_bytes(&awkward_particles(50), 0.25, 7, 2, &sample_domain(), SCENE, None, None).unwrap();
    let cut = dir.join("cut.h5");
    let mut lengths: Vec<usize> = (1..64).map(|i| good.len() * i / 64).collect();
    lengths.extend([good.len() - 1, good.len() - 8, 8, 512, 2048]);
    for len in lengths {
        std::fs::write(&cut, &good[..len]).unwrap();
        match read_snapshot(&cut) {
            Err(e) => assert!(e.contains("cut.h5"), "{e}"),
            Ok(_) => panic!("a snapshot cut to {len} of {} bytes was read", good.len()),
        }
    }
    // overwritten with garbage here and there: never a panic (the reader's errors, or the
    // catch_unwind net, turn everything into messages); a damaged superblock is an error
    let mut caught = 0;
    for start in (0..good.len()).step_by(good.len() / 97 + 1).chain([0, 8, 16, 24]) {
        let mut bad = good.clone();
        for b in bad.iter_mut().skip(start).take(64) {
            *b ^= 0xA5;
        }
        std::fs::write(&cut, &bad).unwrap();
        if let Err(e) = read_snapshot(&cut) {
            assert!(e.contains("cut.h5"), "{e}");
            caught += 1;
        } else {
            assert!(start >= 64, "a snapshot with a damaged superblock at {start} was read");
        }
    }
    assert!(caught > 4, "only {caught} damaged files were noticed");
    // one truncated snapshot's message, for the record
    std::fs::write(&cut, &good[..good.len() / 2]).unwrap();
    eprintln!("truncated: {}", read_snapshot(&cut).unwrap_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_write_leaves_the_old_snapshot() {
    let dir = tmpdir("atomic");
    let path = dir.join("snap.h5");
    let p = awkward_particles(20);
    write_snapshot(&path, &p, 1.0, 1, 2, &sample_domain(), "", None, None).unwrap();
    // a particle set whose fields disagree in length cannot be written ...
    let mut bad = p.clone();
    bad.u.pop();
    let e = write_snapshot(&path, &bad, 2.0, 2, 2, &sample_domain(), "", None, None).unwrap_err();
    assert!(e.contains("`u`"), "{e}");
    // ... and the file on disk is still the good one
    let s = read_snapshot(&path).unwrap();
    assert_eq!(s.step, 1);
    // a folder that does not exist
    let e = write_snapshot(
        &dir.join("no/such/dir/snap.h5"),
        &p,
        1.0,
        1,
        2,
        &sample_domain(),
        "",
        None,
        None,
    )
    .unwrap_err();
    assert!(e.contains("cannot write snapshot"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The Python interpreter (SPMHD_PYTHON, or python3) if it imports `module`. Without it the
/// reader checks are skipped, except where SPMHD_REQUIRE_READERS is set (CI installs h5py
/// and yt in .ci/run), where its absence fails.
fn python_with(module: &str) -> Option<String> {
    let python = std::env::var("SPMHD_PYTHON").unwrap_or_else(|_| "python3".into());
    let has = std::process::Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if has {
        return Some(python);
    }
    assert!(
        std::env::var_os("SPMHD_REQUIRE_READERS").is_none(),
        "`{python} -c \"import {module}\"` fails, and SPMHD_REQUIRE_READERS is set"
    );
    eprintln!("note: `{python} -c \"import {module}\"` fails here; the {module} check is skipped");
    None
}

/// Run `script` with `args`; its output as `key -> the whole line`, for the lines that start
/// with a key and a space.
fn run_python(python: &str, script: &str, args: &[&str]) -> impl Fn(&str) -> String {
    let out = std::process::Command::new(python)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{python} failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{stdout}");
    move |k: &str| {
        stdout
            .lines()
            .find(|l| l.starts_with(&format!("{k} ")))
            .unwrap_or_else(|| panic!("no `{k}` in {stdout}"))
            .to_string()
    }
}

/// h5py reads the file (where Python has h5py: `python_with`).
#[test]
fn h5py_reads_a_snapshot() {
    let Some(python) = python_with("h5py") else { return };
    let dir = tmpdir("h5py");
    let path = dir.join("snap.h5");
    let mut p = awkward_particles(30);
    // values that print exactly as repr() of a Python float
    for a in 0..30 {
        p.x[a] = [a as f64 * 0.1, 1.0 / (a as f64 + 3.0), 0.0];
        p.rho[a] = 1.0 + a as f64;
        p.bevol[a] = [0.5, -0.25, a as f64];
    }
    write_snapshot(&path, &p, 0.375, 12, 2, &sample_domain(), SCENE, None, None).unwrap();
    let script = r#"
import sys, h5py
f = h5py.File(sys.argv[1], "r")
h = f["Header"].attrs
g = f["PartType0"]
def s(v):
    return v.decode() if isinstance(v, bytes) else str(v)
print("time", repr(float(h["Time"])))
print("step", int(h["Step"]))
print("dim", int(h["Dimension"]))
print("npart", int(h["NumPart_ThisFile"][0]))
print("box", repr(float(h["BoxSize"])))
print("units", s(h["Units"]))
print("scene_ok", s(h["Scene"]) == sys.argv[2])
print("coords", g["Coordinates"].shape, repr(float(g["Coordinates"][7, 1])))
print("B", g["MagneticFluxDensities"].shape, repr(float(g["MagneticFluxDensities"][5, 2])))
print("names", ",".join(sorted(g.keys())))
print("restart", ",".join(sorted(f["RestartState"].keys())))
print("allx", " ".join(repr(float(c)) for c in g["Coordinates"][()].ravel()))
print("allh", " ".join(repr(float(c)) for c in g["SmoothingLength"][()]))
"#;
    let line = run_python(&python, script, &[path.to_str().unwrap(), SCENE]);
    assert_eq!(line("time"), "time 0.375");
    assert_eq!(line("step"), "step 12");
    assert_eq!(line("dim"), "dim 2");
    assert_eq!(line("npart"), "npart 30");
    assert_eq!(line("box"), "box 1.0");
    assert_eq!(line("units"), format!("units {UNITS}"));
    assert_eq!(line("scene_ok"), "scene_ok True");
    assert_eq!(line("coords"), format!("coords (30, 3) {:?}", 1.0 / 10.0f64));
    assert_eq!(line("B"), format!("B (30, 3) {:?}", 6.0 * 5.0f64));
    for name in [
        "Coordinates",
        "Velocities",
        "Masses",
        "SmoothingLength",
        "Density",
        "InternalEnergy",
        "MagneticFluxDensities",
        "MagneticFluxDensitiesPerDensity",
        "CleaningField",
        "CleaningSpeed",
        "DivergenceError",
        "ParticleIDs",
    ] {
        assert!(line("names").contains(name), "{name} missing: {}", line("names"));
    }
    // h5py sees the RestartState datasets this crate's reader finds
    let file = File::open(&path).unwrap();
    let mut ours = file.group("RestartState").unwrap().datasets().unwrap();
    ours.sort();
    assert!(ours.len() > 20, "{ours:?}");
    assert_eq!(line("restart"), format!("restart {}", ours.join(",")));
    // every value exactly (Python's repr round-trips, Rust's parse rounds correctly)
    let vals = |k: &str| -> Vec<u64> {
        line(k)
            .split_whitespace()
            .skip(1)
            .map(|w| w.parse::<f64>().unwrap().to_bits())
            .collect()
    };
    let bits = |v: &[f64]| -> Vec<u64> { v.iter().map(|x| x.to_bits()).collect() };
    assert_eq!(vals("allx"), bits(&flat3(&p.x)));
    assert_eq!(vals("allh"), bits(&p.h));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Random bit flips anywhere in the file, and truncations at random lengths, are either
/// refused by the reader (the datasets' Fletcher-32 checksums, or the file's structure) or
/// leave what it reads unchanged (a flip in padding or an unused byte): never a panic, never
/// different values read silently. A flip inside the particle data is always refused.
/// 10,000 cases, about half of each (SPMHD_FUZZ_SCALE=k runs k times as many).
#[test]
fn a_flipped_bit_is_refused_never_read_silently() {
    let dir = tmpdir("bitflip");
    let path = dir.join("snap.h5");
    let mut p = awkward_particles(200);
    p.x[7] = [1234.5678, -8765.4321, 0.125];
    write_snapshot(&path, &p, 0.5, 3, 3, &sample_domain(), SCENE, None, None).unwrap();
    let clean = std::fs::read(&path).unwrap();
    let want = read_snapshot(&path).unwrap();
    let scale: u32 = std::env::var("SPMHD_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let cases = 10_000 * scale;
    let (refused, harmless, truncated, cuts) = (Cell::new(0u32), Cell::new(0u32), Cell::new(0u32), Cell::new(0u32));
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    // a flip (byte, bit) or a truncation: proptest draws them, and shrinks a failing one
    let damage = prop_oneof![
        (any::<Index>(), 0..8u8).prop_map(|(at, bit)| (at, Some(bit))),
        any::<Index>().prop_map(|at| (at, None)),
    ];
    let mut runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let outcome = runner.run(&damage, |(at, bit)| {
        let mut bytes = clean.clone();
        let at = at.index(bytes.len());
        match bit {
            Some(bit) => bytes[at] ^= 1 << bit,
            None => {
                bytes.truncate(at);
                cuts.set(cuts.get() + 1);
            }
        }
        std::fs::write(&path, &bytes).unwrap();
        match read_snapshot(&path) {
            Err(_) if bit.is_none() => truncated.set(truncated.get() + 1),
            Err(_) => refused.set(refused.get() + 1),
            Ok(s) => {
                let read_as_written = bits_equal(&s.particles, &want.particles).is_ok()
                    && (s.t, s.step, s.dim) == (want.t, want.step, want.dim)
                    && s.domain == want.domain
                    && s.scene_text == want.scene_text;
                prop_assert!(read_as_written, "damage at byte {at} was read silently");
                harmless.set(harmless.get() + 1);
            }
        }
        Ok(())
    });
    if let Err(e) = outcome {
        panic!("{e}");
    }
    let (refused, harmless, truncated, cuts) = (refused.get(), harmless.get(), truncated.get(), cuts.get());
    // the value 1234.5678 of Coordinates: a flip in it must be refused
    let needle = 1234.5678f64.to_le_bytes();
    let at = clean
        .windows(8)
        .position(|w| w == needle)
        .expect("the coordinate is in the file");
    let mut bytes = clean.clone();
    bytes[at + 3] ^= 0x10;
    std::fs::write(&path, &bytes).unwrap();
    let e = read_snapshot(&path).expect_err("a flipped coordinate must be refused");
    assert!(
        truncated > cuts * 9 / 10,
        "a truncated file is nearly always refused: {truncated}"
    );
    eprintln!("{cases} random bit flips and truncations (proptest): {} flips, {refused} refused and {harmless} read back identical; {cuts} truncations, {truncated} refused; a flipped coordinate: {e}", cases - cuts);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// yt opens a 2D and a 3D snapshot with its Gadget frontend, reads the particles' masses,
/// positions and densities as written and the box, and projects the density (where Python
/// has yt: `python_with`).
#[test]
fn yt_loads_a_snapshot() {
    let Some(python) = python_with("yt") else { return };
    let dir = tmpdir("yt");
    let script = r#"
import sys, yt, numpy as np
yt.set_log_level(50)
ds = yt.load(sys.argv[1])
ad = ds.all_data()
print("n", len(ad["PartType0", "Masses"]))
print("mass", repr(float(ad["PartType0", "Masses"].sum())))
print("rho_max", repr(float(ad["PartType0", "Density"].max())))
print("x_max", repr(float(ad["PartType0", "Coordinates"][:, 0].max())))
print("box", repr(float(ds.domain_right_edge[0] - ds.domain_left_edge[0])))
print("time", repr(float(ds.current_time)))
# an SPH projection of the density along z, on a 16 x 16 image
frb = ds.proj(("gas", "density"), 2).to_frb(ds.domain_width[0], 16)
img = np.asarray(frb["gas", "density"])
print("projection", bool(np.isfinite(img).all()), bool(img.max() > 0))
"#;
    for dim in [2, 3] {
        let path = dir.join(format!("snap_{dim}d.h5"));
        let per: usize = if dim == 2 { 8 } else { 4 };
        let n = per.pow(dim as u32);
        let mut p = awkward_particles(n);
        for a in 0..n {
            let c = [a % per, (a / per) % per, a / (per * per)];
            p.x[a] = [0.0; 3];
            for k in 0..dim {
                p.x[a][k] = (c[k] as f64 + 0.5) / per as f64;
            }
            p.m[a] = 1.0 / n as f64;
            p.rho[a] = 1.0 + a as f64 / 16.0;
            p.h[a] = 1.5 / per as f64;
        }
        let hi = if dim == 2 { [1.0, 1.0, 0.0] } else { [1.0; 3] };
        let dom = Domain::periodic_box([0.0; 3], hi, dim);
        write_snapshot(&path, &p, 0.25, 3, dim, &dom, SCENE, None, None).unwrap();
        let line = run_python(&python, script, &[path.to_str().unwrap()]);
        assert_eq!(line("n"), format!("n {n}"), "{dim}D");
        // the run's own figures: the total mass, the box, the densities and positions written
        let mass: f64 = p.m.iter().sum();
        assert_eq!(line("mass"), format!("mass {:?}", mass), "{dim}D");
        assert_eq!(line("box"), "box 1.0", "{dim}D");
        assert_eq!(
            line("rho_max"),
            format!("rho_max {:?}", 1.0 + (n - 1) as f64 / 16.0),
            "{dim}D"
        );
        assert_eq!(
            line("x_max"),
            format!("x_max {:?}", (per as f64 - 0.5) / per as f64),
            "{dim}D"
        );
        assert!(line("time").starts_with("time 0.25"), "{}", line("time"));
        assert_eq!(line("projection"), "projection True True", "{dim}D");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_scene_with_units_writes_them_as_gadget_and_swift_name_them() {
    let dir = tmpdir("units");
    let path = dir.join("snap.h5");
    let p = awkward_particles(9);
    let scene = crate::scene::builtin("collapse_small").unwrap();
    write_snapshot(&path, &p, 1.0, 1, 3, &sample_domain(), scene, None, None).unwrap();
    let file = hdf5_pure::File::open(&path).unwrap();
    let h = file.group("Header").unwrap().attrs().unwrap();
    let f = |a: &std::collections::HashMap<String, hdf5_pure::AttrValue>, k: &str| {
        a.get(k).and_then(|v| v.as_f64()).unwrap_or_else(|| panic!("{k}"))
    };
    assert_eq!(f(&h, "UnitLength_in_cm"), 1e16);
    assert_eq!(f(&h, "UnitMass_in_g"), 1.98840987e33);
    // t_u = sqrt(L^3 / (G M)) = 8.6805e10 s for 1e16 cm and a solar mass (G = 6.6743e-8 cgs)
    assert!(
        (f(&h, "UnitTime_in_s") / 8.6805e10 - 1.0).abs() < 1e-4,
        "{}",
        f(&h, "UnitTime_in_s")
    );
    assert!((f(&h, "UnitVelocity_in_cm_per_s") * f(&h, "UnitTime_in_s") / 1e16 - 1.0).abs() < 1e-12);
    let u = file.group("Units").unwrap().attrs().unwrap();
    assert_eq!(f(&u, "Unit length in cgs (U_L)"), 1e16);
    assert_eq!(f(&u, "Unit time in cgs (U_t)"), f(&h, "UnitTime_in_s"));
    // a scene without units writes none
    write_snapshot(&path, &p, 1.0, 1, 3, &sample_domain(), SCENE, None, None).unwrap();
    let file = hdf5_pure::File::open(&path).unwrap();
    assert!(!file
        .group("Header")
        .unwrap()
        .attrs()
        .unwrap()
        .contains_key("UnitLength_in_cm"));
    assert!(file.group("Units").is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
