//! Memory figures: the process's resident peak (Linux VmHWM) and the bytes the solver's
//! arrays hold, for the cost tables of the studies and benchmarks.

/// Reset the peak-memory counter of this process (Linux: clear_refs 5), so that the next
/// reading of VmHWM is the peak of what runs in between. On other systems it does nothing.
pub fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The resident peak of this process in MB (NaN where /proc is not there).
pub fn peak_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}
