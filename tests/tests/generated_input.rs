//! The scene parser and validator on input nobody chose by hand: every built-in scene with
//! random mutations (a line deleted, repeated or swapped; a value replaced by one from a set
//! of hostile values; the text cut short; a stray character). Every mutant is either a valid
//! scene, whose plan is made, or refused with a message that names a place: never a panic.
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

#[test]
fn mutated_scenes_are_valid_or_refused_never_a_panic() {
    let mut s = 0x2545f4914f6cdd1du64;
    let mut next = |n: usize| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % n.max(1) as u64) as usize
    };
    let (mut valid, mut refused) = (0, 0);
    for (name, text) in scene::BUILTIN {
        for _ in 0..300 {
            let m = mutant(text, &mut next);
            let r = catch_unwind(AssertUnwindSafe(|| {
                scene::parse(&m, "mutant.toml")
                    .map(|sc| Plan::new(&sc.physics, sc.numerics.kernel, sc.dim()).map(|_| ()))
            }));
            match r {
                Ok(Ok(Ok(()))) => valid += 1,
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
    eprintln!("{} mutants: {valid} valid, {refused} refused", valid + refused);
    assert!(refused > 0 && valid > 0);
}
