//! Examples live beside this crate: see Cargo.toml. What they share is here.

/// The value after `--key` on the command line, parsed; `default` when absent or unparsable.
pub fn arg<T: std::str::FromStr>(args: &[String], key: &str, default: T) -> T {
    args.iter()
        .position(|a| a == key)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
