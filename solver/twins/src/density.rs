//! Hand-written twins of the generated `density` loop: with both velocity gradients on
//! ([`effects`], [`eval`]; SPEC.md 1.2), and with every effect: the Cullen-Dehnen switch's
//! D(div v)/Dt (SPEC.md 4.1, Phantom's `get_density_sums` and `calculate_divcurlv_from_sums`)
//! and grad B ([`all_effects`], [`eval_all`]). They exist only to check and
//! benchmark the generated kernel; the solver never calls them.
//!
//! Per particle a, at its own h_a (gather):
//! - ρ_a = Σ_b m_b W_ab(h_a) + m_a W(0, h_a)
//! - ∂ρ_a/∂h_a = Σ_b m_b ∂W_ab(h_a)/∂h_a + m_a ∂W(0, h_a)/∂h_a, with
//!   ∂W/∂h = −C_d h^{−(d+1)} [d w(q) + q w′(q)]
//! - Ω_a = 1 + h_a (∂ρ_a/∂h_a) / (d ρ_a)
//! - (∇·v)_a = −1/(Ω_a ρ_a) Σ_b m_b v_ab·∇_a W_ab(h_a)
//! - (∇×v)_a = 1/(Ω_a ρ_a) Σ_b m_b v_ab × ∇_a W_ab(h_a)
//!
//! - with Cullen-Dehnen, R_a = −Σ_b m_b (x_a − x_b) ⊗ ∇_a W_ab(h_a), the sums
//!   S_v = Σ_b m_b v_ab ⊗ ∇_a W_ab(h_a) and S_a of the accelerations alike, and
//!   D(∇·v)_a/Dt = −tr(S_a R_a^{−1}) − tr[(S_v R_a^{−1})²] (the gradients exact to linear
//!   order are −S R^{−1}), R^{−1} the inverse of R's leading D × D block
//! - (∇B)_a = −1/(Ω_a ρ_a) Σ_b m_b (B_a − B_b) ⊗ ∇_a W_ab(h_a)
//!
//! with ∇_a W_ab(h) = r̂_ab C_d h^{−(d+1)} w′(q), r̂_ab = (x_a − x_b)/r.
use rayon::prelude::*;
use spmhd_ops::ops::density::{Effects, Inputs, Out, A};
use spmhd_ops::rt::{Boundary, EffectError, Kernel, NeighbourList};

/// The effects [`eval`] computes: div v and curl v.
pub fn effects() -> Effects {
    Effects {
        velocity_divergence: true,
        velocity_curl: true,
        ..Effects::NONE
    }
}

/// The effects [`eval_all`] computes: every one (div v, curl v, D(div v)/Dt, grad B).
pub fn all_effects() -> Effects {
    Effects {
        cullen_dehnen: true,
        field_gradient: true,
        ..effects()
    }
}

/// One particle of the density loop (velocity gradients on), written by hand.
pub fn eval<K: Kernel, const D: usize>(inp: &Inputs, bnd: &Boundary, ai: &A, nbrs: &[u32]) -> Out {
    eval_with::<K, D, false>(inp, bnd, ai, nbrs)
}

/// One particle of the density loop with every effect on.
pub fn eval_all<K: Kernel, const D: usize>(inp: &Inputs, bnd: &Boundary, ai: &A, nbrs: &[u32]) -> Out {
    eval_with::<K, D, true>(inp, bnd, ai, nbrs)
}

/// The inverse of the leading D x D block of a 3 x 3 matrix (row-major), zero elsewhere.
pub fn inverse_block<const D: usize>(r: &[f64; 9]) -> [f64; 9] {
    let mut inv = [0.0; 9];
    match D {
        1 => inv[0] = 1.0 / r[0],
        2 => {
            let det = r[0] * r[4] - r[1] * r[3];
            inv[0] = r[4] / det;
            inv[1] = -r[1] / det;
            inv[3] = -r[3] / det;
            inv[4] = r[0] / det;
        }
        _ => {
            // cofactors, as Phantom's `calculate_rmatrix_from_sums` (for any 3 x 3 matrix)
            let at = |i: usize, j: usize| r[3 * i + j];
            let cof = |i: usize, j: usize| {
                let (r0, r1, c0, c1) = ((i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3);
                at(r0, c0) * at(r1, c1) - at(r0, c1) * at(r1, c0)
            };
            let det = at(0, 0) * cof(0, 0) + at(0, 1) * cof(0, 1) + at(0, 2) * cof(0, 2);
            for i in 0..3 {
                for j in 0..3 {
                    inv[3 * i + j] = cof(j, i) / det;
                }
            }
        }
    }
    inv
}

/// The product of two 3 x 3 matrices (row-major).
pub fn product(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut p = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            p[3 * i + j] = (0..3).map(|k| a[3 * i + k] * b[3 * k + j]).sum();
        }
    }
    p
}

fn eval_with<K: Kernel, const D: usize, const ALL: bool>(inp: &Inputs, bnd: &Boundary, ai: &A, nbrs: &[u32]) -> Out {
    let dim = D as f64;
    let h_a = ai.h;
    let hi_a = 1.0 / h_a;
    // W = C_d h^-d w(q); dW/dr = C_d h^-(d+1) w'(q)
    let cnorm = K::norm(D);
    let hid = hi_a.powi(D as i32);
    let wfac = cnorm * hid;
    let dwfac = wfac * hi_a;
    let rad2 = (K::RADIUS * h_a) * (K::RADIUS * h_a);

    let mut rhosum = 0.0;
    let mut dhsum = 0.0;
    let mut divsum = 0.0;
    let mut curl = [0.0f64; 3];
    // the Cullen-Dehnen sums, without the kernel's factor dwfac
    let (mut rsum, mut dvsum, mut dasum) = ([0.0f64; 9], [0.0f64; 9], [0.0f64; 9]);
    let mut gbsum = [0.0f64; 9];

    for &j in nbrs {
        let b = j as usize;
        let xb = inp.x[b];
        let mut dx = [0.0f64; 3];
        let mut r2 = 0.0;
        for k in 0..D {
            dx[k] = bnd.wrap(k, ai.x[k] - xb[k]);
            r2 += dx[k] * dx[k];
        }
        if r2 >= rad2 {
            continue;
        }
        let r = r2.sqrt();
        let q = r * hi_a;
        let (w, dw) = K::w_dw(q, D);
        let mb = inp.m[b];

        rhosum += mb * w;
        dhsum -= mb * (dim * w + q * dw);

        // m_b dW/dr / r; the pair gradient is this times dx (zero beyond D)
        let grkern = if r > 0.0 { mb * dw / r } else { 0.0 };
        let vb = inp.v[b];
        let dv = [ai.v[0] - vb[0], ai.v[1] - vb[1], ai.v[2] - vb[2]];
        let g = [grkern * dx[0], grkern * dx[1], grkern * dx[2]];
        divsum += dv[0] * g[0] + dv[1] * g[1] + dv[2] * g[2];
        curl[0] += dv[1] * g[2] - dv[2] * g[1];
        curl[1] += dv[2] * g[0] - dv[0] * g[2];
        curl[2] += dv[0] * g[1] - dv[1] * g[0];
        if ALL {
            let ab = inp.acc[b];
            let da = [ai.acc[0] - ab[0], ai.acc[1] - ab[1], ai.acc[2] - ab[2]];
            let bb = inp.B[b];
            let db = [ai.B[0] - bb[0], ai.B[1] - bb[1], ai.B[2] - bb[2]];
            for i in 0..3 {
                for k in 0..D {
                    rsum[3 * i + k] -= dx[i] * g[k];
                    dvsum[3 * i + k] += dv[i] * g[k];
                    dasum[3 * i + k] += da[i] * g[k];
                    gbsum[3 * i + k] += db[i] * g[k];
                }
            }
        }
    }

    // finish: self terms, kernel normalisation, grad-h term, velocity derivatives
    let (w0, _) = K::w_dw(0.0, D);
    let rho = wfac * (rhosum + ai.m * w0);
    let drhodh = dwfac * (dhsum - ai.m * dim * w0);
    let omega = 1.0 + h_a * drhodh / (dim * rho);
    let fac = dwfac / (omega * rho);
    let mut out = Out {
        rho,
        drhodh,
        omega,
        div_v: -fac * divsum,
        curl_v: [fac * curl[0], fac * curl[1], fac * curl[2]],
        ..Out::default()
    };
    if ALL {
        out.grad_b = gbsum.map(|x| -fac * x);
        let scale = |s: [f64; 9]| s.map(|x| dwfac * x);
        let (rmat, sv, sa) = (scale(rsum), scale(dvsum), scale(dasum));
        let rinv = inverse_block::<D>(&rmat);
        let gv = product(&sv, &rinv);
        let ga = product(&sa, &rinv);
        let gv2 = product(&gv, &gv);
        out.rmatrix = rmat;
        out.dv_sum = sv;
        out.da_sum = sa;
        out.ddivv_dt = -(ga[0] + ga[4] + ga[8]) - (gv2[0] + gv2[4] + gv2[8]);
    }
    out
}

/// The whole density loop by hand, in parallel over particles (each writes its own `Out`).
pub fn run<K: Kernel, const D: usize>(
    inp: &Inputs,
    bnd: &Boundary,
    nl: &NeighbourList,
    out: &mut [Out],
) -> Result<(), EffectError> {
    inp.check_len(out.len())?;
    if nl.len() != out.len() {
        return Err(EffectError(format!(
            "handwritten density: neighbour list has {} particles, output {}",
            nl.len(),
            out.len()
        )));
    }
    out.par_iter_mut().enumerate().with_min_len(64).for_each(|(a, o)| {
        let ai = inp.load_a(a);
        *o = eval::<K, D>(inp, bnd, &ai, nl.of(a));
    });
    Ok(())
}
