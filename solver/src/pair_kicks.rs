//! The kicks of pairs whose partners step on different levels (individual time steps,
//! `crate::blocks`): a pair's two partners get equal and opposite impulses, so momentum is
//! conserved to round-off, and the pair's heating goes with them.
//!
//! A pair is due whenever one of its partners is, and each time it gets the pair force
//! times one weight, the same for both partners: the mean of the partners' own kick weights
//! there (a particle's half kicks at its step's ends; none for a partner not due). A
//! particle's own weights add up to the time it has stepped (a woken particle's second half
//! kick is its step less the first, `Blocks::closing_half_ticks`), so a pair's add up to the
//! time it has been in range. On one level this is the global step's kick. Across levels,
//! the fast partner gives the slow one half of its mid-step kicks, and the slow partner's
//! kicks at its step's ends are shared the same way, which changes each partner's kicks by
//! half their difference; it keeps the error of the Brio-Wu shock tube within 0.7% of
//! global steps' at 281-1124 particles, where the faster partner's schedule alone (every
//! kick of the pair at the fast partner's ticks) errs by up to 3% more.
//!
//! A particle due gets its own weight times its whole rate, as in a global step
//! (`crate::integrate`), and here the difference for the partners whose pair weight is
//! another; a neighbour not due gets its pairs' share. The forces are the force loop's
//! (`plan.force`), evaluated again for those partners with the inputs of the evaluation the
//! rates came from.
use crate::derivs::force_params;
use crate::ops::force;
use crate::rt::{Boundary, NeighbourList};
use rayon::prelude::*;

/// What a pass of pair kicks evaluates forces with.
pub struct PairForces<'a> {
    pub form: &'a force::Form,
    pub inputs: force::Inputs<'a>,
    pub params: force::Params,
    pub bnd: &'a Boundary,
    pub nl: &'a NeighbourList,
}

impl<'a> PairForces<'a> {
    pub fn new(
        form: &'a force::Form,
        inputs: force::Inputs<'a>,
        physics: &crate::config::Physics,
        bnd: &'a Boundary,
        nl: &'a NeighbourList,
    ) -> Self {
        PairForces {
            form,
            inputs,
            params: force_params(physics),
            bnd,
            nl,
        }
    }
}

/// A pair kick's change of velocity and u, `[v_x, v_y, v_z, u]`, or their rates.
pub type Kick = [f64; 4];

/// The velocity and u changes of the pair kicks at a tick where the particles `due` are,
/// whose own kick weights there are `own(a)` half ticks: for each particle due, those beyond
/// its own weight times its rates; for each neighbour not due, those of its pairs with the
/// particles due. `span` turns quarter ticks into time (`Blocks::quarter_ticks`). Returns
/// (particle, the change, the rates of the pairs whose weight is not the particle's own),
/// in increasing particle order.
pub fn pair_kicks(
    f: &PairForces<'_>,
    due: &[bool],
    own: impl Fn(usize) -> i64 + Sync,
    span: impl Fn(i64) -> f64 + Sync,
) -> Vec<(u32, Kick, Kick)> {
    // weights in quarter ticks: a pair's is the sum of its partners' half ticks
    let own_of = |a: usize| if due[a] { own(a) } else { 0 };
    let n = due.len();
    if f.nl.len() != n {
        return Vec::new();
    }
    // the neighbours not due of the particles due (the list holds every pair both ways)
    let mut receives = vec![false; n];
    let listed: Vec<u32> = (0..n as u32)
        .into_par_iter()
        .with_min_len(1024)
        .filter(|&a| due[a as usize])
        .flat_map_iter(|a| f.nl.of(a as usize).iter().copied().filter(|&b| !due[b as usize]))
        .collect();
    listed.into_iter().for_each(|b| receives[b as usize] = true);
    (0..n as u32)
        .into_par_iter()
        .with_min_len(64)
        .filter_map(|a| {
            let ai = a as usize;
            let base = if due[ai] {
                2 * own_of(ai)
            } else if receives[ai] {
                0
            } else {
                return None;
            };
            // the partners whose pair weight is not `base`, by weight (in list order
            // within one: a stable sort)
            let mut partners: Vec<(i64, u32)> =
                f.nl.of(ai)
                    .iter()
                    .filter(|&&b| b != a && (due[ai] || due[b as usize]))
                    .map(|&b| (own_of(ai) + own_of(b as usize), b))
                    .filter(|&(k, _)| k != base)
                    .collect();
            if partners.is_empty() {
                return None;
            }
            partners.sort_by_key(|&(k, _)| k);
            let load = f.inputs.load_a(ai);
            let base_w = span(base);
            let (mut dv, mut rate): (Kick, Kick) = ([0.0; 4], [0.0; 4]);
            let mut group: Vec<u32> = Vec::new();
            for (i, &(k, b)) in partners.iter().enumerate() {
                group.push(b);
                if partners.get(i + 1).is_some_and(|&(next, _)| next == k) {
                    continue;
                }
                let o = f.form.eval(&f.inputs, &f.params, f.bnd, &load, &group);
                let acc = [o.dvdt[0], o.dvdt[1], o.dvdt[2], o.dudt];
                let w = span(k) - base_w;
                for c in 0..4 {
                    dv[c] += w * acc[c];
                    rate[c] += acc[c];
                }
                group.clear();
            }
            Some((a, dv, rate))
        })
        .collect()
}
