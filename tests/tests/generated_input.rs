//! The scene parser and validator on input nobody chose by hand: every built-in scene with
//! random mutations, generated and shrunk by proptest (a line deleted, repeated or swapped; a value replaced by one from a set
//! of hostile values; the text cut short; a stray character). Every mutant is either a valid
//! scene, whose plan is made, or refused with a message that names a place: never a panic.
//! One valid mutant in ten that holds at most 5,000 particles also runs a step, which
//! succeeds or stops with a clear error.
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use spmhd::plan::Plan;
use spmhd::scene;
use std::cell::Cell;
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

/// One mutation of a scene's text. The indices pick a line, a position or a value whatever
/// the text's length, so that proptest can shrink a failing case to a smaller edit.
#[derive(Clone, Debug)]
enum Mutation {
    Delete(Index),
    Repeat(Index),
    Swap(Index, Index),
    Hostile(Index, Index),
    Cut(Index),
    Stray(Index, Index, Index),
}

const STRAY: &[char] = &['"', '[', ']', '=', '#', '\\', '\u{0}', 'x', '.'];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<Index>().prop_map(Mutation::Delete),
        any::<Index>().prop_map(Mutation::Repeat),
        (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
        (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::Hostile(a, b)),
        any::<Index>().prop_map(Mutation::Cut),
        (any::<Index>(), any::<Index>(), any::<Index>()).prop_map(|(a, b, c)| Mutation::Stray(a, b, c)),
    ]
}

fn mutant(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let n = lines.len();
    match m {
        Mutation::Delete(i) => {
            lines.remove(i.index(n));
        }
        Mutation::Repeat(i) => {
            let l = lines[i.index(n)].clone();
            lines.insert(i.index(n), l);
        }
        Mutation::Swap(i, j) => lines.swap(i.index(n), j.index(n)),
        Mutation::Hostile(i, v) => {
            let l = &mut lines[i.index(n)];
            if let Some(eq) = l.find('=') {
                *l = format!("{}= {}", &l[..eq], HOSTILE[v.index(HOSTILE.len())]);
            }
        }
        Mutation::Cut(at) => return text.chars().take(at.index(text.len())).collect(),
        Mutation::Stray(i, at, c) => {
            let l = &mut lines[i.index(n)];
            let at = at.index(l.len() + 1).min(l.len());
            if l.is_char_boundary(at) {
                l.insert(at, STRAY[c.index(STRAY.len())]);
            }
        }
    }
    lines.join("\n")
}

/// 14 built-in scenes x 910 = 12,740 mutants (SPMHD_FUZZ_SCALE=k runs k times as many)
const PER_SCENE: u32 = 910;

#[test]
fn mutated_scenes_are_valid_or_refused_never_a_panic() {
    let scale: u32 = std::env::var("SPMHD_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let (valid, refused, stepped) = (Cell::new(0), Cell::new(0), Cell::new(0));
    for (name, text) in scene::BUILTIN {
        let config = Config {
            cases: PER_SCENE * scale,
            failure_persistence: None,
            ..Config::default()
        };
        let mut runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
        // a panic inside is proptest's failure too: it shrinks it to the smallest mutation
        let outcome = runner.run(&mutation(), |m| {
            let m = mutant(text, &m);
            let parsed = scene::parse(&m, "mutant.toml")
                .map(|sc| Plan::new(&sc.physics, sc.numerics.kernel, sc.dim()).map(|_| ()));
            match parsed {
                Ok(Ok(())) => {
                    valid.set(valid.get() + 1);
                    if valid.get() % 10 == 0 {
                        stepped.set(stepped.get() + one_step(&m) as usize);
                    }
                }
                Ok(Err(e)) => prop_assert!(false, "a valid scene without a plan ({}):\n{m}", e.0),
                Err(e) => {
                    prop_assert!(
                        e.0.starts_with("mutant.toml"),
                        "the message names no place: {}\n{m}",
                        e.0
                    );
                    refused.set(refused.get() + 1);
                }
            }
            Ok(())
        });
        if let Err(e) = outcome {
            panic!("{name}: {e}");
        }
    }
    let (valid, refused) = (valid.get(), refused.get());
    eprintln!(
        "{} mutants (proptest): {valid} valid, {refused} refused; {} valid ones ran a step",
        valid + refused,
        stepped.get()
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
