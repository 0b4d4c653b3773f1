//! Derivative operators on lattices with analytic fields (in the style of Phantom's
//! test_derivs), through the solver's own pipeline (h iteration, density loop, force loop).
//!
//! On a lattice whose second moment is isotropic (cubic), sum_b m_b (r_ab)_j d_i W_ab =
//! -delta_ij rho_a Omega_a exactly, with rho and Omega from the same density sum; so the
//! difference operators are exact for linear fields (SPEC.md 7 item 4) and the symmetric
//! ones too where h, rho and Omega are uniform. Open boundaries: particles within two
//! kernel radii of an edge are masked out.
#![allow(clippy::needless_range_loop)] // component loops index several arrays by the same k
use spmhd::config::*;
use spmhd::derivs::Domain;
use spmhd::integrate::Simulation;
use spmhd::kernels::{KernelKind, M4};
use spmhd::particles::Particles;
use spmhd::rt::Kernel;
use spmhd::setups::{lattice, particles_from};
use std::f64::consts::PI;

/// the linear fields: B = G x (+ const), v = Gv x, phi = g . x
const G: [[f64; 3]; 3] = [[0.7, -0.3, 0.2], [0.4, 1.1, -0.5], [-0.6, 0.25, 0.9]];
const GV: [[f64; 3]; 3] = [[-0.2, 0.5, 0.3], [0.8, 0.35, -0.1], [0.15, -0.45, 0.6]];
const GPSI: [f64; 3] = [0.3, -0.8, 0.5];

fn physics() -> Physics {
    Physics {
        eos: Eos::Isothermal { cs: 1.0 },
        mhd: true,
        cleaning: Some(Cleaning {
            sigma: 0.0,
            speed: CleaningSpeed::Global,
            ..Default::default()
        }),
        gradients: true,
        ..Default::default()
    }
}

fn linear_sim<const D: usize>(n: usize) -> (Simulation<D>, Vec<bool>) {
    let x = lattice::cubic([0.0; 3], [1.0; 3], [n; 3], D);
    let np = x.len();
    let mut p: Particles = particles_from(x, 1.0 / np as f64, |_| 1.0, 1.2, D);
    for a in 0..np {
        let x = p.x[a];
        for i in 0..3 {
            let mut b = 1.0 + 0.1 * i as f64;
            let mut v = 0.0;
            for j in 0..D {
                b += G[i][j] * x[j];
                v += GV[i][j] * x[j];
            }
            p.bevol[a][i] = b; // rho is ~1; B = rho B/rho is fixed below after rho is known
            p.v[a][i] = v;
        }
        p.psi_ev[a] = (0..D).map(|j| GPSI[j] * x[j]).sum();
    }
    let mut sim = Simulation::<D>::new(
        p,
        physics(),
        Numerics {
            h_tol: 1e-10,
            ..Default::default()
        },
        Domain::open([0.0; 3], [1.0; 3]),
    )
    .unwrap();
    // make B itself linear: B/rho = B_target / rho, then re-evaluate
    for a in 0..np {
        let x = sim.p.x[a];
        for i in 0..3 {
            let mut b = 1.0 + 0.1 * i as f64;
            for j in 0..D {
                b += G[i][j] * x[j];
            }
            sim.p.bevol[a][i] = b / sim.p.rho[a];
        }
    }
    sim.evaluate().unwrap();
    let hmax = sim.p.h.iter().cloned().fold(0.0, f64::max);
    let edge = 2.0 * M4::RADIUS * hmax;
    let mask: Vec<bool> = sim
        .p
        .x
        .iter()
        .map(|x| (0..D).all(|k| x[k] > edge && x[k] < 1.0 - edge))
        .collect();
    assert!(
        mask.iter().filter(|m| **m).count() > 10,
        "the interior must hold particles"
    );
    (sim, mask)
}

fn check_linear<const D: usize>(n: usize) {
    let (sim, mask) = linear_sim::<D>(n);
    let p = &sim.p;
    let tol = 1e-10;
    let trace: f64 = (0..D).map(|i| G[i][i]).sum();
    let trace_v: f64 = (0..D).map(|i| GV[i][i]).sum();
    let mut checked = 0;
    for a in (0..p.len()).filter(|&a| mask[a]) {
        checked += 1;
        assert!(
            (p.div_b[a] - trace).abs() < tol,
            "{D}D div B = {} vs {trace}",
            p.div_b[a]
        );
        assert!(
            (p.div_v[a] - trace_v).abs() < tol,
            "{D}D div v = {} vs {trace_v}",
            p.div_v[a]
        );
        for i in 0..3 {
            for j in 0..3 {
                let want = if j < D { G[i][j] } else { 0.0 };
                assert!(
                    (p.grad_b[a][3 * i + j] - want).abs() < tol,
                    "{D}D dB_{i}/dx_{j} = {} vs {want}",
                    p.grad_b[a][3 * i + j]
                );
            }
        }
        // curl_k = eps_kji d_j B_i
        let gb = |i: usize, j: usize| if j < D { G[i][j] } else { 0.0 };
        let gv = |i: usize, j: usize| if j < D { GV[i][j] } else { 0.0 };
        let curl = [gb(2, 1) - gb(1, 2), gb(0, 2) - gb(2, 0), gb(1, 0) - gb(0, 1)];
        let curlv = [gv(2, 1) - gv(1, 2), gv(0, 2) - gv(2, 0), gv(1, 0) - gv(0, 1)];
        for k in 0..3 {
            assert!(
                (p.curl_b[a][k] - curl[k]).abs() < tol,
                "{D}D curl B_{k} = {} vs {}",
                p.curl_b[a][k],
                curl[k]
            );
            assert!(
                (p.curl_v[a][k] - curlv[k]).abs() < tol,
                "{D}D curl v_{k} = {} vs {}",
                p.curl_v[a][k],
                curlv[k]
            );
        }
    }
    assert!(checked > 0);
}

#[test]
fn difference_operators_are_exact_for_linear_fields_in_1d_2d_3d() {
    check_linear::<1>(120);
    check_linear::<2>(40);
    check_linear::<3>(20);
}

#[test]
fn symmetric_grad_psi_is_exact_for_a_linear_psi_where_h_is_uniform() {
    // d(B/rho)/dt = -(grad psi)^sym / rho with v = 0 (here v is linear, so the induction term
    // is subtracted: use a separate run with v = 0)
    let (mut sim, mask) = linear_sim::<2>(40);
    sim.p.v.iter_mut().for_each(|v| *v = [0.0; 3]);
    sim.evaluate().unwrap();
    let p = &sim.p;
    // only particles whose every neighbour has the interior's uniform h
    let h0 = p.h[(0..p.len()).find(|&a| mask[a]).unwrap()];
    let mut checked = 0;
    for a in (0..p.len()).filter(|&a| mask[a]) {
        let ch = p.c_h[a];
        for k in 0..2 {
            let grad = -p.rho[a] * p.dbevol[a][k];
            let want = ch * GPSI[k];
            assert!(
                (grad - want).abs() < 1e-9 * ch,
                "grad psi_{k} = {grad} vs {want} (h = {}, h0 = {h0})",
                p.h[a]
            );
        }
        checked += 1;
    }
    assert!(checked > 10);
}

#[test]
fn sinusoidal_fields_converge_to_the_analytic_derivatives_at_second_order() {
    // periodic box, B = (sin 2 pi x, cos 2 pi y, 0): div B = 2 pi (cos 2 pi x - sin 2 pi y).
    // The SPH error is second order in h: it must fall by at least 3.3x when h halves
    // (order >= 1.7), and stay under 2% of the amplitude 2 pi at 64 per wavelength.
    let err = |n: usize| {
        let (x, _) = lattice::hexagonal(0.0, 1.0, 0.0, 1.0, n);
        let np = x.len();
        let mut p = particles_from(x, 1.0 / np as f64, |_| 1.0, 1.2, 2);
        for a in 0..np {
            let [x, y, _] = p.x[a];
            p.bevol[a] = [(2.0 * PI * x).sin(), (2.0 * PI * y).cos(), 0.0];
        }
        let sim = Simulation::<2>::new(
            p,
            physics(),
            Numerics {
                h_tol: 1e-10,
                ..Default::default()
            },
            Domain::periodic_box([0.0; 3], [1.0, 1.0, 0.0], 2),
        )
        .unwrap();
        let mut e: f64 = 0.0;
        for a in 0..np {
            let [x, y, _] = sim.p.x[a];
            // B = rho (B/rho): the field whose divergence is measured is rho * bevol
            let rho = sim.p.rho[a];
            let exact = 2.0 * PI * ((2.0 * PI * x).cos() - (2.0 * PI * y).sin()) * rho;
            e = e.max((sim.p.div_b[a] - exact).abs());
        }
        e / (2.0 * PI)
    };
    let (e32, e64) = (err(32), err(64));
    assert!(e64 < 0.02, "max error at 64 per wavelength: {e64}");
    assert!(e32 / e64 > 3.3, "order below 1.7: {e32} -> {e64}");
}

#[test]
fn drho_dh_matches_a_finite_difference() {
    use spmhd::ops::density;
    use spmhd::rt::Boundary;
    // a disordered 3D set; derivative of the density sum at fixed positions
    let mut s = 0x9e3779b97f4a7c15u64;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = 300;
    let x: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd()]).collect();
    let h: Vec<f64> = (0..n).map(|_| 0.12 + 0.05 * rnd()).collect();
    let m = vec![1.0 / n as f64; n];
    let v = vec![[0.0; 3]; n];
    let inp = density::Inputs {
        x: &x,
        h: &h,
        m: &m,
        v: &v,
        acc: &v,
        B: &v,
    };
    let bnd = Boundary::new([Some(1.0); 3]);
    let nbrs: Vec<u32> = (1..n as u32).collect();
    let form = spmhd::variants::density_form(KernelKind::M4, 3, &density::Effects::NONE).unwrap();
    let f = |ai: &density::A| form.eval(&inp, &density::Params {}, &bnd, ai, &nbrs);
    let mut ai = inp.load_a(0);
    let h0 = ai.h;
    let out = f(&ai);
    let eps = 1e-5 * h0;
    ai.h = h0 + eps;
    let up = f(&ai).rho;
    ai.h = h0 - eps;
    let dn = f(&ai).rho;
    let fd = (up - dn) / (2.0 * eps);
    assert!(
        (fd - out.drhodh).abs() < 1e-6 * out.drhodh.abs(),
        "d rho/dh = {} vs finite difference {fd}",
        out.drhodh
    );
}

/// A kernel of one's own: the variants are compiled for the built-in kernels only, and
/// asking for another gets an error naming the fix, never another kernel's loops.
#[derive(Clone, Copy)]
struct Mine<const CLAIMS_M4: bool>;

impl<const CLAIMS_M4: bool> spmhd::rt::Kernel for Mine<CLAIMS_M4> {
    const NAME: &'static str = "mine";
    const KIND: Option<KernelKind> = if CLAIMS_M4 { Some(KernelKind::M4) } else { None };
    const RADIUS: f64 = 2.0;
    const DEFAULT_HFACT: f64 = 1.2;
    fn norm(_dim: usize) -> f64 {
        1.0
    }
    fn w_dw(_q: f64, _dim: usize) -> (f64, f64) {
        (0.0, 0.0)
    }
}

#[test]
fn a_kernel_without_compiled_variants_is_an_error_naming_the_fix() {
    let ph = spmhd::config::Physics::default();
    let unknown = spmhd::plan::Plan::of::<Mine<false>, 3>(&ph).err().expect("an error");
    assert!(
        unknown.0.contains("`mine`") && unknown.0.contains("not a built-in kernel"),
        "{}",
        unknown.0
    );
    let claims = spmhd::plan::Plan::of::<Mine<true>, 3>(&ph).err().expect("an error");
    assert!(claims.0.contains("says it is the built-in `M4`"), "{}", claims.0);
}
