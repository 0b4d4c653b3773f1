//! Helpers shared by the end-to-end tests.
use spmhd::integrate::Simulation;
use spmhd::rt::Kernel;
use spmhd::setups::Setup;

/// A simulation from a setup (with the setup's relaxation step, if any).
pub fn sim<K: Kernel, const D: usize>(s: &Setup) -> Simulation<D> {
    s.clone().start::<K, D>().expect("setup evaluates")
}

/// Advance to t_end with the global timestep (the last step shortened to land on t_end).
pub fn advance<const D: usize>(s: &mut Simulation<D>, t_end: f64) {
    while s.t < t_end * (1.0 - 1e-12) {
        let dt = s.timestep().min(t_end - s.t);
        s.step(dt).expect("step");
    }
}
