//! Self-gravity in 3D (SPEC.md 2.1's gravity term), G = 1 in code units: each particle's mass
//! is smoothed by the SPH kernel at its own h (`softening`), with the grad-h terms of Price &
//! Monaghan (2007) so that energy is conserved as h adapts.
//!
//! The octree (`tree`) sums point masses: a leaf's members walk it together, and a node is
//! taken whole, as its monopole and quadrupole, when its radius about its centre of mass is
//! below theta times its distance from the leaf's bounding sphere; other leaves are summed
//! pair by pair. The neighbour list then turns the pairs within either kernel's support into
//! softened ones (softened minus point mass) and adds the grad-h terms. A periodic box adds
//! the other images by Ewald summation (`ewald`), so the force is the infinite lattice's with
//! a uniform neutralising background; Phantom uses the nearest image alone. `Method::Direct`
//! sums every pair softened: the tests' oracle.
//!
//! The gravity is not a neighbour-loop operator of the DSL: its long range is a tree walk,
//! and its short range needs the softening kernel, which the DSL does not have.
pub mod ewald;
pub mod softening;
pub mod tree;

use crate::particles::Particles;
use crate::rt::{Boundary, Kernel, NeighbourList};
use ewald::Ewald;
use rayon::prelude::*;
use softening::Softening;
use tree::{multipole, separation, Tree};

/// How the long range is summed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// the octree, with this opening angle
    Tree { theta: f64 },
    /// every pair (O(N^2))
    Direct,
}

/// What one evaluation did, for the cost report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// pairs summed directly, nodes taken as multipoles
    pub pairs: u64,
    pub nodes: u64,
}

/// One particle's sums: acceleration and potential per unit G, and sum_b m_b d phi_ab(h_a)/dh_a.
#[derive(Clone, Copy, Default)]
struct Sums {
    acc: [f64; 3],
    phi: f64,
    dphidh: f64,
    pairs: u64,
    nodes: u64,
}

/// Adds the gravitational acceleration to `p.dvdt` and sets `p.phi` (the potential per unit
/// mass, self term included, so that E_pot = 1/2 sum m phi) and `p.zeta` (the grad-h term's
/// zeta/Omega). Needs this evaluation's rho, omega and the neighbour list `nl` (every pair
/// within R max(h_a, h_b)), for the grad-h terms. With `active` (individual time steps: the
/// particles due, in increasing order) only those are evaluated; the others' masses still
/// attract, and their zeta is that of their last evaluation.
pub fn add_accelerations<K: Kernel>(
    p: &mut Particles,
    bnd: &Boundary,
    nl: &NeighbourList,
    method: Method,
    active: Option<&[u32]>,
) -> Stats {
    let soft = Softening::of::<K>();
    let n = p.len();
    let all: Vec<u32>;
    let targets = match active {
        Some(a) => a,
        None => {
            all = (0..n as u32).collect();
            &all
        }
    };
    let table = (bnd.period.iter().all(|&l| l > 0.0)).then(|| ewald::for_box(bnd.period));
    let ewald = table.as_deref();
    // the sums of the targets, in their order
    let sums: Vec<Sums> = match method {
        Method::Tree { theta } => {
            let tree = Tree::build(&p.x, &p.m, &p.h);
            let mut due = vec![active.is_none(); n];
            targets.iter().for_each(|&a| due[a as usize] = true);
            // each leaf with a particle due, and its members due (one flat list, a range a
            // leaf): they walk the tree together
            let (mut members, mut leaves) = (Vec::with_capacity(targets.len()), Vec::new());
            for (i, nd) in tree.nodes.iter().enumerate().filter(|(_, nd)| nd.leaf) {
                let first = members.len();
                members.extend(
                    tree.order[nd.start as usize..nd.end as usize]
                        .iter()
                        .filter(|&&a| due[a as usize]),
                );
                if members.len() > first {
                    leaves.push((i, first..members.len()));
                }
            }
            let by_leaf: Vec<Vec<Sums>> = leaves
                .par_iter()
                .with_min_len(16)
                .map(|(l, r)| walk_leaf(&tree, *l, &members[r.clone()], p, bnd, ewald, theta))
                .collect();
            let mut long = vec![Sums::default(); n];
            for ((_, r), s) in leaves.iter().zip(by_leaf) {
                for (&a, s) in members[r.clone()].iter().zip(s) {
                    long[a as usize] = s;
                }
            }
            // the tree's point masses made softened: the neighbours within either kernel
            targets
                .par_iter()
                .with_min_len(256)
                .map(|&a| {
                    let (mut s, c) = (long[a as usize], softening_correction(p, bnd, &soft, nl, a as usize));
                    for k in 0..3 {
                        s.acc[k] += c.acc[k];
                    }
                    s.phi += c.phi;
                    s.dphidh = c.dphidh;
                    s
                })
                .collect()
        }
        Method::Direct => targets
            .par_iter()
            .with_min_len(64)
            .map(|&a| direct(p, bnd, ewald, &soft, a as usize))
            .collect(),
    };
    // zeta_a = (dh/drho)_a sum_b m_b d phi_ab(h_a)/dh_a, with h ~ rho^(-1/3)
    p.zeta.resize(n, 0.0);
    for (&a, s) in targets.iter().zip(&sums) {
        let a = a as usize;
        p.zeta[a] = -p.h[a] / (3.0 * p.rho[a]) * s.dphidh / p.omega[a];
    }
    let zeta_over_omega = &p.zeta;
    let r = K::RADIUS;
    let grad_h: Vec<[f64; 3]> = targets
        .par_iter()
        .with_min_len(256)
        .map(|&a| {
            let a = a as usize;
            // -1/2 sum_b m_b [zeta_a/Omega_a grad_a W_ab(h_a) + zeta_b/Omega_b grad_a W_ab(h_b)]
            let mut acc = [0.0; 3];
            for &b in nl.of(a) {
                let b = b as usize;
                let d = separation(bnd, &p.x[a], &p.x[b]);
                let rr = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if rr == 0.0 || rr >= r * p.h[a].max(p.h[b]) {
                    continue;
                }
                let dw = |h: f64| K::norm(3) / (h * h * h * h) * K::w_dw(rr / h, 3).1;
                let s = 0.5 * p.m[b] * (zeta_over_omega[a] * dw(p.h[a]) + zeta_over_omega[b] * dw(p.h[b])) / rr;
                for k in 0..3 {
                    acc[k] -= s * d[k];
                }
            }
            acc
        })
        .collect();
    let mut stats = Stats::default();
    for ((&a, s), g) in targets.iter().zip(&sums).zip(&grad_h) {
        let a = a as usize;
        for k in 0..3 {
            p.dvdt[a][k] += s.acc[k] + g[k];
        }
        p.phi[a] = s.phi;
        stats.pairs += s.pairs;
        stats.nodes += s.nodes;
    }
    stats
}

/// One direct pair b of particle a, added to its sums.
#[inline(always)]
fn pair(p: &Particles, bnd: &Boundary, soft: &Softening, a: usize, b: usize, s: &mut Sums) {
    let d = separation(bnd, &p.x[a], &p.x[b]);
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let mb = p.m[b];
    s.pairs += 1;
    let (fa, ga, dha) = soft.pair(r, p.h[a]);
    let (fb, gb, _) = soft.pair(r, p.h[b]);
    if r > 0.0 {
        // the force symmetrised in h_a and h_b, so that it is antisymmetric
        let f = 0.5 * mb * (fa + fb) / r;
        for k in 0..3 {
            s.acc[k] -= f * d[k];
        }
    }
    s.phi -= 0.5 * mb * (ga + gb);
    s.dphidh += mb * dha;
}

/// A point mass m at separation d (the tree's direct pairs; a coincident pair adds nothing,
/// as the softened force at r = 0 is zero).
#[inline(always)]
fn point_mass(m: f64, d: [f64; 3], s: &mut Sums) {
    let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    s.pairs += 1;
    if r2 > 0.0 {
        let ir = 1.0 / r2.sqrt();
        let f = m * ir * ir * ir;
        for k in 0..3 {
            s.acc[k] -= f * d[k];
        }
        s.phi -= m * ir;
    }
}

/// What turns the point masses within either kernel's support of a into softened ones
/// (softened minus Newtonian, both terms of the pair), with the self term and
/// sum_b m_b d phi_ab(h_a)/dh_a. Beyond both supports the two agree and the pair is skipped.
fn softening_correction(p: &Particles, bnd: &Boundary, soft: &Softening, nl: &NeighbourList, a: usize) -> Sums {
    let mut s = Sums::default();
    self_term(p, soft, a, &mut s);
    let reach = soft.radius();
    for &b in nl.of(a) {
        let b = b as usize;
        let d = separation(bnd, &p.x[a], &p.x[b]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let lim = reach * p.h[a].max(p.h[b]);
        if r2 >= lim * lim || b == a {
            continue;
        }
        let r = r2.sqrt();
        let (fa, ga, dha) = soft.pair(r, p.h[a]);
        let (fb, gb, _) = soft.pair(r, p.h[b]);
        let mb = p.m[b];
        if r > 0.0 {
            let ir = 1.0 / r;
            let f = mb * (0.5 * (fa + fb) - ir * ir) * ir;
            for k in 0..3 {
                s.acc[k] -= f * d[k];
            }
            s.phi -= mb * (0.5 * (ga + gb) - ir);
        } else {
            s.phi -= mb * 0.5 * (ga + gb);
        }
        s.dphidh += mb * dha;
    }
    s
}

/// The other periodic images of a mass m at separation d (none in an open box).
#[inline(always)]
fn images(ewald: Option<&Ewald>, m: f64, d: [f64; 3], s: &mut Sums) {
    if let Some(e) = ewald {
        let (acc, pot) = e.correction(d);
        for k in 0..3 {
            s.acc[k] += m * acc[k];
        }
        s.phi += m * pot;
    }
}

/// The self term: phi_aa = -g(0)/h_a, d phi_aa/dh_a = g(0)/h_a^2.
fn self_term(p: &Particles, soft: &Softening, a: usize, s: &mut Sums) {
    let (_, g0, dh0) = soft.pair(0.0, p.h[a]);
    s.phi -= p.m[a] * g0;
    s.dphidh += p.m[a] * dh0;
}

/// The sums of `members`, some or all of leaf `leaf`'s particles (a group walk: each node is
/// tested once for the leaf, against the leaf's bounding sphere, and then taken whole or
/// opened for all the members).
/// Separations are the node's nearest image to the leaf's centre plus the member's offset
/// from it (a leaf is one cell of the box, so its members need no wrapping among
/// themselves); a periodic box adds the other images by the Ewald correction, expanded to
/// first order about the leaf's centre (the expansion about the node's centre of mass has no
/// first-order term).
fn walk_leaf(
    tree: &Tree,
    leaf: usize,
    members: &[u32],
    p: &Particles,
    bnd: &Boundary,
    ewald: Option<&Ewald>,
    theta: f64,
) -> Vec<Sums> {
    let g = &tree.nodes[leaf];
    let mut sums = vec![Sums::default(); members.len()];
    let offsets: Vec<[f64; 3]> = members
        .iter()
        .map(|&a| {
            let x = &p.x[a as usize];
            [x[0] - g.com[0], x[1] - g.com[1], x[2] - g.com[2]]
        })
        .collect();
    let mut i = 0;
    while i < tree.nodes.len() {
        let nd = &tree.nodes[i];
        let d = separation(bnd, &g.com, &nd.com);
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let gap = r - g.rmax;
        // taken whole when small enough as seen from every member
        let whole = nd.rmax < theta * gap;
        if !(whole || nd.leaf) {
            i += 1;
            continue;
        }
        let images = ewald.map(|e| e.expansion(d));
        for ((s, &a), o) in sums.iter_mut().zip(members).zip(&offsets) {
            let da = [d[0] + o[0], d[1] + o[1], d[2] + o[2]];
            if whole {
                let ra = (da[0] * da[0] + da[1] * da[1] + da[2] * da[2]).sqrt();
                let (acc, phi) = multipole(nd, da, ra);
                for k in 0..3 {
                    s.acc[k] += acc[k];
                }
                s.phi += phi;
                s.nodes += 1;
            } else {
                for &b in &tree.order[nd.start as usize..nd.end as usize] {
                    if b != a {
                        let xb = &p.x[b as usize];
                        let db = [
                            da[0] - (xb[0] - nd.com[0]),
                            da[1] - (xb[1] - nd.com[1]),
                            da[2] - (xb[2] - nd.com[2]),
                        ];
                        point_mass(p.m[b as usize], db, s);
                    }
                }
            }
            if let (Some((acc, jac, pot)), Some(e)) = (&images, ewald) {
                for c in 0..3 {
                    s.acc[c] += nd.mass * (acc[c] + jac[3 * c] * o[0] + jac[3 * c + 1] * o[1] + jac[3 * c + 2] * o[2]);
                }
                // and the second-order terms' isotropic parts, in the member's offset and the
                // node's spread (the correction's Laplacian is -4 pi / V, the background's)
                let o2 = o[0] * o[0] + o[1] * o[1] + o[2] * o[2];
                s.phi += nd.mass * (pot - acc[0] * o[0] - acc[1] * o[1] - acc[2] * o[2])
                    + e.laplacian() / 6.0 * (nd.second_moment + nd.mass * o2);
            }
        }
        i = nd.next as usize;
    }
    sums
}

fn direct(p: &Particles, bnd: &Boundary, ewald: Option<&Ewald>, soft: &Softening, a: usize) -> Sums {
    let mut s = Sums::default();
    self_term(p, soft, a, &mut s);
    for b in 0..p.len() {
        if b != a {
            pair(p, bnd, soft, a, b, &mut s);
            images(ewald, p.m[b], separation(bnd, &p.x[a], &p.x[b]), &mut s);
        }
    }
    s
}
