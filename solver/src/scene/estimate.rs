//! What a scene will hold before it is built: its particle count and resident memory, so
//! that `validate` answers at once and `run` refuses a scene the machine cannot hold.
use super::{build_setup, Scene, SceneError};

/// Resident bytes a run holds per particle, an upper figure. `bench_steps` measures the
/// arrays at 0.75 kB (2D) and 0.91 kB (3D) a particle and the process's resident peak at 1.9
/// and 2.3 kB; the accuracy-cost report's peak column gives 46-62 MB at 32,768 particles in
/// 2D (1.4-1.9 kB). 1D is not measured: its arrays are those of 2D with fewer neighbours.
pub fn bytes_per_particle(dim: usize) -> f64 {
    match dim {
        1 => 1.0e3,
        2 => 2.0e3,
        _ => 3.0e3,
    }
}

/// Largest resolution built to count particles exactly; above it the count is scaled.
const EXACT_UP_TO: usize = 48;

#[derive(Clone, Copy, Debug)]
pub struct Estimate {
    pub particles: usize,
    /// whether `particles` is the set-up's exact count (else scaled from small lattices)
    pub exact: bool,
    pub bytes: f64,
}

/// The particle count and memory of `scene`, without building a large set-up: the count at
/// two small resolutions gives the power of the resolution it grows with (2 for the 3D slab,
/// whose layers are fixed, 3 for a cube), and the scene's count follows it within the
/// lattices' rounding (a few per cent).
pub fn estimate(scene: &Scene) -> Result<Estimate, SceneError> {
    let res = scene.file.setup.resolution.unwrap_or(0);
    let count = |r: usize| -> Result<usize, SceneError> {
        let mut s = scene.clone();
        s.file.setup.resolution = Some(r);
        Ok(build_setup(&s)?.particles.len())
    };
    let (particles, exact) = if scene.file.setup.problem == "snapshot" || res <= EXACT_UP_TO {
        (build_setup(scene)?.particles.len(), true)
    } else {
        let (n1, n2) = (count(EXACT_UP_TO / 2)? as f64, count(EXACT_UP_TO)? as f64);
        let power = (n2 / n1).log2();
        (
            (n2 * (res as f64 / EXACT_UP_TO as f64).powf(power)).round() as usize,
            false,
        )
    };
    Ok(Estimate {
        particles,
        exact,
        bytes: particles as f64 * bytes_per_particle(scene.dim()),
    })
}

/// Memory this machine has free for a run (Linux `MemAvailable`), if known.
pub fn available_bytes() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    line.split_whitespace()
        .nth(1)?
        .parse::<f64>()
        .ok()
        .map(|kb| kb * 1024.0)
}

/// An error if the scene's estimated memory exceeds `available` bytes.
pub fn check_fits(scene: &Scene, est: &Estimate, available: Option<f64>) -> Result<(), SceneError> {
    match available {
        Some(avail) if est.bytes > avail => Err(SceneError(format!(
            "scene `{}`: about {} particles need about {:.1} GB ({:.1} kB a particle), and this machine has {:.1} GB available; lower `setup.resolution`",
            scene.file.scene.name,
            est.particles,
            est.bytes / 1e9,
            bytes_per_particle(scene.dim()) / 1e3,
            avail / 1e9
        ))),
        _ => Ok(()),
    }
}
