//! Particle lattices (SPEC.md 8): cubic, hexagonal close-packed in 2D, close-packed in 3D.
//! Each returns positions and the box it tiles periodically.

/// Uniform line of n particles in [lo, hi).
pub fn line(lo: f64, hi: f64, n: usize) -> Vec<[f64; 3]> {
    let dx = (hi - lo) / n as f64;
    (0..n).map(|i| [lo + (i as f64 + 0.5) * dx, 0.0, 0.0]).collect()
}

/// Hexagonal close-packed lattice in 2D with nx particles per row across [x0, x1), rows
/// spaced dx sqrt(3)/2 (stretched so that an even number of rows tiles [y0, y1) periodically),
/// alternate rows shifted by dx/2. Returns (positions, rows).
pub fn hexagonal(x0: f64, x1: f64, y0: f64, y1: f64, nx: usize) -> (Vec<[f64; 3]>, usize) {
    let dx = (x1 - x0) / nx as f64;
    let dy_ideal = dx * 3f64.sqrt() / 2.0;
    // the nearest even number of rows (periodic stacking), as ndspmhd and Phantom choose
    let ny = (2.0 * ((y1 - y0) / (2.0 * dy_ideal)).round()).max(2.0) as usize;
    let dy = (y1 - y0) / ny as f64;
    let mut x = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        let off = if j % 2 == 0 { 0.25 * dx } else { 0.75 * dx };
        for i in 0..nx {
            x.push([x0 + off + i as f64 * dx, y0 + (j as f64 + 0.5) * dy, 0.0]);
        }
    }
    (x, ny)
}

/// Close-packed lattice in 3D (hexagonal layers stacked ABC): nx per row in x across
/// [lo, hi) in x, rows and layers rounded to tile y and z periodically (multiples of 2 and 3).
/// Each layer sits over the holes of the one below, shifted by -t, 0, +t with t the hole
/// vector (dx/2, dy/3): the lattice is then point-symmetric about the box's centre (a layer
/// at -z carries the shift opposite to the one at +z), so a point-symmetric state on it
/// stays point-symmetric to round-off.
pub fn close_packed(lo: [f64; 3], hi: [f64; 3], nx: usize) -> Vec<[f64; 3]> {
    let dx = (hi[0] - lo[0]) / nx as f64;
    let dy_ideal = dx * 3f64.sqrt() / 2.0;
    let dz_ideal = dx * (2.0f64 / 3.0).sqrt();
    let ny = (2.0 * ((hi[1] - lo[1]) / (2.0 * dy_ideal)).round()).max(2.0) as usize;
    let mut nz = ((hi[2] - lo[2]) / dz_ideal).round() as usize;
    nz = nz.max(3);
    nz += (3 - nz % 3) % 3;
    let dy = (hi[1] - lo[1]) / ny as f64;
    let dz = (hi[2] - lo[2]) / nz as f64;
    let mut x = Vec::with_capacity(nx * ny * nz);
    for l in 0..nz {
        // -t is the hole (0, 2 dy/3) modulo the layer's own lattice
        let (sx, sy) = match l % 3 {
            0 => (0.0, 2.0 * dy / 3.0),
            1 => (0.0, 0.0),
            _ => (0.5 * dx, dy / 3.0),
        };
        for j in 0..ny {
            let off = if j % 2 == 0 { 0.25 * dx } else { 0.75 * dx };
            for i in 0..nx {
                let px = lo[0] + (off + sx + i as f64 * dx).rem_euclid(hi[0] - lo[0]);
                let py = lo[1] + ((j as f64 + 0.5) * dy + sy).rem_euclid(hi[1] - lo[1]);
                x.push([px, py, lo[2] + (l as f64 + 0.5) * dz]);
            }
        }
    }
    x
}

/// Rows of the close-packed lattice for a box and nx (as `close_packed` chooses them).
pub fn close_packed_counts(lo: [f64; 3], hi: [f64; 3], nx: usize) -> (usize, usize) {
    let dx = (hi[0] - lo[0]) / nx as f64;
    let ny = (2.0 * ((hi[1] - lo[1]) / (dx * 3f64.sqrt())).round()).max(2.0) as usize;
    let mut nz = ((hi[2] - lo[2]) / (dx * (2.0f64 / 3.0).sqrt())).round() as usize;
    nz = nz.max(3);
    nz += (3 - nz % 3) % 3;
    (ny, nz)
}

/// Cubic lattice with n per side (d = 1, 2, 3) in [lo, hi).
pub fn cubic(lo: [f64; 3], hi: [f64; 3], n: [usize; 3], dim: usize) -> Vec<[f64; 3]> {
    let mut x = Vec::new();
    let nn = [n[0], if dim > 1 { n[1] } else { 1 }, if dim > 2 { n[2] } else { 1 }];
    for k in 0..nn[2] {
        for j in 0..nn[1] {
            for i in 0..nn[0] {
                let idx = [i, j, k];
                let mut p = [0.0; 3];
                for d in 0..dim {
                    p[d] = lo[d] + (idx[d] as f64 + 0.5) * (hi[d] - lo[d]) / nn[d] as f64;
                }
                x.push(p);
            }
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 3D lattice is close-packed (no two particles nearer than a row's spacing; twelve
    /// at about that distance, the rows and layers stretched a little to tile the box) and
    /// point-symmetric about the box's centre, in the 3D Orszag-Tang slab's box.
    #[test]
    fn close_packed_is_close_packed_and_point_symmetric() {
        let nx = 16;
        let zmax = 4.0 * 6f64.sqrt() / nx as f64;
        let (lo, hi) = ([-0.5, -0.5, -zmax], [0.5, 0.5, zmax]);
        let x = close_packed(lo, hi, nx);
        let dx = 1.0 / nx as f64;
        let sep = |a: &[f64; 3], b: &[f64; 3]| -> f64 {
            (0..3)
                .map(|k| {
                    let w = hi[k] - lo[k];
                    let d = (a[k] - b[k]).rem_euclid(w);
                    d.min(w - d).powi(2)
                })
                .sum::<f64>()
                .sqrt()
        };
        for a in &x {
            let near: Vec<f64> = x
                .iter()
                .map(|b| sep(a, b))
                .filter(|&r| r > 0.0 && r < 1.1 * dx)
                .collect();
            let nearest = near.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                nearest > dx * (1.0 - 1e-12),
                "{a:?}: a neighbour at {} dx",
                nearest / dx
            );
            assert_eq!(near.len(), 12, "{a:?}: {} neighbours within 1.1 dx", near.len());
            let mirror: [f64; 3] = std::array::from_fn(|k| lo[k] + hi[k] - a[k]);
            let d = x.iter().map(|b| sep(&mirror, b)).fold(f64::INFINITY, f64::min);
            assert!(d < 1e-12, "{a:?}: its mirror image is {d} from the nearest particle");
        }
    }
}
