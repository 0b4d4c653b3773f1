//! Hand-written twin of the generated `density` loop with both velocity gradients on
//! ([`effects`]; SPEC.md 1.2). Exists only to check and benchmark the generated kernel;
//! the solver never calls it.
//!
//! Per particle a, at its own h_a (gather):
//! - ρ_a = Σ_b m_b W_ab(h_a) + m_a W(0, h_a)
//! - ∂ρ_a/∂h_a = Σ_b m_b ∂W_ab(h_a)/∂h_a + m_a ∂W(0, h_a)/∂h_a, with
//!   ∂W/∂h = −C_d h^{−(d+1)} [d w(q) + q w′(q)]
//! - Ω_a = 1 + h_a (∂ρ_a/∂h_a) / (d ρ_a)
//! - (∇·v)_a = −1/(Ω_a ρ_a) Σ_b m_b v_ab·∇_a W_ab(h_a)
//! - (∇×v)_a = 1/(Ω_a ρ_a) Σ_b m_b v_ab × ∇_a W_ab(h_a)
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
    }
}

/// One particle of the density loop (velocity gradients on), written by hand.
pub fn eval<K: Kernel, const D: usize>(inp: &Inputs, bnd: &Boundary, ai: &A, nbrs: &[u32]) -> Out {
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
        let dvx = ai.v[0] - vb[0];
        let dvy = ai.v[1] - vb[1];
        let dvz = ai.v[2] - vb[2];
        let (gx, gy, gz) = (grkern * dx[0], grkern * dx[1], grkern * dx[2]);
        divsum += dvx * gx + dvy * gy + dvz * gz;
        curl[0] += dvy * gz - dvz * gy;
        curl[1] += dvz * gx - dvx * gz;
        curl[2] += dvx * gy - dvy * gx;
    }

    // finish: self terms, kernel normalisation, grad-h term, velocity derivatives
    let (w0, _) = K::w_dw(0.0, D);
    let rho = wfac * (rhosum + ai.m * w0);
    let drhodh = dwfac * (dhsum - ai.m * dim * w0);
    let omega = 1.0 + h_a * drhodh / (dim * rho);
    let fac = dwfac / (omega * rho);
    Out {
        rho,
        drhodh,
        omega,
        div_v: -fac * divsum,
        curl_v: [fac * curl[0], fac * curl[1], fac * curl[2]],
    }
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
