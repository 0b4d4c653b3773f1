//! The command line as a user meets it: each kind of bad input gets one message naming the
//! key (and line) and what is allowed, and exit status 2; a good scene validates with 0;
//! Ctrl-C stops a run with a snapshot that a restart continues from.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_spmhd");

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spmhd-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spmhd(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("spawn spmhd")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const GOOD: &str = r#"[scene]
name = "cli_test"
dimension = 2
end_time = 0.02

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

[output]
every = 0.01
pictures = false
"#;

/// The `.h5` files in `dir`, sorted by name.
fn snapshots_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "h5"))
        .collect();
    v.sort();
    v
}

fn write_scene(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// Each bad scene: (what it breaks, the replacement, words the message must contain).
#[test]
fn every_kind_of_bad_scene_exits_2_naming_the_key() {
    let dir = tmpdir("bad");
    let cases: &[(&str, &str, &[&str])] = &[
        ("[setup]", "[setup\n", &["line 6"]),
        ("sigma = 0.2", "sigma = 0.2\nsigmaa = 1", &["sigmaa", "line 19"]),
        ("gamma = 1.4", "gamma = 1.0", &["eos.gamma", "greater than 1"]),
        ("sigma = 0.2", "sigma = -0.1", &["physics.cleaning.sigma"]),
        ("resolution = 16", "resolution = 0", &["setup.resolution"]),
        ("end_time = 0.02", "end_time = -1.0", &["scene.end_time"]),
        ("[eos]", "[numerics]\nhfact = 0.3\n\n[eos]", &["numerics.hfact"]),
        ("[eos]", "[numerics]\nhfact = 9.0\n\n[eos]", &["numerics.hfact"]),
        ("gamma = 1.4", "gamma = \"big\"", &["eos.gamma", "line 12"]),
        (
            "problem = \"orszag_tang\"\nresolution = 16",
            "problem = \"snapshot\"\nfile = \"/nonexistent/s.h5\"",
            &["setup.file", "/nonexistent/s.h5"],
        ),
    ];
    for (i, (from, to, words)) in cases.iter().enumerate() {
        let text = GOOD.replacen(from, to, 1);
        assert_ne!(text, GOOD, "case {i} did not change the scene");
        let path = write_scene(&dir, &format!("bad{i}.toml"), &text);
        for cmd in ["validate", "run"] {
            let o =
                spmhd(&[cmd, &path, "--out", dir.join("out").to_str().unwrap()][..if cmd == "run" { 4 } else { 2 }]);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "case {i} ({cmd}): {e}");
            assert!(e.starts_with("error: "), "case {i} ({cmd}): {e}");
            assert_eq!(e.trim_end().lines().count(), 1, "one message, case {i} ({cmd}): {e}");
            for w in *words {
                assert!(e.contains(w), "case {i} ({cmd}): missing {w:?} in {e}");
            }
            assert!(!e.contains("panicked"), "{e}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_scenes_and_corrupt_snapshots_exit_2() {
    let dir = tmpdir("missing");
    let o = spmhd(&["run", "no_such_scene"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no_such_scene"), "{}", stderr(&o));
    // a truncated snapshot: to restart from, and to render
    let corrupt = dir.join("corrupt.h5");
    std::fs::write(&corrupt, b"\x89HDF\r\n\x1a\nnot really").unwrap();
    let text = GOOD.replacen(
        "problem = \"orszag_tang\"\nresolution = 16",
        &format!("problem = \"snapshot\"\nfile = \"{}\"", corrupt.display()),
        1,
    );
    let path = write_scene(&dir, "restart.toml", &text);
    for args in [vec!["run", &path], vec!["validate", &path]] {
        let o = spmhd(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("corrupt.h5"), "{args:?}: {}", stderr(&o));
    }
    let o = spmhd(&["render", corrupt.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("corrupt.h5"), "{}", stderr(&o));
    let o = spmhd(&["render", dir.join("absent.h5").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_good_scene_validates_and_prints_its_plan() {
    let dir = tmpdir("good");
    let path = write_scene(&dir, "good.toml", GOOD);
    let o = spmhd(&["validate", &path]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.contains("divergence cleaning") && out.contains("force:"), "{out}");
    // an effect the scene does not name is not in the plan
    assert!(!out.contains("viscosity") && !out.contains("resistivity"), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Ctrl-C (SIGINT) stops the run after its current step with `stopped.h5` and status 130;
/// a scene that restarts from that file runs on to the end time.
#[cfg(unix)]
#[test]
fn ctrl_c_writes_a_snapshot_that_restarts() {
    use std::time::{Duration, Instant};
    let dir = tmpdir("sigint");
    let long = GOOD
        .replace("end_time = 0.02", "end_time = 50.0")
        .replace("every = 0.01", "every = 10.0");
    let path = write_scene(&dir, "long.toml", &long);
    let out = dir.join("out");
    let child = Command::new(BIN)
        .args(["run", &path, "--quiet", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // wait until the run is stepping (its first snapshot is written before the first step)
    let t0 = Instant::now();
    while !out.join("snap_00000.h5").exists() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(130), "{stdout}\n{}", stderr(&o));
    assert!(stdout.contains("interrupted at t ="), "{stdout}");
    let stopped = out.join("stopped.h5");
    let snap = spmhd::io::read_snapshot(&stopped).expect("stopped.h5 reads back");
    assert!(
        snap.step > 0 && snap.t > 0.0 && snap.t < 50.0,
        "step {} t {}",
        snap.step,
        snap.t
    );
    // restart from it to a near end time
    let t_end = snap.t + 0.005;
    let restart = GOOD
        .replace("end_time = 0.02", &format!("end_time = {t_end}"))
        .replacen(
            "problem = \"orszag_tang\"\nresolution = 16",
            &format!("problem = \"snapshot\"\nfile = \"{}\"", stopped.display()),
            1,
        );
    let rpath = write_scene(&dir, "restart.toml", &restart);
    let o = spmhd(&["run", &rpath, "--quiet", "--out", dir.join("out2").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("finished at t"),
        "restart did not finish"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run killed at any moment (SIGKILL, no chance to clean up) loses nothing it had written:
/// every snapshot in its folder reads (checksums verified), and the newest restarts and ends
/// with the same bits as the run that was never killed. A snapshot is written to a temporary
/// name and renamed, so a kill mid-write leaves only the temporary. The kills are timed from
/// the folder's activity: each waits for the k-th file to appear (a temporary or a
/// snapshot), then a delay that walks through a write.
#[cfg(unix)]
#[test]
fn killed_runs_leave_only_whole_snapshots_that_restart_to_the_same_bits() {
    use std::time::{Duration, Instant};
    const KILLS: usize = 20;
    let dir = tmpdir("killed");
    let t_end = 0.06;
    let scene = |problem: &str| {
        GOOD.replacen("end_time = 0.02", &format!("end_time = {t_end}"), 1)
            .replacen("problem = \"orszag_tang\"\nresolution = 16", problem, 1)
            .replacen("resolution = 16", "resolution = 32", 1)
            .replacen("every = 0.01", "every = 0.004", 1)
    };
    let path = write_scene(&dir, "run.toml", &scene("problem = \"orszag_tang\"\nresolution = 32"));
    // the run that is never killed
    let whole = dir.join("whole");
    let o = spmhd(&["run", &path, "--quiet", "--out", whole.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let last_of = |d: &Path| {
        snapshots_in(d)
            .into_iter()
            .rfind(|p| p.file_name().unwrap().to_str().unwrap().starts_with("snap_"))
            .expect("a snapshot")
    };
    let want = spmhd::io::read_snapshot(&last_of(&whole)).unwrap();
    let mut restarted = 0;
    for k in 0..KILLS {
        let out = dir.join(format!("out{k}"));
        let mut child = Command::new(BIN)
            .args(["run", &path, "--out", out.to_str().unwrap(), "--quiet"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // the (k / 2 + 1)-th file in the folder, then 0-9 ms: early and late in a write
        let files = k / 2 + 1;
        let t0 = Instant::now();
        while std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0) < files && t0.elapsed() < Duration::from_secs(30)
        {
            std::thread::sleep(Duration::from_micros(200));
        }
        std::thread::sleep(Duration::from_millis((k * 7 % 10) as u64));
        child.kill().unwrap();
        child.wait().unwrap();
        let snaps = snapshots_in(&out);
        for s in &snaps {
            spmhd::io::read_snapshot(s).unwrap_or_else(|e| panic!("kill {k}: {}: {e}", s.display()));
        }
        if snaps.is_empty() {
            continue;
        }
        // the newest restarts and ends on the same bits
        let newest = last_of(&out);
        let rp = write_scene(
            &dir,
            &format!("restart{k}.toml"),
            &scene(&format!("problem = \"snapshot\"\nfile = \"{}\"", newest.display())),
        );
        let rout = dir.join(format!("restart{k}"));
        let o = spmhd(&["run", &rp, "--quiet", "--out", rout.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "kill {k}: {}", stderr(&o));
        let got = spmhd::io::read_snapshot(&last_of(&rout)).unwrap();
        assert_eq!(got.t.to_bits(), want.t.to_bits(), "kill {k}");
        for (a, b) in got.particles.x.iter().zip(&want.particles.x) {
            assert!(
                a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits()),
                "kill {k}: positions differ"
            );
        }
        for (a, b) in got.particles.bevol.iter().zip(&want.particles.bevol) {
            assert!(
                a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits()),
                "kill {k}: B/rho differs"
            );
        }
        assert!(
            got.particles
                .u
                .iter()
                .zip(&want.particles.u)
                .all(|(p, q)| p.to_bits() == q.to_bits()),
            "kill {k}: u"
        );
        restarted += 1;
    }
    eprintln!("{KILLS} kills: every snapshot left whole; {restarted} restarts from the newest ended on the uninterrupted run's bits");
    assert!(restarted >= KILLS / 2, "{restarted}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `validate` answers without building a set-up too large for the machine, and `run` refuses
/// it with the estimate: the 3D slab at 4096 across is 465 million particles.
#[test]
fn a_scene_too_large_validates_at_once_and_is_refused_by_run() {
    let dir = tmpdir("huge");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/orszag_tang_3d.toml"))
        .unwrap()
        .replacen("resolution = 64", "resolution = 4096", 1);
    let path = write_scene(&dir, "huge.toml", &text);
    let o = spmhd(&["validate", &path]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // 4096 x 4730 x 24 = 464,977,920, estimated from small lattices within 2%
    let n: f64 = out
        .split("about ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no estimate in {out}"));
    assert!((n / 464_977_920.0 - 1.0).abs() < 0.02, "{out}");
    let o = spmhd(&["run", &path, "--out", dir.join("out").to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("GB") && e.contains("setup.resolution"), "{e}");
    assert!(!dir.join("out").exists(), "nothing written");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A scene's name cannot choose a path outside the output folder.
#[test]
fn a_scene_named_like_a_path_is_refused() {
    let dir = tmpdir("escape");
    let path = write_scene(
        &dir,
        "escape.toml",
        &GOOD.replacen("name = \"cli_test\"", "name = \"../../escaped\"", 1),
    );
    for cmd in ["validate", "run"] {
        let o = spmhd(&[cmd, &path]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("scene.name"), "{}", stderr(&o));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A full disk: the run's files may not grow past 64 kB (RLIMIT_FSIZE, SIGXFSZ ignored, so a
/// write past it fails with EFBIG), less than one snapshot. The run stops with a message
/// naming the file and the cause and a non-zero status; the snapshot an earlier run wrote
/// under that name is intact, and no temporary file is left.
#[cfg(unix)]
#[test]
fn a_full_disk_stops_the_run_and_keeps_the_previous_snapshot() {
    use std::os::unix::process::CommandExt;
    let dir = tmpdir("full");
    let path = write_scene(&dir, "full.toml", GOOD);
    let out = dir.join("out");
    let o = spmhd(&["run", &path, "--quiet", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let first = out.join("snap_00000.h5");
    let before = std::fs::read(&first).unwrap();
    assert!(
        before.len() > 64 * 1024,
        "a snapshot is larger than the limit: {}",
        before.len()
    );
    let mut cmd = Command::new(BIN);
    cmd.args(["run", &path, "--quiet", "--out", out.to_str().unwrap()]);
    unsafe {
        cmd.pre_exec(|| {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: 64 * 1024,
                rlim_max: 64 * 1024,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let o = cmd.output().unwrap();
    let e = stderr(&o);
    assert_ne!(o.status.code(), Some(0), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(
        e.contains("snap_00000.h5") && (e.contains("large") || e.contains("EFBIG") || e.contains("27")),
        "{e}"
    );
    assert_eq!(
        std::fs::read(&first).unwrap(),
        before,
        "the previous snapshot is intact"
    );
    let tmp: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "tmp"))
        .collect();
    assert!(tmp.is_empty(), "temporary files left: {tmp:?}");
    eprintln!("full disk: {}", e.trim());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Corrupted snapshots through the command line: bit flips and truncations of a real
/// snapshot, given to `render` and to a restart scene (`validate` and `run`). Each exits 0
/// (a flip in an unused byte) or 2 with one message naming the file; never a panic.
#[test]
fn corrupted_snapshots_exit_2_through_render_and_restart() {
    let dir = tmpdir("corrupt-cli");
    let path = write_scene(&dir, "s.toml", GOOD);
    let out = dir.join("out");
    let o = spmhd(&["run", &path, "--quiet", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let clean = std::fs::read(out.join("snap_00001.h5")).unwrap();
    let mut seed = 0x2545f4914f6cdd1du64;
    let mut next = |n: usize| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % n as u64) as usize
    };
    let bad = dir.join("bad.h5");
    let restart = write_scene(
        &dir,
        "restart.toml",
        &GOOD.replacen(
            "problem = \"orszag_tang\"\nresolution = 16",
            &format!("problem = \"snapshot\"\nfile = \"{}\"", bad.display()),
            1,
        ),
    );
    let (mut refused, mut accepted) = (0, 0);
    for case in 0..40 {
        let mut bytes = clean.clone();
        let at = next(bytes.len());
        if case % 2 == 0 {
            bytes[at] ^= 1 << next(8);
        } else {
            bytes.truncate(at);
        }
        std::fs::write(&bad, &bytes).unwrap();
        for args in [
            vec![
                "render",
                bad.to_str().unwrap(),
                "--out",
                dir.join("pics").to_str().unwrap(),
            ],
            vec!["validate", &restart],
            vec!["run", &restart, "--quiet", "--out", dir.join("rout").to_str().unwrap()],
        ] {
            let o = spmhd(&args);
            let e = stderr(&o);
            assert!(!e.contains("panicked"), "case {case} {args:?}: {e}");
            match o.status.code() {
                Some(0) => accepted += 1,
                Some(2) => {
                    assert!(
                        e.contains("bad.h5") && e.trim_end().lines().count() == 1,
                        "case {case} {args:?}: {e}"
                    );
                    refused += 1;
                }
                c => panic!("case {case} {args:?}: exit {c:?}: {e}"),
            }
        }
    }
    eprintln!("40 corrupted snapshots x (render, validate, run): {refused} refused with exit 2, {accepted} accepted");
    assert!(refused > 60, "{refused}");
    std::fs::remove_dir_all(&dir).unwrap();
}
