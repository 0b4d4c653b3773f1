//! The AVX2 scan of a run of candidates in a list build: distances, the test and the
//! compaction of the hits, four candidates at a time. The scalar compaction took 20
//! instructions per candidate (callgrind, 3D slab); here a group of four takes a compare, a
//! mask and one byte shuffle that packs the hits to the front.
//!
//! The arithmetic is the scalar scan's (the same IEEE operations in the same order), so the
//! lists are the same in every instruction set.
use std::arch::x86_64::*;

/// `_mm_shuffle_epi8` controls that pack the u32 lanes a 4-bit mask selects to the front.
const PACK: [[u8; 16]; 16] = pack_table();
/// Lanes a 4-bit mask selects (no `popcnt` needed: AVX2 does not imply it).
const COUNT: [u8; 16] = [0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4];

const fn pack_table() -> [[u8; 16]; 16] {
    let mut t = [[0x80u8; 16]; 16];
    let mut m = 0;
    while m < 16 {
        let (mut out, mut lane) = (0, 0);
        while lane < 4 {
            if m & (1 << lane) != 0 {
                let mut byte = 0;
                while byte < 4 {
                    t[m][4 * out + byte] = (4 * lane + byte) as u8;
                    byte += 1;
                }
                out += 1;
            }
            lane += 1;
        }
        m += 1;
    }
    t
}

/// The particle searching, and what it keeps: b != a within `r2max`; with `max_h`, a hit
/// that b's own reach does not cover goes to `handed` as (b, a).
pub(super) struct Searcher {
    pub pa: [f64; 3],
    pub a: u32,
    pub r2max: f64,
    pub radius: f64,
    pub max_h: bool,
}

/// The grid's candidates in grid order: positions by axis, h and particle index.
pub(super) struct Candidates<'a> {
    pub xk: &'a [Vec<f64>; 3],
    pub hk: &'a [f64],
    pub order: &'a [u32],
}

/// Scan the candidates `at`, shifted by `shift` to their periodic image beside the searcher:
/// the hits go to `hits[k..]` in candidate order; returns the new `k`.
///
/// # Safety
/// The CPU must have AVX2.
#[inline(always)]
pub(super) unsafe fn scan<const D: usize>(
    s: &Searcher,
    c: &Candidates,
    at: std::ops::Range<usize>,
    shift: [f64; 3],
    hits: &mut [u32],
    mut k: usize,
    handed: &mut Vec<(u32, u32)>,
) -> usize {
    let (i0, i1) = (at.start, at.end);
    assert!(i1 <= c.order.len() && i1 <= c.hk.len() && (0..D).all(|d| i1 <= c.xk[d].len()));
    // a group stores four lanes, whatever it keeps
    assert!(hits.len() >= k + (i1 - i0) + 4, "room for the hits of a run");
    let dist = |d: usize, x: f64| s.pa[d] - (x + shift[d]);
    let r2_at = |i: usize| {
        let mut r2 = dist(0, c.xk[0][i]) * dist(0, c.xk[0][i]);
        for d in 1..D {
            let v = dist(d, c.xk[d][i]);
            r2 += v * v;
        }
        r2
    };
    let mut i = i0;
    unsafe {
        let p = [
            _mm256_set1_pd(s.pa[0]),
            _mm256_set1_pd(s.pa[1]),
            _mm256_set1_pd(s.pa[2]),
        ];
        let sh = [
            _mm256_set1_pd(shift[0]),
            _mm256_set1_pd(shift[1]),
            _mm256_set1_pd(shift[2]),
        ];
        let (r2max, radius) = (_mm256_set1_pd(s.r2max), _mm256_set1_pd(s.radius));
        let me = _mm_set1_epi32(s.a as i32);
        while i + 4 <= i1 {
            // in bounds: i + 4 <= i1, checked against every array above
            let coord = |d: usize| _mm256_sub_pd(p[d], _mm256_add_pd(_mm256_loadu_pd(c.xk[d].as_ptr().add(i)), sh[d]));
            let d0 = coord(0);
            let mut r2 = _mm256_mul_pd(d0, d0);
            for d in 1..D {
                let v = coord(d);
                r2 = _mm256_add_pd(r2, _mm256_mul_pd(v, v));
            }
            let inside = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, r2max)) as usize;
            let idx = _mm_loadu_si128(c.order.as_ptr().add(i) as *const __m128i);
            let own = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(idx, me))) as usize;
            let m = inside & !own;
            let packed = _mm_shuffle_epi8(idx, _mm_loadu_si128(PACK[m].as_ptr() as *const __m128i));
            // in bounds: k + 4 <= hits.len(), checked above (k grows by at most 4 a group)
            _mm_storeu_si128(hits.as_mut_ptr().add(k) as *mut __m128i, packed);
            k += COUNT[m] as usize;
            if s.max_h && m != 0 {
                let rb = _mm256_mul_pd(radius, _mm256_loadu_pd(c.hk.as_ptr().add(i)));
                let beyond = _mm256_cmp_pd::<_CMP_GE_OQ>(r2, _mm256_mul_pd(rb, rb));
                let mut give = m & _mm256_movemask_pd(beyond) as usize;
                while give != 0 {
                    handed.push((c.order[i + give.trailing_zeros() as usize], s.a));
                    give &= give - 1;
                }
            }
            i += 4;
        }
    }
    // the last few, one at a time, with the same arithmetic
    while i < i1 {
        let (b, r2) = (c.order[i], r2_at(i));
        hits[k] = b;
        let hit = r2 < s.r2max && b != s.a;
        k += hit as usize;
        if s.max_h && hit {
            let rb = s.radius * c.hk[i];
            if r2 >= rb * rb {
                handed.push((b, s.a));
            }
        }
        i += 1;
    }
    k
}
