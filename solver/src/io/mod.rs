//! Output and restart: HDF5 snapshots (pure Rust, no system library) and PNG pictures.
//!
//! - `snapshot`: `write_snapshot` / `read_snapshot`, in a layout that h5py reads directly and
//!   that follows the SWIFT/Gadget names (`PartType0/Coordinates`, `Header` attributes) where it
//!   can; a snapshot holds the whole particle state, so a restart continues bit for bit.
//! - `pictures`: SPH-interpolated maps (SPLASH-style), 1D profiles and diagnostics plots.
//! - restart: `restore` puts a simulation back at a snapshot's time, step and exact state
//!   (the `problem = "snapshot"` scenes: `scene::restart`).
pub mod pictures;
pub mod snapshot;

pub use snapshot::{read_snapshot, write_snapshot, Snapshot, Stepping};

use crate::diagnostics::Diagnostics;
use crate::integrate::Run;
use std::path::{Path, PathBuf};

/// A snapshot of `dim` dimensions, or an error naming the fix.
pub fn check_dimension(snap: &Snapshot, dim: usize, file: &str) -> Result<(), String> {
    if snap.dim != dim {
        return Err(format!(
            "snapshot {file} is {}D but `scene.dimension` is {dim}; set `dimension = {}`",
            snap.dim, snap.dim
        ));
    }
    Ok(())
}

/// Put a simulation back at a snapshot: time, step and, when the snapshot holds the whole
/// state (every snapshot this crate writes does), every particle field, including the rates
/// of the last evaluation, which the next kick uses. `Simulation::new` has evaluated the
/// rates at the corrected state; a straight run carries the ones evaluated at the predicted
/// state, so they are restored rather than recomputed. The neighbour list is rebuilt from
/// the state the writing run built its own from, so that it is the same list (its extra
/// candidates decide how the lane forms group the pairs, and so the bits of every sum), or,
/// if the snapshot names none, at the next evaluation.
pub fn restore(sim: &mut Run, snap: &Snapshot) {
    if snap.complete {
        sim.p = snap.particles.clone();
        match snap.list_origin() {
            Some(o) => sim.rebuild_list_from(o),
            None => sim.ws.forget_list(),
        }
    }
    // a run with individual steps goes on from where each particle's step stood; one
    // written between global steps (every step ends its block) starts a new block
    let n = sim.p.len();
    match &snap.stepping {
        Some((blocks, half)) if snap.complete => (sim.blocks, sim.half) = (blocks.clone(), half.clone()),
        _ => {
            (sim.blocks, sim.half) = (crate::blocks::Blocks::new(n), vec![Default::default(); n]);
            sim.keep_loop_inputs(None);
        }
    }
    sim.t = snap.t;
    sim.steps = snap.step;
}

/// Where a run's output clock stands at time t with outputs every `every`: the next output
/// time and how many outputs lie at or before t. The next output time is accumulated as the
/// run loop accumulates it (`next += every`), so a restarted run takes the same timesteps.
pub fn output_clock(t: f64, every: f64) -> (f64, usize) {
    let mut next = every;
    let mut done = 0;
    while t >= next * (1.0 - 1e-12) {
        next += every;
        done += 1;
    }
    (next, done)
}

/// The rows of a run's diagnostics.txt (see `diagnostics::HEADER`).
pub fn read_diagnostics(path: &Path) -> Result<Vec<Diagnostics>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|w| w.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{}, line {}: {e}", path.display(), i + 1))?;
        if v.len() < 10 {
            return Err(format!(
                "{}, line {}: {} columns; expected 10",
                path.display(),
                i + 1,
                v.len()
            ));
        }
        rows.push(Diagnostics {
            t: v[0],
            e_kin: v[1],
            e_th: v[2],
            e_mag: v[3],
            e_psi: v[4],
            e_tot: v[5],
            momentum: v[6],
            momentum_scale: 0.0,
            angular_momentum: v[7],
            div_b_mean: v[8],
            div_b_max: v[9],
            // files without the gravity's columns
            e_pot: v.get(10).copied().unwrap_or(0.0),
            rho_max: v.get(11).copied().unwrap_or(0.0),
        });
    }
    Ok(rows)
}

/// `spmhd render`: the pictures of a snapshot, into `out` (default: a folder beside the
/// snapshot named after it). The diagnostics plots come from the diagnostics.txt beside the
/// snapshot, up to its time, if there is one.
pub fn render_snapshot(path: &Path, out: Option<&Path>) -> Result<Vec<PathBuf>, String> {
    let snap = read_snapshot(path)?;
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "snapshot".into());
            path.with_file_name(format!("{stem}_pictures"))
        }
    };
    let diag_file = path.with_file_name("diagnostics.txt");
    let diags: Vec<Diagnostics> = read_diagnostics(&diag_file)
        .map(|d| d.into_iter().filter(|d| d.t <= snap.t * (1.0 + 1e-12)).collect())
        .unwrap_or_default();
    pictures::render_all(&out, &snap.particles, snap.dim, &snap.domain, snap.t, &diags)
}

/// The numbered snapshots of a run (`snap_00000.h5`, ...) in its output folder.
pub struct SnapshotSeries {
    pub dir: PathBuf,
    pub enabled: bool,
    /// index of the next snapshot
    pub index: usize,
    /// the last snapshot written completely
    pub last_good: Option<PathBuf>,
    /// the step count of the last snapshot written
    pub written_at: Option<u64>,
    scene_text: String,
}

impl SnapshotSeries {
    /// The series of a run writing into `dir` (if `enabled`), each snapshot carrying
    /// `scene_text`, the scene file it ran.
    pub fn new(enabled: bool, scene_text: &str, dir: &Path) -> Self {
        SnapshotSeries {
            dir: dir.to_path_buf(),
            enabled,
            index: 0,
            last_good: None,
            written_at: None,
            scene_text: scene_text.to_string(),
        }
    }

    pub fn path(&self, index: usize) -> PathBuf {
        self.dir.join(format!("snap_{index:05}.h5"))
    }

    /// Write the next snapshot of the series (if snapshots are on).
    pub fn write(&mut self, sim: &Run) -> Result<(), String> {
        if !self.enabled {
            return Ok(());
        }
        let path = self.path(self.index);
        self.write_state(sim, path, true)?;
        self.index += 1;
        Ok(())
    }

    /// After a failed step, with the state before it put back into `sim`: write that state
    /// as `last_good.h5`, a snapshot to restart from. Returns the path of the
    /// last good snapshot: that one, or the last of the series if it cannot be written.
    pub fn write_last_good(&mut self, sim: &Run) -> Option<PathBuf> {
        // the failed step may have rebuilt the list from its own state, or re-sorted the
        // particles, whose old order `sim.p` now has again: no list is kept, and a restart
        // builds one from this state
        let _ = self.write_outside_series(sim, "last_good.h5", false);
        self.last_good.clone()
    }

    /// A run stopped before its end (Ctrl-C, a step limit): write its state as `stopped.h5`,
    /// outside the numbered series so that a restart's outputs keep their numbers and times.
    pub fn write_stopped(&mut self, sim: &Run) -> Result<(), String> {
        self.write_outside_series(sim, "stopped.h5", true)
    }

    fn write_outside_series(&mut self, sim: &Run, name: &str, keep_list: bool) -> Result<(), String> {
        if !self.enabled {
            return Ok(());
        }
        self.write_state(sim, self.dir.join(name), keep_list)
    }

    /// Write `sim`'s state to `path` (with the neighbour list's origin if `keep_list`), and
    /// make it the last good snapshot.
    fn write_state(&mut self, sim: &Run, path: PathBuf, keep_list: bool) -> Result<(), String> {
        let list = sim.ws.list_origin().filter(|_| keep_list);
        let stepping = (sim.numerics.time_steps == crate::config::TimeSteps::Individual).then_some(Stepping {
            blocks: &sim.blocks,
            half: &sim.half,
        });
        write_snapshot(
            &path,
            &sim.p,
            sim.t,
            sim.steps,
            sim.dim(),
            &sim.domain,
            &self.scene_text,
            list,
            stepping,
        )?;
        self.last_good = Some(path);
        self.written_at = Some(sim.steps);
        Ok(())
    }
}
