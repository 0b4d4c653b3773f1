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
//! half their difference: the Brio-Wu shock tube's L1 errors stay within 0.8% of global
//! steps' at 281-1124 particles (`tests/tests/individual_steps.rs`).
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
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};

/// What a pass of pair kicks evaluates forces with.
pub struct PairForces<'a> {
    pub form: &'a force::Form,
    pub inputs: force::Inputs<'a>,
    pub params: force::Params,
    pub bnd: &'a Boundary,
    pub nl: &'a NeighbourList,
    /// the kernel's support radius in h: pairs beyond R max(h_a, h_b) exert no force
    pub radius: f64,
}

impl<'a> PairForces<'a> {
    pub fn new(
        form: &'a force::Form,
        inputs: force::Inputs<'a>,
        physics: &crate::config::Physics,
        bnd: &'a Boundary,
        nl: &'a NeighbourList,
        radius: f64,
    ) -> Self {
        PairForces {
            form,
            inputs,
            params: force_params(physics),
            bnd,
            nl,
            radius,
        }
    }
}

/// A pair kick's change of velocity and u, `[v_x, v_y, v_z, u]`, or their rates.
pub type Kick = [f64; 4];

/// What a particle gets from the pair kicks at a tick: the changes at the step's end
/// (`close`) and start (`open`), and the rates of its pairs whose opening weight is not its
/// own (each `[v_x, v_y, v_z, u]`).
#[derive(Clone, Copy, Debug, Default)]
pub struct PairKicks {
    pub close: Kick,
    pub open: Kick,
    pub open_rate: Kick,
}

/// The pair kicks at a tick where the particles `due` end a step and start the next, whose
/// own kick weights there are `close[a]` and `open[a]` half ticks (zero for a particle not
/// due; `close` all zero where the step's end was kicked before): for each particle due,
/// those beyond its own weights times its rates; for each neighbour not due, those of its
/// pairs with the particles due. `close_span` and `open_span` turn quarter ticks into time
/// (`Blocks::quarter_ticks`; a step's end and the next step's start may lie in two blocks).
/// Returns the particles that get any, in increasing order. `f.nl` must be the list of the
/// evaluation the rates came from (`Run::pair_pass` makes sure of it).
pub fn pair_kicks(
    f: &PairForces<'_>,
    due: &[bool],
    close: &[i64],
    open: &[i64],
    close_span: impl Fn(i64) -> f64 + Sync,
    open_span: impl Fn(i64) -> f64 + Sync,
) -> Vec<(u32, PairKicks)> {
    let n = due.len();
    debug_assert!(f.nl.len() == n && close.len() == n && open.len() == n);
    // the neighbours not due of the particles due (the list holds every pair both ways)
    let receives: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    (0..n)
        .into_par_iter()
        .with_min_len(256)
        .filter(|&a| due[a])
        .for_each(|a| {
            for &b in f.nl.of(a) {
                if !due[b as usize] {
                    receives[b as usize].store(true, Relaxed);
                }
            }
        });
    let (x, h, r2max) = (f.inputs.x, f.inputs.h, f.radius * f.radius);
    // a pair's weights in quarter ticks: the sums of its partners' own half ticks
    let key = |a: usize, b: usize| (close[a] + close[b], open[a] + open[b]);
    // each worker's partner and group buffers, kept across its particles
    let buffers = || (Vec::<((i64, i64), u32)>::new(), Vec::<u32>::new());
    (0..n as u32)
        .into_par_iter()
        .with_min_len(64)
        .map_init(buffers, |(partners, group), a| {
            let ai = a as usize;
            let base = if due[ai] {
                key(ai, ai)
            } else if receives[ai].load(Relaxed) {
                (0, 0)
            } else {
                return None;
            };
            // the partners in range whose pair weights are not `base` (the list's margin
            // holds some beyond it), by weights, in list order within one (a stable sort)
            partners.clear();
            for &b in f.nl.of(ai) {
                let bi = b as usize;
                let k = key(ai, bi);
                if k == base || b == a || !(due[ai] || due[bi]) {
                    continue;
                }
                // positions beyond the run's dimensions are zero: three components serve all
                if f.bnd.r2::<3>(&x[ai], &x[bi]) < r2max * h[ai].max(h[bi]).powi(2) {
                    partners.push((k, b));
                }
            }
            if partners.is_empty() {
                return None;
            }
            partners.sort_by_key(|&(k, _)| k);
            let load = f.inputs.load_a(ai);
            let (base_close, base_open) = (close_span(base.0), open_span(base.1));
            let mut kicks = PairKicks::default();
            group.clear();
            for (i, &(k, b)) in partners.iter().enumerate() {
                group.push(b);
                if partners.get(i + 1).is_some_and(|&(next, _)| next == k) {
                    continue;
                }
                let o = f.form.eval(&f.inputs, &f.params, f.bnd, &load, group);
                let rate = [o.dvdt[0], o.dvdt[1], o.dvdt[2], o.dudt];
                let (wc, wo) = (close_span(k.0) - base_close, open_span(k.1) - base_open);
                for c in 0..4 {
                    kicks.close[c] += wc * rate[c];
                    kicks.open[c] += wo * rate[c];
                    if k.1 != base.1 {
                        kicks.open_rate[c] += rate[c];
                    }
                }
                group.clear();
            }
            Some((a, kicks))
        })
        .flatten()
        .collect()
}
