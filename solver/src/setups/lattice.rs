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
        let (sx, sy) = match l % 3 {
            0 => (0.0, 0.0),
            1 => (0.5 * dx, dy / 3.0 * 2.0),
            _ => (0.0, dy / 3.0 * 4.0),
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
