//! Self-gravity against its oracles: the tree against direct summation on a uniform and on a
//! clustered sphere, open and periodic; the Ewald correction against the periodic lattice's
//! symmetries; and the softening against the M4 kernel's closed form (Price & Monaghan
//! 2007, appendix) and against Poisson's equation for M6.
use spmhd::gravity::{add_accelerations, ewald::Ewald, softening::Softening, Method};
use spmhd::kernels::{M4, M6};
use spmhd::particles::Particles;
use spmhd::rt::{Boundary, Kernel, NeighbourList};

#[path = "../../solver/tests/support/mod.rs"]
mod support;
use support::Rng;

/// A point in the unit ball at radius r(u) for a uniform u.
fn in_ball(rng: &mut Rng, radius: impl Fn(f64) -> f64) -> [f64; 3] {
    let r = radius(rng.uniform());
    let z = 2.0 * rng.uniform() - 1.0;
    let phi = 2.0 * std::f64::consts::PI * rng.uniform();
    let s = (1.0 - z * z).sqrt();
    [r * s * phi.cos(), r * s * phi.sin(), r * z]
}

fn sphere(n: usize, radius: impl Fn(f64) -> f64) -> Particles {
    let mut rng = Rng::new(1);
    let x: Vec<_> = (0..n).map(|_| in_ball(&mut rng, &radius)).collect();
    let mut p = Particles::new(x, vec![1.0 / n as f64; n], vec![0.02; n]);
    p.rho.iter_mut().for_each(|r| *r = 1.0);
    p.omega.iter_mut().for_each(|o| *o = 1.0);
    p
}

/// Every pair within 2 max(h_a, h_b) (M4's support), by brute force.
fn neighbours(p: &Particles, bnd: &Boundary) -> NeighbourList {
    let lists: Vec<Vec<u32>> = (0..p.len())
        .map(|a| {
            (0..p.len())
                .filter(|&b| b != a && bnd.r2::<3>(&p.x[a], &p.x[b]).sqrt() < 2.0 * p.h[a].max(p.h[b]))
                .map(|b| b as u32)
                .collect()
        })
        .collect();
    NeighbourList::from_lists(&lists)
}

/// The accelerations by `method`, with the softening and grad-h terms from the neighbours.
fn accelerations(p: &Particles, bnd: &Boundary, method: Method) -> (Vec<[f64; 3]>, f64) {
    let mut q = p.clone();
    add_accelerations::<M4>(&mut q, bnd, &neighbours(p, bnd), method, None);
    let e_pot = 0.5 * q.m.iter().zip(&q.phi).map(|(m, f)| m * f).sum::<f64>();
    (q.dvdt, e_pot)
}

/// The median and the 99th percentile of |a_tree - a_direct| / |a_direct|, |sum m a_tree| /
/// sum m |a_tree|, and the relative error of the tree's potential energy.
fn errors(p: &Particles, bnd: &Boundary, theta: f64) -> (f64, f64, f64, f64) {
    let (exact, e_exact) = accelerations(p, bnd, Method::Direct);
    let (tree, e_tree) = accelerations(p, bnd, Method::Tree { theta });
    let net: Vec<f64> = (0..3)
        .map(|k| p.m.iter().zip(&tree).map(|(m, a)| m * a[k]).sum())
        .collect();
    let scale: f64 =
        p.m.iter()
            .zip(&tree)
            .map(|(m, a)| m * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
            .sum();
    let momentum = (net[0] * net[0] + net[1] * net[1] + net[2] * net[2]).sqrt() / scale;
    let mut e: Vec<f64> = exact
        .iter()
        .zip(&tree)
        .map(|(a, b)| {
            let d = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
            d / (0..3).map(|k| a[k] * a[k]).sum::<f64>().sqrt()
        })
        .collect();
    e.sort_by(f64::total_cmp);
    (
        e[e.len() / 2],
        e[e.len() * 99 / 100],
        momentum,
        (e_tree / e_exact - 1.0).abs(),
    )
}

#[test]
fn tree_force_matches_direct_summation_and_improves_as_the_opening_angle_falls() {
    let uniform = sphere(4000, |u| u.cbrt());
    // a Plummer sphere (scale radius 0.1), cut at 1: clustered, a 10^3 range of density
    let plummer = sphere(4000, |u| {
        let m = 0.99 * u;
        0.1 / (m.powf(-2.0 / 3.0) - 1.0).sqrt()
    });
    // the uniform sphere again in a periodic box of side 2.5 (shifted into [0, 2.5)^3): the
    // Ewald images
    let mut periodic = uniform.clone();
    periodic.x.iter_mut().for_each(|x| *x = x.map(|c| c + 1.25));
    let open = Boundary::open();
    let boxed = Boundary::new([Some(2.5); 3]);
    for (name, p, bnd, bounds) in [
        // the default opening angle 0.5 (config::Gravity), measured: median, 99th percentile,
        // net force (over sum m|a|), potential energy; bounds 1.5x the measured value (the
        // uniform sphere's E_pot: the larger of theta 0.5's and 0.3's; periodic, the Ewald
        // expansion about the leaf's centre leaves out its tidal second-order term)
        ("uniform", &uniform, &open, MEASURED_UNIFORM),
        ("Plummer", &plummer, &open, MEASURED_PLUMMER),
        ("periodic", &periodic, &boxed, MEASURED_PERIODIC),
    ] {
        let by_theta: Vec<(f64, (f64, f64, f64, f64))> =
            [0.8, 0.5, 0.3].iter().map(|&t| (t, errors(p, bnd, t))).collect();
        eprintln!("{name}: (theta, (median, 99th percentile, net force, E_pot)) {by_theta:?}");
        let (_, (median, p99, net, e_pot)) = by_theta[1];
        let [bm, b99, bnet, bpot] = bounds.map(|b| 1.5 * b);
        assert!(
            median < bm && p99 < b99 && net < bnet && e_pot < bpot,
            "{name}: theta 0.5 median {median:.2e}, 99% {p99:.2e}, net force {net:.2e}, E_pot {e_pot:.2e}"
        );
        for w in by_theta.windows(2) {
            assert!(
                w[1].1 .0 < 0.7 * w[0].1 .0,
                "{name}: the median error does not fall: {by_theta:?}"
            );
        }
    }
}

const MEASURED_UNIFORM: [f64; 4] = [1.01e-3, 8.8e-3, 2.7e-5, 9.4e-6];
const MEASURED_PLUMMER: [f64; 4] = [3.0e-4, 2.1e-3, 6.1e-6, 7.3e-6];
const MEASURED_PERIODIC: [f64; 4] = [2.4e-3, 1.38e-2, 1.04e-4, 1.23e-3];

/// The periodic force of a unit mass (nearest image plus the Ewald correction).
fn periodic_force(e: &Ewald, x: [f64; 3]) -> [f64; 3] {
    let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    let c = e.correction(x).0;
    [0, 1, 2].map(|k| c[k] - x[k] / (r * r * r))
}

#[test]
fn ewald_correction_has_the_periodic_lattices_symmetries() {
    let l = 2.0;
    let e = Ewald::new([l; 3]);
    // half a box away along an axis, the images pull equally both ways: zero force (the
    // nearest image alone would give 1/(L/2)^2 = 1)
    let f = periodic_force(&e, [0.5 * l, 0.0, 0.0]);
    assert!(f.iter().all(|c| c.abs() < 1e-4), "force at L/2: {f:?}");
    // and at the cube's centre of images (L/2, L/2, L/2)
    let f = periodic_force(&e, [0.5 * l; 3]);
    assert!(f.iter().all(|c| c.abs() < 1e-4), "force at the corner: {f:?}");
    // near the mass, the correction is the neutralising background's pull outwards,
    // (4 pi / 3V) x for a cube (the images' quadrupole vanishes by cubic symmetry)
    let x = [0.01, 0.02, -0.015];
    let c = e.correction(x).0;
    let v = l * l * l;
    for k in 0..3 {
        let expected = 4.0 * std::f64::consts::PI / (3.0 * v) * x[k];
        eprintln!(
            "Ewald near the mass, component {k}: {:.2e} relative",
            (c[k] - expected).abs() / expected.abs()
        );
        // the table's trilinear interpolation: measured 7.6e-4, 1.5e-3, 1.1e-3
        assert!(
            (c[k] - expected).abs() < 3e-3 * expected.abs(),
            "correction {c:?} near the mass"
        );
    }
    // odd in each component, so a pair's correction is antisymmetric
    let y = [0.3, -0.7, 0.45];
    let (a, b) = (e.correction(y).0, e.correction(y.map(|c| -c)).0);
    assert!((0..3).all(|k| a[k] == -b[k]));
}

/// Price & Monaghan (2007) eq. A1-A2 for the M4 kernel (support 2h): the force
/// d phi/dr h^2 and the potential -phi h.
fn m4_closed_form(q: f64) -> (f64, f64) {
    if q < 1.0 {
        (
            q * (4.0 / 3.0 - 1.2 * q * q + 0.5 * q * q * q),
            -(2.0 / 3.0 * q * q - 0.3 * q.powi(4) + 0.1 * q.powi(5) - 1.4),
        )
    } else if q < 2.0 {
        (
            q * (8.0 / 3.0 - 3.0 * q + 1.2 * q * q - q * q * q / 6.0) - 1.0 / (15.0 * q * q),
            -(4.0 / 3.0 * q * q - q * q * q + 0.3 * q.powi(4) - q.powi(5) / 30.0 - 1.6 + 1.0 / (15.0 * q)),
        )
    } else {
        (1.0 / (q * q), 1.0 / q)
    }
}

#[test]
fn m4_softening_matches_its_closed_form() {
    let s = Softening::of::<M4>();
    let mut worst: f64 = 0.0;
    for i in 0..=2500 {
        let q = i as f64 * 1e-3;
        let (f, g) = s.f_g(q);
        let (fe, ge) = m4_closed_form(q);
        worst = worst.max((f - fe).abs()).max((g - ge).abs());
    }
    eprintln!("M4 softening against its closed form: {worst:.2e}");
    // the table's cubic Hermite interpolation at 1024 points per unit q: measured 2.9e-14
    assert!(worst < 1e-11, "M4 softening off its closed form by {worst:.2e}");
    // and the pair's potential and force at 3 h equal the point mass's
    let (dphidr, minus_phi, dphidh) = s.pair(3.0, 1.0);
    assert_eq!((dphidr, minus_phi, dphidh), (1.0 / 9.0, 1.0 / 3.0, 0.0));
}

#[test]
fn m6_softening_satisfies_poisson_at_the_centre() {
    // phi(0) = -4 pi int_0^R W(s) s ds for a unit mass at h = 1: an integral the table's
    // construction (the enclosed mass, then the force integrated inwards) does not use
    let s = Softening::of::<M6>();
    let n = 300_000;
    let dr = M6::RADIUS / n as f64;
    let integral: f64 = (0..n)
        .map(|i| {
            let r = (i as f64 + 0.5) * dr;
            M6::norm(3) * M6::w_dw(r, 3).0 * r * dr
        })
        .sum();
    let g0 = 4.0 * std::f64::consts::PI * integral;
    let (_, g) = s.f_g(0.0);
    eprintln!("M6 g(0) against Poisson: {:.2e} relative", (g - g0).abs() / g0);
    // midpoint rule at 3e5 intervals: measured 8.0e-12; bound 1e-9 relative
    assert!((g - g0).abs() < 1e-9 * g0, "M6: g(0) {g} against Poisson's {g0}");
    // the M4 closed form gives g(0) = 7/5
    assert!((Softening::of::<M4>().f_g(0.0).1 - 1.4).abs() < 1e-12);
}
