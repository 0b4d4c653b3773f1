//! Restart from a snapshot: a scene with `[setup] problem = "snapshot"` starts from the
//! particles, box and boundaries of the file it names, with its own physics and numerics,
//! and continues at the snapshot's time and step with its exact state.
use super::Scene;
use crate::integrate::Run;
use crate::io::{check_dimension, read_snapshot, restore};
use crate::setups::Setup;
use std::path::Path;

impl Scene {
    /// The snapshot file a `problem = "snapshot"` scene starts from (None for other scenes).
    pub fn restart_file(&self) -> Option<&str> {
        if self.file.setup.problem == "snapshot" {
            self.file.setup.file.as_deref()
        } else {
            None
        }
    }
}

/// Initial conditions read from the snapshot that a `problem = "snapshot"` scene names. The
/// physics and numerics are the scene's; particles, box and boundaries are the snapshot's.
/// The time and step are put back by `resume` once the simulation exists.
pub fn setup_from_snapshot(scene: &Scene) -> Result<Setup, String> {
    let file = scene.restart_file().ok_or_else(|| {
        "`setup.file` is missing; `problem = \"snapshot\"` starts from the snapshot named there".to_string()
    })?;
    let snap = read_snapshot(Path::new(file)).map_err(|e| format!("`setup.file`: {e}"))?;
    check_dimension(&snap, scene.dim(), file)?;
    Ok(Setup {
        name: scene.file.scene.name.clone(),
        dim: snap.dim,
        particles: snap.particles,
        domain: snap.domain,
        physics: scene.physics.clone(),
        numerics: scene.numerics.clone(),
        t_end: scene.file.scene.end_time,
        relax: None,
    })
}

/// For a `problem = "snapshot"` scene: check that its snapshot can be read and has the
/// scene's dimension (the command line's exit status 2 for bad input). Other scenes: Ok.
pub fn check_restart(scene: &Scene) -> Result<(), String> {
    match scene.restart_file() {
        None => Ok(()),
        Some(file) => {
            let snap = read_snapshot(Path::new(file)).map_err(|e| format!("`setup.file`: {e}"))?;
            check_dimension(&snap, scene.dim(), file)
        }
    }
}

/// For a `problem = "snapshot"` scene: read its snapshot again and `restore` it into `sim`
/// (returns whether it did). Other scenes: nothing.
pub fn resume(scene: &Scene, sim: &mut Run) -> Result<bool, String> {
    let Some(file) = scene.restart_file() else {
        return Ok(false);
    };
    let snap = read_snapshot(Path::new(file))?;
    check_dimension(&snap, sim.dim(), file)?;
    restore(sim, &snap);
    Ok(true)
}
