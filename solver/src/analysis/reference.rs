//! A tabulated 1D reference solution (columns `x,rho,P,vx,vy,By`, as in
//! `shared/reference/briowu/`), interpolated linearly at particle positions.
use crate::particles::Particles;

#[derive(Clone, Debug)]
pub struct Reference1D {
    pub x: Vec<f64>,
    /// rho, P, vx, vy, By
    pub f: Vec<[f64; 5]>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct L1 {
    pub rho: f64,
    pub p: f64,
    pub vx: f64,
    pub vy: f64,
    pub by: f64,
    pub n: usize,
}

impl Reference1D {
    pub fn read(path: &std::path::Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let mut r = Reference1D {
            x: Vec::new(),
            f: Vec::new(),
        };
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') || line.starts_with('x') {
                continue;
            }
            let v: Result<Vec<f64>, _> = line.split(',').map(|s| s.trim().parse::<f64>()).collect();
            let v = v.map_err(|e| format!("{}:{}: {e}", path.display(), i + 1))?;
            if v.len() < 6 {
                return Err(format!(
                    "{}:{}: expected 6 columns x,rho,P,vx,vy,By",
                    path.display(),
                    i + 1
                ));
            }
            r.x.push(v[0]);
            r.f.push([v[1], v[2], v[3], v[4], v[5]]);
        }
        if r.x.len() < 2 {
            return Err(format!("{}: no data", path.display()));
        }
        Ok(r)
    }

    pub fn at(&self, x: f64) -> [f64; 5] {
        let i = self.x.partition_point(|&v| v < x).clamp(1, self.x.len() - 1);
        let (x0, x1) = (self.x[i - 1], self.x[i]);
        let w = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
        let mut out = [0.0; 5];
        for k in 0..5 {
            out[k] = self.f[i - 1][k] * (1.0 - w) + self.f[i][k] * w;
        }
        out
    }

    /// L1 = mean over particles in [lo, hi] of |f - f_ref| (SPEC.md 7; the reference README).
    pub fn l1(&self, p: &Particles, lo: f64, hi: f64) -> L1 {
        let mut e = L1::default();
        for a in 0..p.len() {
            let x = p.x[a][0];
            if x < lo || x > hi {
                continue;
            }
            let r = self.at(x);
            let by = p.rho[a] * p.bevol[a][1];
            e.rho += (p.rho[a] - r[0]).abs();
            e.p += (p.p[a] - r[1]).abs();
            e.vx += (p.v[a][0] - r[2]).abs();
            e.vy += (p.v[a][1] - r[3]).abs();
            e.by += (by - r[4]).abs();
            e.n += 1;
        }
        let n = e.n.max(1) as f64;
        e.rho /= n;
        e.p /= n;
        e.vx /= n;
        e.vy /= n;
        e.by /= n;
        e
    }
}
