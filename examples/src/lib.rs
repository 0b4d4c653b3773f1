//! Examples live beside this crate: see Cargo.toml. What they share is here.

/// The value after `--key` on the command line, parsed; `default` when absent or unparsable.
pub fn arg<T: std::str::FromStr>(args: &[String], key: &str, default: T) -> T {
    args.iter()
        .position(|a| a == key)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// `--isa baseline|avx2`: the widest instruction set the solver may pick for its lane-form
/// loops and list builds (the same bits in each). Returns the one it will use; exits with the
/// reason on a name it does not know or a set this CPU lacks.
pub fn limit_isa(args: &[String]) -> spmhd::rt::LaneIsa {
    use spmhd::rt::LaneIsa;
    if let Some(i) = args.iter().position(|a| a == "--isa") {
        let set = args
            .get(i + 1)
            .ok_or_else(|| "--isa needs a value: baseline or avx2".to_string())
            .and_then(|v| LaneIsa::parse(v))
            .and_then(LaneIsa::limit_to);
        if let Err(e) = set {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
    LaneIsa::best()
}
