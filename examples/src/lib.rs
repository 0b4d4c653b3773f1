//! Examples live beside this crate: see Cargo.toml. What they share is here.

/// The value after `--key` on the command line, parsed; `default` when the flag is absent.
/// A flag without a value, or with one that does not parse, stops the program with a
/// message naming it (a benchmark that ran with a default instead would mislead).
pub fn arg<T: std::str::FromStr>(args: &[String], key: &str, default: T) -> T {
    let Some(i) = args.iter().position(|a| a == key) else {
        return default;
    };
    match args.get(i + 1).map(|v| (v, v.parse())) {
        Some((_, Ok(v))) => v,
        Some((v, Err(_))) => fail(&format!("{key} takes a {}, not `{v}`", value_kind::<T>())),
        None => fail(&format!("{key} needs a value")),
    }
}

/// What a flag's value must be, for a message.
fn value_kind<T>() -> &'static str {
    let t = std::any::type_name::<T>();
    if t.starts_with('u') || t.starts_with('i') {
        "whole number"
    } else if t.starts_with('f') {
        "number"
    } else {
        "value"
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg} (--help lists the flags)");
    std::process::exit(2)
}

/// Check the command line against the flags a program knows, `(flag, takes a value)`: print
/// `usage` and exit on `--help` or `-h`, and stop with a message on a flag it does not know
/// (a mistyped flag would otherwise be ignored and the run measure something else).
pub fn check_flags(args: &[String], usage: &str, known: &[(&str, bool)]) {
    let mut i = 1;
    while i < args.len() {
        let a = args[i].as_str();
        if a == "--help" || a == "-h" {
            println!("{usage}");
            let list: Vec<String> = known
                .iter()
                .map(|(f, v)| if *v { format!("{f} VALUE") } else { f.to_string() })
                .collect();
            println!("flags: {}", list.join(", "));
            std::process::exit(0);
        }
        match known.iter().find(|(f, _)| *f == a) {
            Some((_, takes_value)) => i += 1 + *takes_value as usize,
            None => {
                let names: Vec<&str> = known.iter().map(|(f, _)| *f).collect();
                fail(&format!(
                    "unknown argument `{a}`; this program takes {}",
                    names.join(", ")
                ))
            }
        }
    }
}

/// `--isa baseline|avx2|avx512`: the widest instruction set the solver may pick for its lane-form
/// loops and list builds (the same bits in each). Returns the one it will use; exits with the
/// reason on a name it does not know or a set this CPU lacks.
pub fn limit_isa(args: &[String]) -> spmhd::rt::LaneIsa {
    use spmhd::rt::LaneIsa;
    if let Some(i) = args.iter().position(|a| a == "--isa") {
        let set = args
            .get(i + 1)
            .ok_or_else(|| "--isa needs a value: baseline, avx2 or avx512".to_string())
            .and_then(|v| LaneIsa::parse(v))
            .and_then(LaneIsa::limit_to);
        if let Err(e) = set {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
    LaneIsa::best()
}
