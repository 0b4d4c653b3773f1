//! The time-step hierarchy (`[numerics] time_steps`, `config::TimeSteps`). Time advances in
//! blocks; a block is cut into `TICKS` ticks, and each particle steps dt_block / 2^level of
//! it, kick-drift-kick on its own (Phantom's scheme, the integrator in `integrate.rs`): it is
//! half-kicked when its step starts, drifts with that half-step velocity through every
//! substep, and is due at its step's end, when its density and rates are evaluated with its
//! neighbours' values predicted to that time, and its second half kick is made.
//!
//! Global steps are the same machinery with every particle on level 0 of a block one step
//! long. With individual steps, a particle's level comes from its own Courant, force and
//! cleaning criteria, its step may at most double from one step to the next, a new level
//! must divide the time already done in the block, and it is kept within one level of its
//! neighbours' (Saitoh & Makino 2009): a particle whose neighbour drops to a much shorter
//! step has its own cut short at the next tick of the level one above the neighbour's
//! ("woken"), so that a shock cannot run into a sleeping particle.
use crate::derivs::SolverError;
use crate::rt::NeighbourList;
use rayon::prelude::*;

/// The finest level: steps down to dt_block / 2^40 (a range of 1e12).
pub const MAX_LEVEL: u32 = 40;
/// Ticks in a block.
pub const TICKS: u64 = 1 << MAX_LEVEL;

/// The ticks of one step on `level`.
pub fn ticks_of(level: u8) -> u64 {
    TICKS >> level
}

/// Where every particle's step stands in the current block.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Blocks {
    /// the block's start time and length
    pub t0: f64,
    pub length: f64,
    /// ticks done in the block (`TICKS`: the block is over, and the next substep starts one)
    pub tick: u64,
    /// per particle: the ticks its step began and ends at, and its level
    pub start: Vec<u64>,
    pub end: Vec<u64>,
    pub level: Vec<u8>,
    /// per particle: the tick its step was to end at when it began (`end` until a
    /// neighbour wakes it): the pair kicks' weights (`crate::pair_kicks`) read it
    pub planned: Vec<u64>,
}

impl Blocks {
    /// n particles before their first block.
    pub fn new(n: usize) -> Self {
        Blocks {
            t0: 0.0,
            length: 0.0,
            tick: TICKS,
            start: vec![TICKS; n],
            end: vec![TICKS; n],
            level: vec![0; n],
            planned: vec![TICKS; n],
        }
    }

    /// The time of tick `k` of the block.
    pub fn time_at(&self, k: u64) -> f64 {
        self.t0 + self.length * (k as f64 / TICKS as f64)
    }

    /// Ticks as a time span in this block.
    pub fn span(&self, ticks: u64) -> f64 {
        self.length * (ticks as f64 / TICKS as f64)
    }

    /// Whether the block is over (every particle's step ends at its end).
    pub fn over(&self) -> bool {
        self.tick == TICKS
    }

    /// Whether every particle's step ends or starts now: at a block's end, or at the start
    /// of one that none has stepped into. There every velocity is a kicked one, not a
    /// prediction, and a conservation law holds.
    pub fn synced(&self) -> bool {
        self.tick == 0 || self.over()
    }

    /// The length of particle a's last step (infinite before its first).
    pub fn last_step(&self, a: usize) -> f64 {
        if self.start[a] < self.end[a] {
            self.span(self.end[a] - self.start[a])
        } else {
            f64::INFINITY
        }
    }

    /// Start a new block at time t of `length`, every particle due to start a step.
    pub fn begin_block(&mut self, t: f64, length: f64) {
        let n = self.start.len();
        self.t0 = t;
        self.length = length;
        self.tick = 0;
        self.start.clear();
        self.start.resize(n, 0);
        self.end.clear();
        self.end.resize(n, 0);
        self.planned.clear();
        self.planned.resize(n, 0);
    }

    /// The particles whose step ends now, which start a new one.
    pub fn starting(&self) -> Vec<u32> {
        (0..self.end.len() as u32)
            .filter(|&a| self.end[a as usize] == self.tick)
            .collect()
    }

    /// The next tick at which a particle is due.
    pub fn next_tick(&self) -> u64 {
        self.end.par_iter().copied().min().unwrap_or(TICKS)
    }

    /// How many levels hold a particle.
    pub fn levels_in_use(&self) -> usize {
        let mut seen = [false; MAX_LEVEL as usize + 1];
        self.level.iter().for_each(|&l| seen[l as usize] = true);
        seen.iter().filter(|&&s| s).count()
    }

    /// Move the particles' entries to `order` (with the particles' re-sort).
    pub fn permute(&mut self, order: &[u32]) {
        self.start = order.iter().map(|&i| self.start[i as usize]).collect();
        self.end = order.iter().map(|&i| self.end[i as usize]).collect();
        self.level = order.iter().map(|&i| self.level[i as usize]).collect();
        self.planned = order.iter().map(|&i| self.planned[i as usize]).collect();
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.start.capacity() * 8 + self.end.capacity() * 8 + self.level.capacity() + self.planned.capacity() * 8
    }

    /// `k` half ticks as a time span (a half step is a whole number of them).
    pub fn half_ticks(&self, k: i64) -> f64 {
        self.length * (k as f64 / (2.0 * TICKS as f64))
    }

    /// `q` quarter ticks as a time span (a pair's kick weight, the mean of two half-tick
    /// weights, is a whole number of them: `crate::pair_kicks`).
    pub fn quarter_ticks(&self, q: i64) -> f64 {
        quarter_ticks_of(self.length, q)
    }

    /// Particle a's first half kick, for its planned step, in half ticks.
    pub fn first_half_ticks(&self, a: usize) -> i64 {
        (self.planned[a] - self.start[a]) as i64
    }

    /// Particle a's second half kick at tick `at`, where its step ends, in half ticks: the
    /// step less its first half kick. A woken particle's step ends before it was planned to,
    /// and its two half kicks still add up to the step.
    pub fn closing_half_ticks(&self, a: usize, at: u64) -> i64 {
        2 * (at - self.start[a]) as i64 - self.first_half_ticks(a)
    }
}

/// `q` quarter ticks of a block of `length` as a time span (`Blocks::quarter_ticks`, also for
/// a block that has ended).
pub fn quarter_ticks_of(length: f64, q: i64) -> f64 {
    length * (q as f64 / (4.0 * TICKS as f64))
}

/// The level of a step of at most `dt` in a block of `length`, or an error if it is finer
/// than `MAX_LEVEL`.
pub fn level_for(dt: f64, length: f64, particle: usize) -> Result<u8, SolverError> {
    let mut level = 0u32;
    while length / (1u64 << level) as f64 > dt {
        level += 1;
        if level > MAX_LEVEL {
            return Err(SolverError::TimestepCollapse {
                particle,
                dt,
                first_dt: length,
                state: format!("its step is below the block's 2^-{MAX_LEVEL}"),
            });
        }
    }
    Ok(level as u8)
}

/// The coarsest level whose steps divide `tick` (a step may start there only on it or finer).
pub fn coarsest_at(tick: u64) -> u8 {
    if tick == 0 {
        0
    } else {
        (MAX_LEVEL - tick.trailing_zeros().min(MAX_LEVEL)) as u8
    }
}

/// The limiter among the particles starting a step (`starting`, whose `levels` come from
/// their criteria): each is raised to one below the finest of its neighbours, until none
/// changes (Jacobi sweeps: the same result with any number of threads).
pub fn limit_levels(level: &mut [u8], starting: &[u32], nl: &NeighbourList) {
    if nl.len() != level.len() {
        return;
    }
    loop {
        let raised: Vec<(u32, u8)> = starting
            .par_iter()
            .with_min_len(256)
            .filter_map(|&a| {
                let finest = nl.of(a as usize).iter().map(|&b| level[b as usize]).max().unwrap_or(0);
                let want = finest.saturating_sub(1);
                (want > level[a as usize]).then_some((a, want))
            })
            .collect();
        if raised.is_empty() {
            return;
        }
        for (a, l) in raised {
            level[a as usize] = l;
        }
    }
}

/// The particles in mid-step that a neighbour starting a step now has left more than one
/// level coarser: (particle, the level it must drop to).
pub fn to_wake(blocks: &Blocks, starting_mask: &[bool], nl: &NeighbourList) -> Vec<(u32, u8)> {
    if nl.len() != blocks.level.len() {
        return Vec::new();
    }
    let level = &blocks.level;
    (0..level.len() as u32)
        .into_par_iter()
        .with_min_len(1024)
        .filter_map(|b| {
            if starting_mask[b as usize] {
                return None;
            }
            let finest = nl
                .of(b as usize)
                .iter()
                .filter(|&&a| starting_mask[a as usize])
                .map(|&a| level[a as usize])
                .max()?;
            let want = finest.saturating_sub(1);
            (want > level[b as usize]).then_some((b, want))
        })
        .collect()
}

/// The first tick after `tick` on `level`.
pub fn next_on(level: u8, tick: u64) -> u64 {
    let s = ticks_of(level);
    (tick / s + 1) * s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_halve_the_block_until_the_step_fits() {
        assert_eq!(level_for(1.0, 1.0, 0).unwrap(), 0);
        assert_eq!(level_for(0.5, 1.0, 0).unwrap(), 1);
        assert_eq!(level_for(0.49, 1.0, 0).unwrap(), 2);
        assert!(level_for(1e-13, 1.0, 7).is_err());
    }

    #[test]
    fn a_step_starts_only_on_a_tick_its_level_divides() {
        assert_eq!(coarsest_at(0), 0);
        assert_eq!(coarsest_at(TICKS / 2), 1);
        assert_eq!(coarsest_at(TICKS / 4 * 3), 2);
        assert_eq!(next_on(1, TICKS / 4), TICKS / 2);
        assert_eq!(next_on(2, TICKS / 4), TICKS / 2);
        assert_eq!(next_on(3, TICKS / 4), TICKS / 8 * 3);
    }
}
