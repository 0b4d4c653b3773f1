//! The scene parser and validator on input nobody chose by hand: every built-in scene with
//! random mutations (a line deleted, repeated or swapped; a value replaced by one from a set
//! of hostile values; the text cut short; a stray character). Every mutant is either a valid
//! scene, whose plan is made, or refused with a message that names a place: never a panic.
//! One valid mutant in ten that holds at most 5,000 particles also runs a step, which
//! succeeds or stops with a clear error.
use spmhd::plan::Plan;
use spmhd::scene;
use std::panic::{catch_unwind, AssertUnwindSafe};

const HOSTILE: &[&str] = &[
    "-1",
    "0",
    "1e308",
    "-1e-300",
    "nan",
    "inf",
    "-inf",
    "4097",
    "3",
    "1.5",
    "\"\"",
    "\"../../x\"",
    "\"M4\"",
    "\"none\"",
    "true",
    "[1, 2]",
    "{ a = 1 }",
    "\"\\u00e9\"",
    "18446744073709551616",
];

fn mutant(text: &str, next: &mut impl FnMut(usize) -> usize) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let i = next(lines.len());
    match next(6) {
        0 => {
            lines.remove(i);
        }
        1 => {
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        2 => {
            let j = next(lines.len());
            lines.swap(i, j);
        }
        3 => {
            if let Some(eq) = lines[i].find('=') {
                lines[i] = format!("{}= {}", &lines[i][..eq], HOSTILE[next(HOSTILE.len())]);
            }
        }
        4 => {
            let cut = next(text.len());
            return text.chars().take(cut).collect();
        }
        _ => {
            let l = &mut lines[i];
            let at = next(l.len() + 1);
            let c = ['"', '[', ']', '=', '#', '\\', '\u{0}', 'x', '.'][next(9)];
            l.insert(at.min(l.len()), c);
        }
    }
    lines.join("\n")
}

/// 11 built-in scenes x 910 = 10,010 mutants (SPMHD_FUZZ_SCALE=k runs k times as many)
const PER_SCENE: usize = 910;

#[test]
fn mutated_scenes_are_valid_or_refused_never_a_panic() {
    let scale: usize = std::env::var("SPMHD_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut s = 0x2545f4914f6cdd1du64;
    let mut next = |n: usize| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % n.max(1) as u64) as usize
    };
    let (mut valid, mut refused, mut stepped) = (0, 0, 0);
    for (name, text) in scene::BUILTIN {
        for _ in 0..PER_SCENE * scale {
            let m = mutant(text, &mut next);
            let r = catch_unwind(AssertUnwindSafe(|| {
                scene::parse(&m, "mutant.toml")
                    .map(|sc| Plan::new(&sc.physics, sc.numerics.kernel, sc.dim()).map(|_| ()))
            }));
            match r {
                Ok(Ok(Ok(()))) => {
                    valid += 1;
                    if valid % 10 == 0 {
                        stepped += one_step(&m) as usize;
                    }
                }
                Ok(Ok(Err(e))) => panic!("{name}: a valid scene without a plan ({}):\n{m}", e.0),
                Ok(Err(e)) => {
                    assert!(
                        e.0.starts_with("mutant.toml"),
                        "{name}: the message names no place: {}\n{m}",
                        e.0
                    );
                    refused += 1;
                }
                Err(_) => panic!("{name}: the scene parser panicked on:\n{m}"),
            }
        }
    }
    eprintln!(
        "{} mutants: {valid} valid, {refused} refused; {stepped} valid ones ran a step",
        valid + refused
    );
    assert!(refused > 0 && valid > 0);
}

/// One step of a valid scene if it is small: true if it ran (a step, or a clear error).
fn one_step(text: &str) -> bool {
    let sc = scene::parse(text, "mutant.toml").unwrap();
    let small = scene::estimate::estimate(&sc).is_ok_and(|e| e.particles <= 5000);
    if !small {
        return false;
    }
    let r = catch_unwind(AssertUnwindSafe(|| {
        let setup = match scene::build_setup(&sc) {
            Ok(s) => s,
            Err(e) => {
                assert!(!e.0.trim().is_empty(), "a set-up error without a message");
                return;
            }
        };
        let mut to = spmhd::study::TraceOptions::to(f64::INFINITY);
        to.max_steps = Some(1);
        let tr = match sc.dim() {
            1 => spmhd::study::trace::<1>("mutant", setup, &to),
            2 => spmhd::study::trace::<2>("mutant", setup, &to),
            _ => spmhd::study::trace::<3>("mutant", setup, &to),
        };
        if let Some(f) = &tr.failure {
            assert!(!f.trim().is_empty(), "a failure without a message");
        }
    }));
    assert!(r.is_ok(), "a valid scene panicked in its first step:\n{text}");
    true
}
