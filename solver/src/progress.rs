//! Progress of a long run: a live bar (indicatif) on a terminal, plain lines every few
//! seconds when the output is a file or a pipe (CI logs, `nohup`), nothing when quiet.
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// Seconds between plain progress lines.
const LINE_EVERY: f64 = 5.0;
/// Resolution of the bar: the simulated time is shown in 1/BAR_TICKS of the end time.
const BAR_TICKS: u64 = 10_000;

pub struct Progress {
    mode: Mode,
    t_end: f64,
    start: Instant,
    last_line: Instant,
}

enum Mode {
    Quiet,
    Lines,
    Bar(ProgressBar),
}

impl Progress {
    pub fn new(t_end: f64, quiet: bool) -> Self {
        let mode = if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(BAR_TICKS), ProgressDrawTarget::stderr_with_hz(4));
            bar.set_style(
                ProgressStyle::with_template("{bar:30.cyan/blue} {percent:>3}%  {msg}  [{elapsed_precise}, ETA {eta}]")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            Mode::Bar(bar)
        } else {
            Mode::Lines
        };
        Progress {
            mode,
            t_end,
            start: Instant::now(),
            last_line: Instant::now(),
        }
    }

    /// After each step: simulated time, step count, the step's dt.
    pub fn update(&mut self, t: f64, steps: u64, steps_done_here: u64, dt: f64) {
        let elapsed = self.start.elapsed().as_secs_f64();
        let rate = steps_done_here as f64 / elapsed.max(1e-9);
        let frac = (t / self.t_end).clamp(0.0, 1.0);
        match &self.mode {
            Mode::Quiet => {}
            Mode::Bar(bar) => {
                bar.set_position((frac * BAR_TICKS as f64) as u64);
                bar.set_message(format!(
                    "t = {t:.4} / {}  step {steps}  dt = {dt:.2e}  {rate:.1} steps/s",
                    self.t_end
                ));
            }
            Mode::Lines => {
                if self.last_line.elapsed().as_secs_f64() >= LINE_EVERY {
                    eprintln!(
                        "t = {t:.4} / {}  step {steps}  dt = {dt:.3e}  {rate:.1} steps/s  ETA {}",
                        self.t_end,
                        eta_text(elapsed, frac)
                    );
                    self.last_line = Instant::now();
                }
            }
        }
    }

    /// Print a line without tearing the bar.
    pub fn println(&self, s: &str) {
        match &self.mode {
            Mode::Bar(bar) => bar.println(s),
            _ => eprintln!("{s}"),
        }
    }

    pub fn finish(&self) {
        if let Mode::Bar(bar) = &self.mode {
            bar.finish_and_clear();
        }
    }
}

/// Remaining wall time from the elapsed time and the fraction of simulated time done.
fn eta_text(elapsed: f64, frac: f64) -> String {
    if frac <= 0.0 {
        return "unknown".into();
    }
    let s = elapsed * (1.0 - frac) / frac;
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::eta_text;
    #[test]
    fn eta_scales_with_the_fraction_left() {
        assert_eq!(eta_text(10.0, 0.5), "10 s");
        assert_eq!(eta_text(10.0, 0.0), "unknown");
        assert_eq!(eta_text(600.0, 0.5), "10.0 min");
    }
}
