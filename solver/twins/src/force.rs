//! Hand-written twins of the generated `force` loop (SPEC.md 2-4). They exist only to check
//! and benchmark the generated kernel; the solver never calls them.
//!
//! One loop, [`eval`], written once for every combination of the loop's effects: the terms
//! it computes are those of a [`Terms`], either a fixed set whose tests the compiler folds
//! away (as a hand-written loop with Phantom's compile-time switches would have them) or
//! any `Effects` read at run time, the reference for every combination
//! (`solver/tests/every_variant.rs`). The two fixed sets that the benchmarks time:
//! - [`eval_full_mhd`]: effects `mhd`, `borve` (which brings the symmetric ∇·B), `cleaning`
//!   with `div_b = difference` (symmetric ∇ψ), `viscosity`, `resistivity` with
//!   `resistivity_speed = phantom`, `energy`, `conductivity` and `field_gradients` (∇B and ∇×B);
//! - [`eval_hydro`]: effects `viscosity`, `energy`, `conductivity` only.
//!
//! Written as in Phantom's `compute_forces`: with F_ab(h) = −C_d h^{−(d+1)} w′(q) ≥ 0 and
//! ∇_a W_ab(h) = −r̂_ab F_ab(h), every pair term is projected on r̂ and the two kernel
//! derivatives (at h_a and h_b) are evaluated once each per pair. The pair is skipped when
//! r² ≥ max((R h_a)², (R h_b)²). The terms, summed over b (with v_ab = v_a − v_b,
//! B_ab = B_a − B_b, v_r = v_ab·r̂, f_s = 1/(Ω_s ρ_s²)):
//! - momentum: m_b[(P_a + ½B_a²) f_a F_a + (P_b + ½B_b²) f_b F_b] r̂
//!   − m_b[B_a (B_a·r̂) f_a F_a + B_b (B_b·r̂) f_b F_b] plus the viscous
//!   m_b (q_a F_a + q_b F_b) r̂, q_s = −½ v_sig,s v_r/(Ω_s ρ_s) for v_r < 0,
//!   v_sig,s = max(α_s v_wave,s − β v_r, 0); after the loop − f_borve,a B_a (∇·B)^sym_a/ρ_a;
//! - symmetric ∇·B: −ρ_a Σ_b m_b [(B_a·r̂) f_a F_a + (B_b·r̂) f_b F_b];
//! - d(B/ρ)/dt: m_b v_ab (B_a·r̂) f_a F_a + m_b (ψ_a f_a F_a + ψ_b f_b F_b) r̂
//!   − ½ᾱ_B v_sig,B K_ab B_ab, with ᾱ_B = ½(α_B,a + α_B,b), v_sig,B = |v_ab − v_r r̂|,
//!   K_ab = m_b (f_a F_a + f_b F_b);
//! - difference ∇·B, ∇B and ∇×B: (1/(Ω_a ρ_a)) Σ_b m_b F_a (B_ab·r̂),
//!   (1/(Ω_a ρ_a)) Σ_b m_b F_a B_ab,i r̂_j and −(1/(Ω_a ρ_a)) Σ_b m_b F_a B_ab × r̂;
//! - dρ/dt: −(1/Ω_a) Σ_b m_b F_a v_r;
//! - du/dt: P_a/ρ_a² dρ/dt + ½ m_b v_sig,a v_r² F_a/(Ω_a ρ_a) (v_r < 0) +
//!   ¼ᾱ_B v_sig,B K_ab |B_ab|² − ½ α_u v_sig,u (u_a − u_b) m_b [F_a/(Ω_a ρ_a) + F_b/(Ω_b ρ_b)],
//!   v_sig,u = √(|P_a − P_b|/(½(ρ_a + ρ_b)));
//! - v_sig,max = max(0, max_b [max(v_wave,a, v_wave,b) − β v_r]).
use rayon::prelude::*;
use spmhd_ops::ops::force::{DivB, Effects, Inputs, Out, Params, ResistivitySpeed, A};
use spmhd_ops::rt::{Boundary, EffectError, Kernel, NeighbourList};

/// The effects [`eval_full_mhd`] computes: `mhd`, `borve` (which brings the symmetric div B),
/// `cleaning` with the symmetric grad psi, `viscosity`, `resistivity` with Phantom's
/// v_sig,B = |v_ab x rhat|, `energy`, `conductivity` and `field_gradients` (grad B and curl B);
/// every other effect off.
pub const fn full_mhd_effects() -> Effects {
    Effects {
        mhd: true,
        borve: true,
        cleaning: true,
        viscosity: true,
        resistivity: true,
        resistivity_speed: ResistivitySpeed::Phantom,
        energy: true,
        conductivity: true,
        field_gradients: true,
        ..Effects::NONE
    }
}

/// The effects [`eval_hydro`] computes: `viscosity`, `energy` and `conductivity`.
pub const fn hydro_effects() -> Effects {
    Effects {
        viscosity: true,
        energy: true,
        conductivity: true,
        ..Effects::NONE
    }
}

/// Which terms [`eval`] computes.
pub trait Terms: Copy {
    fn effects(self) -> Effects;
}

/// Any effects, read at run time.
impl Terms for Effects {
    #[inline(always)]
    fn effects(self) -> Effects {
        self
    }
}

/// The fixed set of [`eval_full_mhd`].
#[derive(Clone, Copy)]
pub struct FullMhd;
impl Terms for FullMhd {
    #[inline(always)]
    fn effects(self) -> Effects {
        full_mhd_effects()
    }
}

/// The fixed set of [`eval_hydro`].
#[derive(Clone, Copy)]
pub struct Hydro;
impl Terms for Hydro {
    #[inline(always)]
    fn effects(self) -> Effects {
        hydro_effects()
    }
}

/// One particle of the force loop with full MHD (see the module doc for the effects).
pub fn eval_full_mhd<K: Kernel, const D: usize>(
    inp: &Inputs,
    par: &Params,
    bnd: &Boundary,
    ai: &A,
    nbrs: &[u32],
) -> Out {
    eval::<K, D, FullMhd>(FullMhd, inp, par, bnd, ai, nbrs)
}

/// One particle of the force loop, pure hydro: effects `viscosity`, `energy`, `conductivity`.
pub fn eval_hydro<K: Kernel, const D: usize>(inp: &Inputs, par: &Params, bnd: &Boundary, ai: &A, nbrs: &[u32]) -> Out {
    eval::<K, D, Hydro>(Hydro, inp, par, bnd, ai, nbrs)
}

/// One particle of the force loop with the effects of `terms`.
#[inline]
pub fn eval<K: Kernel, const D: usize, T: Terms>(
    terms: T,
    inp: &Inputs,
    par: &Params,
    bnd: &Boundary,
    ai: &A,
    nbrs: &[u32],
) -> Out {
    let e = terms.effects();
    let mhd = e.mhd;
    let sym_div_b = e.borve || (e.cleaning && e.div_b == DivB::Symmetric);
    let grad_psi_sym = e.cleaning && e.div_b == DivB::Difference;
    let grad_psi_diff = e.cleaning && e.div_b != DivB::Difference;
    let cnorm = K::norm(D);
    let beta = par.beta_av;
    let alpha_u = par.alpha_u;

    // particle a, once (Phantom's start_cell / get_stress)
    let h_a = ai.h;
    let hi_a = 1.0 / h_a;
    let dwfac_a = cnorm * hi_a.powi(D as i32 + 1);
    let rad2_a = (K::RADIUS * h_a) * (K::RADIUS * h_a);
    let rho_a = ai.rho;
    let rho1_a = 1.0 / rho_a;
    let omega1_a = 1.0 / ai.omega;
    let fo_a = omega1_a * rho1_a * rho1_a;
    let ba = ai.B;
    let b2_a = ba[0] * ba[0] + ba[1] * ba[1] + ba[2] * ba[2];
    let pro2_a = if mhd { (ai.P + 0.5 * b2_a) * fo_a } else { ai.P * fo_a };
    let psio_a = ai.psi * fo_a;
    let avisc_a = ai.alpha * ai.vwave;
    let va = ai.v;

    let mut fx = 0.0;
    let mut fy = 0.0;
    let mut fz = 0.0;
    let mut divbsym = 0.0;
    let mut dbx = 0.0;
    let mut dby = 0.0;
    let mut dbz = 0.0;
    let mut divb = 0.0;
    let mut gradb = [0.0f64; 9];
    let mut curlbx = 0.0;
    let mut curlby = 0.0;
    let mut curlbz = 0.0;
    let mut drhodt = 0.0;
    let mut dudt = 0.0;
    let mut vsigmax = 0.0f64;

    for &j in nbrs {
        let b = j as usize;
        let xb = inp.x[b];
        let mut dx = [0.0f64; 3];
        let mut r2 = 0.0;
        for k in 0..D {
            dx[k] = bnd.wrap(k, ai.x[k] - xb[k]);
            r2 += dx[k] * dx[k];
        }
        let h_b = inp.h[b];
        let rad2_b = (K::RADIUS * h_b) * (K::RADIUS * h_b);
        if r2 >= rad2_a.max(rad2_b) {
            continue;
        }
        let r = r2.sqrt();
        let rinv = if r > 0.0 { 1.0 / r } else { 0.0 };
        let rx = dx[0] * rinv;
        let ry = dx[1] * rinv;
        let rz = dx[2] * rinv;

        // kernel derivatives at both smoothing lengths, F >= 0
        let (_, dw_a) = K::w_dw(r * hi_a, D);
        let f_a = -dwfac_a * dw_a;
        let hi_b = 1.0 / h_b;
        let (_, dw_b) = K::w_dw(r * hi_b, D);
        let f_b = -cnorm * hi_b.powi(D as i32 + 1) * dw_b;

        let mb = inp.m[b];
        let vb = inp.v[b];
        let dvx = va[0] - vb[0];
        let dvy = va[1] - vb[1];
        let dvz = va[2] - vb[2];
        let vr = dvx * rx + dvy * ry + dvz * rz;

        let rho_b = inp.rho[b];
        let omega_b = inp.omega[b];
        let fo_b = 1.0 / (omega_b * rho_b * rho_b);
        let bb = inp.B[b];
        let b2_b = bb[0] * bb[0] + bb[1] * bb[1] + bb[2] * bb[2];
        let pro2_b = if mhd {
            (inp.P[b] + 0.5 * b2_b) * fo_b
        } else {
            inp.P[b] * fo_b
        };

        // artificial viscosity and its heating, approaching pairs only
        let mut qa = 0.0;
        let mut qb = 0.0;
        if e.viscosity && vr < 0.0 {
            let vsig_a = (avisc_a - beta * vr).max(0.0);
            let vsig_b = (inp.alpha[b] * inp.vwave[b] - beta * vr).max(0.0);
            qa = -0.5 * vsig_a * vr * omega1_a * rho1_a;
            qb = -0.5 * vsig_b * vr / (omega_b * rho_b);
            if e.energy {
                dudt += 0.5 * mb * vsig_a * rho1_a * vr * vr * f_a * omega1_a;
            }
        }

        // momentum: isotropic (pressure + magnetic pressure + AV) and anisotropic stress
        let iso = mb * ((pro2_a + qa) * f_a + (pro2_b + qb) * f_b);
        fx += iso * rx;
        fy += iso * ry;
        fz += iso * rz;
        if mhd {
            let bra = ba[0] * rx + ba[1] * ry + ba[2] * rz;
            let brb = bb[0] * rx + bb[1] * ry + bb[2] * rz;
            let ani_a = mb * bra * fo_a * f_a;
            let ani_b = mb * brb * fo_b * f_b;
            fx -= ani_a * ba[0] + ani_b * bb[0];
            fy -= ani_a * ba[1] + ani_b * bb[1];
            fz -= ani_a * ba[2] + ani_b * bb[2];

            // symmetric div B (divided by rho_a)
            if sym_div_b {
                divbsym -= ani_a + ani_b;
            }

            // induction
            dbx += ani_a * dvx;
            dby += ani_a * dvy;
            dbz += ani_a * dvz;
            // grad psi: symmetric (conjugate to the difference div B) or difference
            if grad_psi_sym {
                let gpsi = mb * (psio_a * f_a + inp.psi[b] * fo_b * f_b);
                dbx += gpsi * rx;
                dby += gpsi * ry;
                dbz += gpsi * rz;
            }
            if grad_psi_diff {
                let gpsi = mb * (inp.psi[b] - ai.psi) * f_a * fo_a;
                dbx += gpsi * rx;
                dby += gpsi * ry;
                dbz += gpsi * rz;
            }

            let dbvx = ba[0] - bb[0];
            let dbvy = ba[1] - bb[1];
            let dbvz = ba[2] - bb[2];
            // artificial resistivity, v_sig,B in each of the force loop's forms
            if e.resistivity {
                let vsig_bfield = match e.resistivity_speed {
                    ResistivitySpeed::Phantom => {
                        let tx = dvx - vr * rx;
                        let ty = dvy - vr * ry;
                        let tz = dvz - vr * rz;
                        (tx * tx + ty * ty + tz * tz).sqrt()
                    }
                    ResistivitySpeed::Ndspmhd => (dvx * dvx + dvy * dvy + dvz * dvz).sqrt(),
                    ResistivitySpeed::Tp13 => {
                        let fast = |vw: f64, bv: [f64; 3], rho: f64| {
                            let b2 = bv[0] * bv[0] + bv[1] * bv[1] + bv[2] * bv[2];
                            let br = bv[0] * rx + bv[1] * ry + bv[2] * rz;
                            let c2 = vw * vw - b2 / rho;
                            let disc = (vw.powi(4) - 4.0 * c2 * br * br / rho).max(0.0);
                            (0.5 * (vw * vw + disc.sqrt())).sqrt()
                        };
                        0.5 * (fast(ai.vwave, ba, rho_a) + fast(inp.vwave[b], bb, inp.rho[b])) + vr.abs()
                    }
                    ResistivitySpeed::Wave => 0.5 * (ai.vwave + inp.vwave[b]) + vr.abs(),
                };
                let kab = mb * (fo_a * f_a + fo_b * f_b);
                let abar = 0.5 * (ai.alpha_b + inp.alpha_b[b]);
                let resfac = 0.5 * abar * vsig_bfield * kab;
                dbx -= resfac * dbvx;
                dby -= resfac * dbvy;
                dbz -= resfac * dbvz;
                if e.energy {
                    dudt += 0.5 * resfac * (dbvx * dbvx + dbvy * dbvy + dbvz * dbvz);
                }
            }

            // difference div B, grad B tensor and curl B, all with grad W(h_a)
            let gk = mb * f_a;
            divb += gk * (dbvx * rx + dbvy * ry + dbvz * rz);
            if e.field_gradients {
                let dbv = [dbvx, dbvy, dbvz];
                let rh = [rx, ry, rz];
                for i in 0..3 {
                    for jj in 0..D {
                        gradb[i * 3 + jj] += gk * dbv[i] * rh[jj];
                    }
                }
                curlbx -= gk * (dbvy * rz - dbvz * ry);
                curlby -= gk * (dbvz * rx - dbvx * rz);
                curlbz -= gk * (dbvx * ry - dbvy * rx);
            }
        }
        // continuity
        drhodt -= mb * f_a * vr;

        // artificial conductivity
        if e.conductivity {
            let vsigu = ((ai.P - inp.P[b]).abs() / (0.5 * (rho_a + rho_b))).sqrt();
            dudt -=
                0.5 * alpha_u * vsigu * (ai.u - inp.u[b]) * mb * (f_a * omega1_a * rho1_a + f_b / (omega_b * rho_b));
        }

        // timestep signal speed
        vsigmax = vsigmax.max(ai.vwave.max(inp.vwave[b]) - beta * vr);
    }

    // finish (Phantom's finish_cell_and_store_results)
    let orho_a = omega1_a * rho1_a;
    let fb = if e.borve { ai.f_borve * divbsym } else { 0.0 };
    let drhodt = drhodt * omega1_a;
    let mut grad_b = [0.0f64; 9];
    for i in 0..9 {
        grad_b[i] = gradb[i] * orho_a;
    }
    Out {
        dvdt: [fx - fb * ba[0], fy - fb * ba[1], fz - fb * ba[2]],
        div_b_sym: rho_a * divbsym,
        dbevol: [dbx, dby, dbz],
        div_b: divb * orho_a,
        grad_b,
        curl_b: [curlbx * orho_a, curlby * orho_a, curlbz * orho_a],
        drhodt,
        dudt: if e.energy {
            dudt + ai.P * rho1_a * rho1_a * drhodt
        } else {
            0.0
        },
        vsig_max: vsigmax,
    }
}

fn check(inp: &Inputs, nl: &NeighbourList, n: usize, what: &str) -> Result<(), EffectError> {
    inp.check_len(n)?;
    if nl.len() != n {
        return Err(EffectError(format!(
            "handwritten {what}: neighbour list has {} particles, output {n}",
            nl.len()
        )));
    }
    Ok(())
}

/// The whole force loop with full MHD by hand, in parallel over particles.
pub fn run_full_mhd<K: Kernel, const D: usize>(
    inp: &Inputs,
    par: &Params,
    bnd: &Boundary,
    nl: &NeighbourList,
    out: &mut [Out],
) -> Result<(), EffectError> {
    check(inp, nl, out.len(), "force (full MHD)")?;
    out.par_iter_mut().enumerate().with_min_len(64).for_each(|(a, o)| {
        let ai = inp.load_a(a);
        *o = eval_full_mhd::<K, D>(inp, par, bnd, &ai, nl.of(a));
    });
    Ok(())
}

/// The whole force loop, pure hydro, by hand, in parallel over particles.
pub fn run_hydro<K: Kernel, const D: usize>(
    inp: &Inputs,
    par: &Params,
    bnd: &Boundary,
    nl: &NeighbourList,
    out: &mut [Out],
) -> Result<(), EffectError> {
    check(inp, nl, out.len(), "force (hydro)")?;
    out.par_iter_mut().enumerate().with_min_len(64).for_each(|(a, o)| {
        let ai = inp.load_a(a);
        *o = eval_hydro::<K, D>(inp, par, bnd, &ai, nl.of(a));
    });
    Ok(())
}
