//! The neighbour list kept across steps. It is rebuilt only when `derivs::relative_drift`
//! can no longer show that it holds every pair: a bound on how far each particle's possible
//! neighbours have moved relative to it, not the plain Verlet test's twice the largest
//! displacement. Whatever the test decides, every force evaluation must see every pair
//! within R max(h_a, h_b). Here that is checked step by step against a list built afresh at
//! the evaluation's positions and h, with no margin (the cell list, itself checked against
//! the O(N^2) search in `neighbours::cells`), in a flow where lists are reused. With the
//! bound set to zero (lists kept until h outgrows them) it fails at step 3.
use spmhd::kernels::M4;
use spmhd::neighbours::{CellGrid, PairRule};
use spmhd::rt::Kernel;
use spmhd::setups::problems;

/// Steps, each followed by the check. A step leaves the positions and h of its force
/// evaluation in place (the corrector kicks v, u, B/rho and psi only), so the list the force
/// loop ran on can be compared with the pairs at those positions and h.
const STEPS: usize = 12;

#[test]
fn a_list_kept_across_steps_holds_every_pair_each_force_evaluation_needs() {
    // the resolution of the peers' benchmark: at 32 x 37 the flow changes too much across a
    // list's reach for lists to last two steps
    let mut setup = problems::orszag_tang_2d(128);
    // the lattice jittered by up to 0.2 of its spacing: on the lattice itself pair distances
    // come in shells, none near the list's radius, so a list missing pairs that crossed it
    // would go unseen for many steps
    let dx = 1.0 / 128.0;
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut jitter = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        0.2 * dx * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0
    };
    for x in setup.particles.x.iter_mut() {
        // kept inside the periodic unit box
        x[0] = (x[0] + jitter()).rem_euclid(1.0);
        x[1] = (x[1] + jitter()).rem_euclid(1.0);
    }
    let mut sim = setup.start::<M4, 2>().unwrap();
    let builds0 = sim.ws.list_builds;
    let mut extra = 0usize;
    for step in 1..=STEPS {
        let dt = sim.timestep();
        sim.step(dt).unwrap();
        let (p, bnd) = (&sim.p, &sim.domain.bnd);
        let hmax = p.h.iter().copied().fold(0.0, f64::max);
        let need = CellGrid::<2>::build(&p.x, bnd, sim.domain.lo, M4::RADIUS * hmax).list(
            &p.h,
            M4::RADIUS,
            bnd,
            PairRule::MaxH,
        );
        let have = sim.ws.force_list();
        for a in 0..p.len() {
            // both lists in increasing index: every needed pair is found by a merge
            let held = have.of(a);
            let mut i = 0;
            for &b in need.of(a) {
                while i < held.len() && held[i] < b {
                    i += 1;
                }
                assert!(
                    i < held.len() && held[i] == b,
                    "step {step}: the list of particle {a} lacks {b} (r = {:e}, R max(h) = {:e})",
                    bnd.r2::<2>(&p.x[a], &p.x[b as usize]).sqrt(),
                    M4::RADIUS * p.h[a].max(p.h[b as usize])
                );
            }
            extra += held.len() - need.of(a).len();
        }
    }
    let builds = sim.ws.list_builds - builds0;
    // the check means something only if lists served more than one step
    assert!(
        builds <= STEPS * 2 / 3,
        "{builds} list builds in {STEPS} steps: the lists were hardly reused"
    );
    // and if the lists held candidates beyond R max(h) (the margin)
    assert!(extra > 0, "no candidates beyond R max(h)");
}
