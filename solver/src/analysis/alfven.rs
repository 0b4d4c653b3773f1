//! The circularly polarised Alfven wave's error against its exact solution (SPEC.md 6.6):
//! the mean |B_perp - B_perp,exact| over particles, B_perp the field component across the
//! wave vector in the plane of the 2D box (angle pi/6), or B_y in 3D (wave along x).
use crate::particles::Particles;
use crate::setups::problems::{alfven_exact, alfven_exact_3d};

pub fn alfven_l1(p: &Particles, dim: usize, t: f64) -> f64 {
    let n = p.len();
    let ang = std::f64::consts::PI / 6.0;
    let mut e = 0.0;
    for a in 0..n {
        let rho = p.rho[a];
        let b = [rho * p.bevol[a][0], rho * p.bevol[a][1]];
        e += if dim == 3 {
            (b[1] - alfven_exact_3d(&p.x[a], t).1[1]).abs()
        } else {
            let (_, x) = alfven_exact(&p.x[a], t);
            let perp = |v: [f64; 2]| -v[0] * ang.sin() + v[1] * ang.cos();
            (perp(b) - perp([x[0], x[1]])).abs()
        };
    }
    e / n.max(1) as f64
}
