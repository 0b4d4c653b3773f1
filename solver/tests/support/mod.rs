//! What the twin tests share: random, disordered particle sets, the scales S_c against which
//! a generated output and its twin are compared (see `twins.rs` for the tolerance), and the
//! record of a comparison.
// particle and component indices address several parallel arrays at once
#![allow(clippy::needless_range_loop, dead_code)]

use spmhd::kernels::KernelKind;
use spmhd::ops::force::{DivB, ResistivitySpeed};
use spmhd::ops::{density, force};
use spmhd::rt::{Boundary, Kernel, NeighbourList};

pub const TOL: f64 = 1e-12;

/// The built-in kernel `K` is.
pub fn kind<K: Kernel>() -> KernelKind {
    K::KIND.expect("a built-in kernel")
}

// ---------------------------------------------------------------------------------------------
// random particle sets

/// xorshift64* (Vigna 2016): tiny, deterministic, good enough for test data.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        // never zero; mix the seed a little
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// uniform in [0, 1)
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    pub fn vec3(&mut self, lo: f64, hi: f64) -> [f64; 3] {
        [self.range(lo, hi), self.range(lo, hi), self.range(lo, hi)]
    }
}

#[derive(Clone)]
pub struct Set {
    pub dim: usize,
    pub periodic: bool,
    pub bnd: Boundary,
    pub x: Vec<[f64; 3]>,
    pub h: Vec<f64>,
    pub m: Vec<f64>,
    pub v: Vec<[f64; 3]>,
    /// accelerations (the Cullen-Dehnen switch's D(div v)/Dt reads them)
    pub acc: Vec<[f64; 3]>,
    pub b: Vec<[f64; 3]>,
    pub rho: Vec<f64>,
    pub omega: Vec<f64>,
    pub p: Vec<f64>,
    pub vwave: Vec<f64>,
    pub u: Vec<f64>,
    pub psi: Vec<f64>,
    pub alpha: Vec<f64>,
    pub alpha_b: Vec<f64>,
    pub f_borve: Vec<f64>,
    pub nl: NeighbourList,
    pub par: force::Params,
}

impl Set {
    pub fn density_inputs(&self) -> density::Inputs<'_> {
        density::Inputs {
            x: &self.x,
            h: &self.h,
            m: &self.m,
            v: &self.v,
            acc: &self.acc,
            B: &self.b,
        }
    }
    pub fn force_inputs(&self) -> force::Inputs<'_> {
        force::Inputs {
            x: &self.x,
            h: &self.h,
            m: &self.m,
            v: &self.v,
            B: &self.b,
            rho: &self.rho,
            omega: &self.omega,
            P: &self.p,
            vwave: &self.vwave,
            u: &self.u,
            psi: &self.psi,
            alpha: &self.alpha,
            alpha_b: &self.alpha_b,
            f_borve: &self.f_borve,
        }
    }
    pub fn n(&self) -> usize {
        self.x.len()
    }
    pub fn sep(&self, a: usize, b: usize) -> ([f64; 3], f64) {
        let mut dx = [0.0; 3];
        let mut r2 = 0.0;
        for k in 0..self.dim {
            dx[k] = self.bnd.wrap(k, self.x[a][k] - self.x[b][k]);
            r2 += dx[k] * dx[k];
        }
        (dx, r2)
    }
}

/// A random, disordered particle set of `n` particles in the unit box in D dimensions, with h
/// varying by a factor 1.5 between particles, random fields, and an O(N^2) neighbour search
/// with the pair rule r < R max(h_a, h_b).
pub fn make_set<K: Kernel, const D: usize>(n: usize, periodic: bool, seed: u64) -> Set {
    let mut rng = Rng::new(seed ^ ((D as u64) << 40) ^ ((periodic as u64) << 48));
    let len = 1.0;
    let spacing = len / (n as f64).powf(1.0 / D as f64);
    let h0 = K::DEFAULT_HFACT * spacing;
    let vol = len.powi(D as i32);

    let mut s = Set {
        dim: D,
        periodic,
        bnd: if periodic {
            let mut l = [None; 3];
            for lk in l.iter_mut().take(D) {
                *lk = Some(len);
            }
            Boundary::new(l)
        } else {
            Boundary::open()
        },
        x: Vec::with_capacity(n),
        h: Vec::with_capacity(n),
        m: Vec::with_capacity(n),
        v: Vec::with_capacity(n),
        acc: Vec::with_capacity(n),
        b: Vec::with_capacity(n),
        rho: Vec::with_capacity(n),
        omega: Vec::with_capacity(n),
        p: Vec::with_capacity(n),
        vwave: Vec::with_capacity(n),
        u: Vec::with_capacity(n),
        psi: Vec::with_capacity(n),
        alpha: Vec::with_capacity(n),
        alpha_b: Vec::with_capacity(n),
        f_borve: Vec::with_capacity(n),
        nl: NeighbourList::default(),
        par: force::Params {
            beta_av: 2.0,
            alpha_u: 0.8,
        },
    };
    // stratified random positions: one particle uniformly at random in each cell of a
    // side^D grid (disordered, close pairs occur, but no particle is left without neighbours
    // inside its own support, where Omega = 0 would make the velocity derivatives 0/0)
    let side = (n as f64).powf(1.0 / D as f64).round() as usize;
    assert_eq!(side.pow(D as u32), n, "n must be a perfect D-th power");
    for i in 0..n {
        let mut x = [0.0; 3];
        let mut cell = i;
        for xk in x.iter_mut().take(D) {
            *xk = ((cell % side) as f64 + rng.uniform()) * spacing;
            cell /= side;
        }
        s.x.push(x);
        s.h.push(h0 * rng.range(1.0, 1.5));
        s.m.push(vol / n as f64 * rng.range(0.8, 1.2));
        s.v.push(rng.vec3(-1.0, 1.0));
        s.b.push(rng.vec3(-1.0, 1.0));
        s.rho.push(rng.range(0.7, 1.3));
        let mut om = rng.range(0.85, 1.15);
        if om == 1.0 {
            om = 1.01;
        }
        s.omega.push(om);
        s.p.push(rng.range(0.3, 1.5));
        s.vwave.push(rng.range(0.5, 2.0));
        s.u.push(rng.range(0.5, 2.0));
        s.psi.push(rng.range(-1.0, 1.0));
        s.alpha.push(rng.range(0.0, 1.0));
        s.alpha_b.push(rng.range(0.0, 1.0));
        s.f_borve.push(rng.range(0.0, 1.0));
        s.acc.push(rng.vec3(-1.0, 1.0));
    }
    let hmax = s.h.iter().cloned().fold(0.0, f64::max);
    if periodic {
        assert!(K::RADIUS * hmax < 0.5 * len, "box too small for the minimum image");
    }

    // O(N^2) neighbour search, pair rule r < R max(h_a, h_b)
    let mut lists = vec![Vec::new(); n];
    let (mut wrapped, mut one_sided) = (0usize, 0usize);
    for (a, list) in lists.iter_mut().enumerate() {
        for b in 0..n {
            if b == a {
                continue;
            }
            let (_, r2) = s.sep(a, b);
            let ra = K::RADIUS * s.h[a];
            let rb = K::RADIUS * s.h[b];
            let rmax = ra.max(rb);
            if r2 < rmax * rmax {
                list.push(b as u32);
                if r2 >= ra * ra {
                    one_sided += 1;
                }
                let raw2: f64 = (0..D).map(|k| (s.x[a][k] - s.x[b][k]).powi(2)).sum();
                if raw2 != r2 {
                    wrapped += 1;
                }
            }
        }
    }
    s.nl = NeighbourList::from_lists(&lists);
    // the sets must exercise what the twins are meant to check
    let mean = s.nl.pairs() as f64 / n as f64;
    assert!(mean > 4.0, "too few neighbours: {mean}");
    assert!(one_sided > 0, "no pair with R h_a <= r < R h_b");
    assert_eq!(
        wrapped > 0,
        periodic,
        "periodic wrap not exercised (or wrapped when open)"
    );
    s
}

// ---------------------------------------------------------------------------------------------
// absolute-value accumulations (the scales S_c)

pub const DENSITY_NAMES: [&str; 7] = ["rho", "drhodh", "omega", "div_v", "curl_v.x", "curl_v.y", "curl_v.z"];

pub fn density_flat(o: &density::Out) -> [f64; 7] {
    [o.rho, o.drhodh, o.omega, o.div_v, o.curl_v[0], o.curl_v[1], o.curl_v[2]]
}

pub fn density_scale<K: Kernel>(s: &Set, a: usize, o: &density::Out) -> [f64; 7] {
    let d = s.dim;
    let dim = d as f64;
    let h = s.h[a];
    let cn = K::norm(d) / h.powi(d as i32);
    let cnh = cn / h;
    let (mut s_rho, mut s_dh, mut s_div) = (0.0, 0.0, 0.0);
    let mut s_curl = [0.0; 3];
    for &j in s.nl.of(a) {
        let b = j as usize;
        let (dx, r2) = s.sep(a, b);
        let r = r2.sqrt();
        if r2 >= (K::RADIUS * h).powi(2) {
            continue;
        }
        let q = r / h;
        let (w, dw) = K::w_dw(q, d);
        let mb = s.m[b];
        s_rho += mb * cn * w.abs();
        s_dh += mb * cnh * (dim * w.abs() + q * dw.abs());
        let g: Vec<f64> = (0..3).map(|k| cnh * dw.abs() * dx[k].abs() / r).collect();
        let dv: Vec<f64> = (0..3).map(|k| (s.v[a][k] - s.v[b][k]).abs()).collect();
        s_div += mb * (dv[0] * g[0] + dv[1] * g[1] + dv[2] * g[2]);
        s_curl[0] += mb * (dv[1] * g[2] + dv[2] * g[1]);
        s_curl[1] += mb * (dv[2] * g[0] + dv[0] * g[2]);
        s_curl[2] += mb * (dv[0] * g[1] + dv[1] * g[0]);
    }
    let (w0, _) = K::w_dw(0.0, d);
    s_rho += s.m[a] * cn * w0.abs();
    s_dh += s.m[a] * cnh * dim * w0.abs();
    let (rho, om) = (o.rho.abs(), o.omega.abs());
    let s_om = om + h / (dim * rho) * (s_dh + o.drhodh.abs() / rho * s_rho);
    // relative uncertainty of 1/(Omega rho), first order
    let rel = s_om / om + s_rho / rho;
    [
        s_rho,
        s_dh,
        s_om,
        s_div / (om * rho) + o.div_v.abs() * rel,
        s_curl[0] / (om * rho) + o.curl_v[0].abs() * rel,
        s_curl[1] / (om * rho) + o.curl_v[1].abs() * rel,
        s_curl[2] / (om * rho) + o.curl_v[2].abs() * rel,
    ]
}

// layout of the flattened force output
pub const I_DVDT: usize = 0;
pub const I_DIVBSYM: usize = 3;
pub const I_DBEVOL: usize = 4;
pub const I_DIVB: usize = 7;
pub const I_GRADB: usize = 8; // + 3 i + j for d_j B_i
pub const I_CURLB: usize = 17;
pub const I_DRHODT: usize = 20;
pub const I_DUDT: usize = 21;
pub const I_VSIG: usize = 22;
pub const NF: usize = 23;

pub const FORCE_NAMES: [&str; NF] = [
    "dvdt.x",
    "dvdt.y",
    "dvdt.z",
    "div_b_sym",
    "dbevol.x",
    "dbevol.y",
    "dbevol.z",
    "div_b",
    "grad_b.xx",
    "grad_b.xy",
    "grad_b.xz",
    "grad_b.yx",
    "grad_b.yy",
    "grad_b.yz",
    "grad_b.zx",
    "grad_b.zy",
    "grad_b.zz",
    "curl_b.x",
    "curl_b.y",
    "curl_b.z",
    "drhodt",
    "dudt",
    "vsig_max",
];

pub fn force_flat(o: &force::Out) -> [f64; NF] {
    let mut f = [0.0; NF];
    f[I_DVDT..I_DVDT + 3].copy_from_slice(&o.dvdt);
    f[I_DIVBSYM] = o.div_b_sym;
    f[I_DBEVOL..I_DBEVOL + 3].copy_from_slice(&o.dbevol);
    f[I_DIVB] = o.div_b;
    f[I_GRADB..I_GRADB + 9].copy_from_slice(&o.grad_b);
    f[I_CURLB..I_CURLB + 3].copy_from_slice(&o.curl_b);
    f[I_DRHODT] = o.drhodt;
    f[I_DUDT] = o.dudt;
    f[I_VSIG] = o.vsig_max;
    f
}

/// S_c of the force loop's outputs for particle a, with the terms of the effects `e`.
pub fn force_scale<K: Kernel>(s: &Set, a: usize, e: &force::Effects) -> [f64; NF] {
    let mhd = e.mhd;
    let sym_div_b = e.borve || (e.cleaning && e.div_b == DivB::Symmetric);
    let (grad_psi_sym, grad_psi_diff) = (
        e.cleaning && e.div_b == DivB::Difference,
        e.cleaning && e.div_b != DivB::Difference,
    );
    let d = s.dim;
    let (ha, rho_a, om_a) = (s.h[a], s.rho[a], s.omega[a]);
    let fo_a = 1.0 / (om_a * rho_a * rho_a);
    let beta = s.par.beta_av;
    let ba = s.b[a];
    let b2a: f64 = ba.iter().map(|c| c * c).sum();
    let mut sc = [0.0f64; NF];
    let mut s_dbsym = 0.0;
    let mut s_drho = 0.0;
    for &j in s.nl.of(a) {
        let b = j as usize;
        let hb = s.h[b];
        let (dx, r2) = s.sep(a, b);
        let rc = K::RADIUS * ha.max(hb);
        if r2 >= rc * rc {
            continue;
        }
        let r = r2.sqrt();
        let fa = (K::norm(d) / ha.powi(d as i32 + 1) * K::w_dw(r / ha, d).1).abs();
        let fb = (K::norm(d) / hb.powi(d as i32 + 1) * K::w_dw(r / hb, d).1).abs();
        let rh: Vec<f64> = (0..3).map(|k| dx[k].abs() / r).collect();
        let ga: Vec<f64> = rh.iter().map(|x| fa * x).collect();
        let gb: Vec<f64> = rh.iter().map(|x| fb * x).collect();
        let mb = s.m[b];
        let (rho_b, om_b) = (s.rho[b], s.omega[b]);
        let fo_b = 1.0 / (om_b * rho_b * rho_b);
        let bb = s.b[b];
        let b2b: f64 = bb.iter().map(|c| c * c).sum();
        let dv: Vec<f64> = (0..3).map(|k| s.v[a][k] - s.v[b][k]).collect();
        let dvabs: Vec<f64> = dv.iter().map(|x| x.abs()).collect();
        let dvnorm = (dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]).sqrt();
        let db: Vec<f64> = (0..3).map(|k| (ba[k] - bb[k]).abs()).collect();
        let vr: f64 = (0..d).map(|k| dv[k] * dx[k] / r).sum();
        let (mut qa, mut qb, mut heat) = (0.0, 0.0, 0.0);
        if e.viscosity && vr < 0.0 {
            let vsa = (s.alpha[a] * s.vwave[a] + beta * vr.abs()).abs();
            let vsb = (s.alpha[b] * s.vwave[b] + beta * vr.abs()).abs();
            qa = 0.5 * vsa * vr.abs() / (om_a * rho_a);
            qb = 0.5 * vsb * vr.abs() / (om_b * rho_b);
            heat = if e.energy {
                0.5 * mb * vsa / rho_a * vr * vr * fa / om_a
            } else {
                0.0
            };
        }
        for k in 0..3 {
            // pressure + viscosity
            sc[k] += mb * ((s.p[a].abs() * fo_a + qa) * ga[k] + (s.p[b].abs() * fo_b + qb) * gb[k]);
            if mhd {
                for jj in 0..3 {
                    let delta = if jj == k { 1.0 } else { 0.0 };
                    let ma = (ba[k] * ba[jj]).abs() + 0.5 * b2a * delta;
                    let mbb = (bb[k] * bb[jj]).abs() + 0.5 * b2b * delta;
                    sc[k] += mb * (ma * fo_a * ga[jj] + mbb * fo_b * gb[jj]);
                }
            }
        }
        let bga: f64 = (0..3).map(|k| ba[k].abs() * ga[k]).sum::<f64>() * fo_a;
        let bgb: f64 = (0..3).map(|k| bb[k].abs() * gb[k]).sum::<f64>() * fo_b;
        if mhd {
            if sym_div_b {
                s_dbsym += mb * (bga + bgb);
            }
            let kab = mb * (fa * fo_a + fb * fo_b);
            // the signal speed bounded by |v_ab| (|v_ab x rhat|, |v_a - v_b|, |v_r|) and the
            // wave speeds (the fast speed along rhat is at most v_wave)
            let vsig_b = match e.resistivity_speed {
                ResistivitySpeed::Phantom | ResistivitySpeed::Ndspmhd => dvnorm,
                ResistivitySpeed::Tp13 | ResistivitySpeed::Wave => 0.5 * (s.vwave[a] + s.vwave[b]) + dvnorm,
            };
            let res = if e.resistivity {
                0.25 * (s.alpha_b[a] + s.alpha_b[b]) * vsig_b * kab
            } else {
                0.0
            };
            for k in 0..3 {
                let psi_sym = mb * (s.psi[a].abs() * fo_a * ga[k] + s.psi[b].abs() * fo_b * gb[k]);
                let psi_diff = mb * (s.psi[a].abs() + s.psi[b].abs()) * fo_a * ga[k];
                sc[I_DBEVOL + k] += mb * dvabs[k] * bga
                    + if grad_psi_sym { psi_sym } else { 0.0 }
                    + if grad_psi_diff { psi_diff } else { 0.0 }
                    + res * db[k];
                if e.field_gradients {
                    for jj in 0..3 {
                        sc[I_GRADB + 3 * k + jj] += mb * db[k] * ga[jj] / (om_a * rho_a);
                    }
                    // (B_ab x r-hat)_k involves the two other components
                    let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
                    sc[I_CURLB + k] += mb * (db[k1] * ga[k2] + db[k2] * ga[k1]) / (om_a * rho_a);
                }
            }
            sc[I_DIVB] += mb * (0..3).map(|k| db[k] * ga[k]).sum::<f64>() / (om_a * rho_a);
            if e.energy {
                sc[I_DUDT] += 0.5 * res * (db[0] * db[0] + db[1] * db[1] + db[2] * db[2]);
            }
        }
        s_drho += mb * (0..3).map(|k| dvabs[k] * ga[k]).sum::<f64>();
        let vsigu = ((s.p[a] - s.p[b]).abs() / (0.5 * (rho_a + rho_b))).sqrt();
        sc[I_DUDT] += heat;
        if e.conductivity {
            sc[I_DUDT] += 0.5
                * s.par.alpha_u
                * vsigu
                * (s.u[a] - s.u[b]).abs()
                * mb
                * (fa / (om_a * rho_a) + fb / (om_b * rho_b));
        }
        sc[I_VSIG] = sc[I_VSIG].max(s.vwave[a].max(s.vwave[b]) + beta * dvnorm);
    }
    if e.borve {
        for k in 0..3 {
            sc[I_DVDT + k] += (s.f_borve[a] * ba[k]).abs() * s_dbsym;
        }
    }
    sc[I_DIVBSYM] = rho_a * s_dbsym;
    sc[I_DRHODT] = s_drho / om_a;
    if e.energy {
        sc[I_DUDT] += s.p[a].abs() / (rho_a * rho_a) * sc[I_DRHODT];
    } else {
        sc[I_DUDT] = 0.0;
    }
    sc
}

// ---------------------------------------------------------------------------------------------
// comparison

#[derive(Debug, Default)]
pub struct Stats {
    /// (particle, component) comparisons made
    pub compared: usize,
    /// comparisons with S_c > 0 (the rest are structural zeros, compared exactly)
    pub nontrivial: usize,
    /// max over comparisons of |gen - hand| / S_c
    pub worst: f64,
    pub failures: Vec<String>,
}

impl Stats {
    pub fn record(&mut self, what: &str, a: usize, name: &str, g: f64, h: f64, sc: f64) {
        self.compared += 1;
        let diff = (g - h).abs();
        if sc > 0.0 {
            self.nontrivial += 1;
            self.worst = self.worst.max(diff / sc);
        }
        // NaN anywhere must fail, hence the explicit finiteness test
        let ok = g.is_finite() && h.is_finite() && diff <= TOL * sc;
        if !ok {
            self.failures.push(format!(
                "{what}: particle {a} {name}: generated {g:e} hand {h:e} diff {diff:e} > {TOL:e} * S = {:e}",
                TOL * sc
            ));
        }
    }
    pub fn assert_ok(&self, what: &str) {
        eprintln!(
            "{what}: {} comparisons ({} with S > 0), max |gen - hand|/S = {:.3e}",
            self.compared, self.nontrivial, self.worst
        );
        assert!(self.compared > 0);
        if !self.failures.is_empty() {
            let shown: Vec<&String> = self.failures.iter().take(20).collect();
            panic!(
                "{what}: {} of {} comparisons fail:\n{shown:#?}",
                self.failures.len(),
                self.compared
            );
        }
    }
}

/// The scale of D(div v)/Dt in a density output with the Cullen-Dehnen sums: the magnitudes
/// of its two traces' terms, -tr(S_a R^-1) and tr[(S_v R^-1)^2], term by term.
pub fn ddivv_scale<const D: usize>(o: &density::Out) -> f64 {
    use spmhd_twins::density::{inverse_block, product};
    let rinv = inverse_block::<D>(&o.rmatrix);
    let (ga, gv) = (product(&o.da_sum, &rinv), product(&o.dv_sum, &rinv));
    let mut scale = ga[0].abs() + ga[4].abs() + ga[8].abs();
    for i in 0..3 {
        for k in 0..3 {
            scale += (gv[3 * i + k] * gv[3 * k + i]).abs();
        }
    }
    scale
}

/// The scale of the density loop's grad B at particle a: the sum of its terms' magnitudes,
/// component by component, |m_b (B_a - B_b)_i (grad_a W_ab)_k| / (Omega_a rho_a).
pub fn grad_b_scale<K: Kernel>(s: &Set, a: usize, o: &density::Out) -> [f64; 9] {
    let d = s.dim;
    let h = s.h[a];
    let cnh = K::norm(d) / h.powi(d as i32 + 1);
    let mut sc = [0.0; 9];
    for &j in s.nl.of(a) {
        let b = j as usize;
        let (dx, r2) = s.sep(a, b);
        if r2 >= (K::RADIUS * h).powi(2) {
            continue;
        }
        let r = r2.sqrt();
        let (_, dw) = K::w_dw(r / h, d);
        for i in 0..3 {
            for k in 0..d {
                sc[3 * i + k] += s.m[b] * (s.b[a][i] - s.b[b][i]).abs() * cnh * dw.abs() * dx[k].abs() / r;
            }
        }
    }
    sc.map(|x| x / (o.omega * o.rho).abs())
}
