//! The conjugate pairing of SPEC.md 3.2: difference div B with symmetric grad psi (and
//! symmetric div B with difference grad psi) satisfy the discrete identity to round-off with
//! non-uniform h and Omega != 1; difference with difference does not, nor does ndspmhd's
//! pair-averaged difference operator (defined here, outside the solver, in the DSL).
#![allow(clippy::needless_range_loop)] // component loops index several arrays by the same k
use spmhd::config::DivBOperator;
use spmhd::conjugacy::{check, check_cleaning_pair};
use spmhd::derivs::Domain;
use spmhd::kernels::{M4, M6};
use spmhd::particles::Particles;
use spmhd::rt::Kernel;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Disordered particles in the unit box with random B, psi, h (factor 2 spread), rho and
/// Omega (not 1).
fn random_particles<const D: usize>(n_side: usize, seed: u64) -> (Particles, Domain) {
    let mut r = Rng(seed);
    let n = n_side.pow(D as u32);
    let dx = 1.0 / n_side as f64;
    let x: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let mut p = [0.0; 3];
            let mut k = i;
            for d in 0..D {
                p[d] = ((k % n_side) as f64 + 0.5 + 0.6 * (r.next() - 0.5)) * dx;
                k /= n_side;
            }
            p
        })
        .collect();
    let h: Vec<f64> = (0..n).map(|_| 1.2 * dx * (0.7 + 0.7 * r.next())).collect();
    let mut p = Particles::new(x, vec![1.0 / n as f64; n], h);
    for a in 0..n {
        p.rho[a] = 0.6 + 0.8 * r.next();
        p.omega[a] = 0.8 + 0.4 * r.next();
        p.b[a] = [r.next() - 0.5, r.next() - 0.5, r.next() - 0.5];
        p.psi[a] = r.next() - 0.5;
    }
    (p, Domain::periodic_box([0.0; 3], [1.0; 3], D))
}

#[test]
fn difference_div_b_with_symmetric_grad_psi_is_conjugate_to_round_off() {
    // SPEC.md 3.2 unit test: ~1e-14 relative; we allow 1e-12.
    for seed in [1u64, 7, 99] {
        let (p, dom) = random_particles::<3>(8, seed);
        let c = check_cleaning_pair::<M4, 3>(&p, &dom, DivBOperator::Difference);
        assert!(c.holds(1e-12), "3D seed {seed}: relative residual {:e}", c.relative());
        assert!(c.div_term.abs() > 1e-3 * c.scale, "the two terms must be non-trivial");
        let (p, dom) = random_particles::<2>(20, seed);
        let c = check_cleaning_pair::<M6, 2>(&p, &dom, DivBOperator::Difference);
        assert!(c.holds(1e-12), "2D seed {seed}: relative residual {:e}", c.relative());
        let (p, dom) = random_particles::<1>(200, seed);
        let c = check_cleaning_pair::<M4, 1>(&p, &dom, DivBOperator::Difference);
        assert!(c.holds(1e-12), "1D seed {seed}: relative residual {:e}", c.relative());
    }
}

#[test]
fn symmetric_div_b_with_difference_grad_psi_is_conjugate_too() {
    let (p, dom) = random_particles::<2>(20, 3);
    let c = check_cleaning_pair::<M4, 2>(&p, &dom, DivBOperator::Symmetric);
    assert!(c.holds(1e-12), "relative residual {:e}", c.relative());
}

#[test]
fn difference_with_difference_is_not_conjugate() {
    // Price & Monaghan 2005's pairing: the check must fail, by far more than round-off.
    for seed in [1u64, 5] {
        let (p, dom) = random_particles::<2>(20, seed);
        let c = check_cleaning_pair::<M4, 2>(&p, &dom, DivBOperator::NonConjugate);
        assert!(
            !c.holds(1e-6),
            "diff/diff passed the conjugacy check: {:e}",
            c.relative()
        );
    }
}

// ndspmhd's difference div B with the pair-averaged kernel gradient, written in the DSL here,
// outside the solver: conjugate to the symmetric grad psi only when h_a = h_b.
use sphdsl_macros::sph_ops;
sph_ops! {
    fields { x: vecd, h: scalar, m: scalar, B: vec3, rho: scalar, omega: scalar }
    loop averaged_div_b {
        /// (\nabla\cdot B)_a = -\frac{1}{\rho_a}\sum_b m_b (B_a - B_b)\cdot\tfrac12\left[\frac{\nabla_a W_{ab}(h_a)}{\Omega_a} + \frac{\nabla_a W_{ab}(h_b)}{\Omega_b}\right]
        op div_b_avg {
            out div_b: scalar;
            sum div_b += m[b] * dot(B[a] - B[b], 0.5 * (gradW(h[a]) / omega[a] + gradW(h[b]) / omega[b]));
            post div_b = -div_b / rho[a];
        }
    }
}

fn averaged_residual<K: Kernel>(p: &Particles, dom: &Domain) -> f64 {
    use spmhd::neighbours::{CellGrid, PairRule};
    let n = p.len();
    let hmax = p.h.iter().cloned().fold(0.0, f64::max);
    let nl =
        CellGrid::<2>::build(&p.x, &dom.bnd, dom.lo, K::RADIUS * hmax).list(&p.h, K::RADIUS, &dom.bnd, PairRule::MaxH);
    let inp = averaged_div_b::Inputs {
        x: &p.x,
        h: &p.h,
        m: &p.m,
        B: &p.b,
        rho: &p.rho,
        omega: &p.omega,
    };
    let mut out = vec![averaged_div_b::Out::default(); n];
    averaged_div_b::run::<K, 2>(
        &averaged_div_b::Effects {},
        &inp,
        &averaged_div_b::Params {},
        &dom.bnd,
        &nl,
        &mut out,
    )
    .unwrap();
    // the symmetric grad psi from the solver's loop
    let sym = check_cleaning_pair::<K, 2>(p, dom, DivBOperator::Difference);
    let div: Vec<f64> = out.iter().map(|o| o.div_b).collect();
    let zero = vec![[0.0; 3]; n];
    let d = check(&p.m, &p.rho, &p.b, &p.psi, &div, &zero);
    (d.div_term + sym.grad_term).abs() / (d.scale + sym.scale)
}

#[test]
fn pair_averaged_difference_operator_is_conjugate_only_for_uniform_h() {
    let (mut p, dom) = random_particles::<2>(20, 11);
    let varying = averaged_residual::<M4>(&p, &dom);
    assert!(
        varying > 1e-6,
        "with non-uniform h the averaged operator must fail: {varying:e}"
    );
    // uniform h and Omega: the averaged gradient equals grad W(h_a), conjugate again
    let h0 = p.h[0];
    p.h.iter_mut().for_each(|h| *h = h0);
    p.omega.iter_mut().for_each(|o| *o = 1.0);
    let uniform = averaged_residual::<M4>(&p, &dom);
    assert!(uniform < 1e-12, "uniform h: {uniform:e}");
}
