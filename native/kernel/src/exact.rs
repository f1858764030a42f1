//! The exact tau solver (docs/kernel.md §4, "Exact solver"): integer sums, so that the answer
//! depends on no order of summation, and a selection instead of a sort.
//!
//! The gradient is scaled to 63-bit integers `q_j = floor(a_j * 2^(63 - E))` (E: the smallest
//! integer with max a_j < 2^E, at least -959), whose sums are exact. With s the q_j sorted
//! descending and `T_r = s_r + ... + s_(M-1)`, the answer is the smallest r in [0, K) with
//! `(K - r) s_r <= T_r` and `tau = (K - r) / (fl(T_r) 2^(E - 63))`.
//!
//! `f(r) = T_r - (K - r) s_r` never decreases (`f(r + 1) - f(r) = (K - r - 1)(s_r - s_(r+1))`), so
//! r is found without sorting: the elements above `theta = T_r / (K - r)` are exactly the ranks
//! below r (Michelot's fixed point), an estimate of theta from every eleventh value brackets it,
//! the values are split into those above the bracket (counted), inside it (kept) and below it
//! (summed), and the answer among the few inside is found by a quickselect on a threshold test
//! ([`ranked`]). When the bracket misses (the checks at its ends are exact), the same
//! quickselect runs on every value; both give the same r. No step sorts more than a few values
//! (`order.rs`'s insertion sort), and none has a path to a panic (docs/kernel.md §9).

use crate::tau::Tau;
use crate::{Error, Result};

/// Bits of the scaled gradient: values below 2^63, so that a conversion to i64 truncates them.
const SCALE_BITS: i32 = 63;
/// The least E: 2^(63 - E) and 2^(E - 63) stay normal binary64 powers of two.
const SMALLEST_EXPONENT: i32 = -959;
/// Below 2^63: where a bracket's end in q units is capped (the q_j themselves are below it).
const FIXED_CAP: f64 = 9.2e18;
/// Every how many values the estimate of theta looks at: odd and prime, so that it does not
/// fall in step with a pattern of even period (every other pixel flat, a row of even width).
const ESTIMATE_STRIDE: usize = 11;
/// Half-width of the bracket around the estimate, as a share of it.
const BRACKET: f64 = 0.125;

/// The power of two 2^k for -1022 <= k <= 1023.
#[inline]
fn power_of_two(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// E for the largest gradient value `largest` (finite, non-negative): the smallest integer with
/// `largest < 2^E`, at least [`SMALLEST_EXPONENT`] (a subnormal or zero largest gets the least).
#[inline]
pub(crate) fn scale_exponent(largest: f64) -> i32 {
    let field = ((largest.to_bits() >> 52) & 0x7ff) as i32;
    // A normal value lies in [2^(field - 1023), 2^(field - 1022)).
    if field == 0 {
        SMALLEST_EXPONENT
    } else {
        (field - 1022).max(SMALLEST_EXPONENT)
    }
}

/// floor(x) of a non-negative x below 2^63: the conversion truncates, which is floor here.
#[inline(always)]
fn to_fixed(x: f64) -> u64 {
    x as i64 as u64
}

/// `(K - r) s <= T`, exactly: `f(r) >= 0`.
#[inline]
fn holds(count: usize, r: usize, s: u64, tail: u128) -> bool {
    r >= count || (count - r) as u128 * s as u128 <= tail
}

/// Solves §4's exact tau for the checked gradient `a` with `0 < count < #{a_j > 0}` and largest
/// value `largest`; `keys` holds M words of working memory.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(crate) fn solve_exact(a: &[f64], count: usize, largest: f64, keys: &mut [u64]) -> Result<Tau> {
    let exponent = scale_exponent(largest);
    let scale = power_of_two(SCALE_BITS - exponent);
    // The callers checked that keys holds M words; a shorter one is refused, not indexed past.
    let keys = keys.get_mut(..a.len()).ok_or(Error::BufferTooShort)?;
    let (rank, tail) = match bracketed(a, count, scale, keys) {
        Some(found) => found,
        None => unbracketed(a, count, scale, keys),
    };
    if tail == 0 {
        // Every positive gradient left is below 2^-63 of the largest: none can be weighed.
        return Err(Error::NoRoot);
    }
    let unscale = power_of_two(exponent - SCALE_BITS);
    Ok(Tau { tau: (count - rank) as f64 / (tail as f64 * unscale), iterations: 0, multiplier: 0 })
}

/// Without a bracket: every q_j is the window of [`ranked`].
#[cfg_attr(feature = "inline-stages", inline(always))]
fn unbracketed(a: &[f64], count: usize, scale: f64, keys: &mut [u64]) -> (usize, u128) {
    let total = quantize_and_sum(a, scale, keys);
    ranked(keys, total, count, 0, 0)
}

/// The answer for a `window` of the q_j (any order, reordered here) that lies between the
/// `above` largest q_j and those below it, which sum to `below_sum`; `window_sum` is its own sum.
/// The answer must rank in [above, above + window.len()].
///
/// It is found by its threshold rather than by sorting. For any t, `c(t) = #{q_j > t}` and
/// `T(t) = sum{q_j <= t}`: `holds(K, c(t), t, T(t))` is true up to a t0 and false above it
/// (`phi(t) = T(t) - (K - c(t)) t` is continuous and piecewise linear, of slope -(K - c(t))
/// <= 0 where c(t) < K, and equals f at the first rank of each value), and the answer is
/// `r = c(t0)`, `T_r = T(t0)`. A quickselect on that test: a pivot from the window decides
/// whether t0 lies at or above it (the values above it stay) or below it (those below stay),
/// so every round drops at least the pivot's own value, in two branch-free passes. A window of
/// at most `order.rs`'s insertion-sort length, or one left after twice its bit length in
/// rounds (a pathological pivot sequence), is sorted by `order::sort_descending` and scanned.
/// No step has a path to a panic, and no buffer beyond the window is needed.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn ranked(mut window: &mut [u64], mut window_sum: u128, count: usize, mut above: usize, mut below_sum: u128) -> (usize, u128) {
    let mut rounds = 2 * (usize::BITS - window.len().leading_zeros());
    while window.len() > crate::order::INSERTION_MAX && rounds > 0 {
        rounds -= 1;
        let Some(pivot) = crate::order::median_of_three(window) else {
            break;
        };
        let over = over_pivot(window, pivot);
        let at_and_below = window_sum - over.greater_sum;
        if holds(count, above + over.greater, pivot, below_sum + at_and_below) {
            // t0 >= pivot: what is at or below the pivot lies at or below t0.
            below_sum += at_and_below;
            window_sum = over.greater_sum;
            window = retain(window, |q| q > pivot);
        } else {
            // t0 < pivot: the pivot's value and those above it all rank before the answer.
            above += over.greater + over.equal;
            window_sum = at_and_below - over.equal as u128 * pivot as u128;
            window = retain(window, |q| q < pivot);
        }
    }
    crate::order::sort_descending(window);
    let mut tail = below_sum + window_sum;
    for (i, &s) in window.iter().enumerate() {
        if holds(count, above + i, s, tail) {
            return (above + i, tail);
        }
        tail -= s as u128;
    }
    (above + window.len(), below_sum)
}

/// How a window falls against its pivot.
struct OverPivot {
    /// How many values exceed the pivot.
    greater: usize,
    /// Their exact sum.
    greater_sum: u128,
    /// How many equal it.
    equal: usize,
}

/// One branch-free pass: the count and exact sum of the values above `pivot` (in limbs of 32
/// bits: fewer than 2^32 values, so neither limb's sum overflows) and the count equal to it.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn over_pivot(window: &[u64], pivot: u64) -> OverPivot {
    const LOW_BITS: u32 = 32;
    const LOW_MASK: u64 = (1 << LOW_BITS) - 1;
    let (mut greater, mut equal, mut high, mut low) = (0usize, 0usize, 0u64, 0u64);
    for &q in window {
        let is_greater = q > pivot;
        let weighed = if is_greater { q } else { 0 };
        greater += is_greater as usize;
        equal += (q == pivot) as usize;
        high += weighed >> LOW_BITS;
        low += weighed & LOW_MASK;
    }
    OverPivot { greater, greater_sum: ((high as u128) << LOW_BITS) + low as u128, equal }
}

/// Moves the values that `keep` accepts to the front of `window`, in their order, and returns
/// that front: every value is written to the next free slot, which only an accepted one keeps,
/// so there is no branch on the data.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn retain(window: &mut [u64], keep: impl Fn(u64) -> bool) -> &mut [u64] {
    let mut kept = 0;
    for i in 0..window.len() {
        let Some(&q) = window.get(i) else {
            break;
        };
        // kept <= i: only values already read are overwritten (`get_mut`, not an index, so that
        // no panic path is compiled in).
        if let Some(slot) = window.get_mut(kept) {
            *slot = q;
        }
        kept += keep(q) as usize;
    }
    window.get_mut(..kept).unwrap_or_default()
}

/// The selection: `None` when the bracket from the estimate does not hold the answer.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn bracketed(a: &[f64], count: usize, scale: f64, keys: &mut [u64]) -> Option<(usize, u128)> {
    let theta = estimate_theta(a, count, keys)?;
    let (low, high) = (theta * (1.0 - BRACKET), theta * (1.0 + BRACKET));
    let split = split(a, scale, low, high, keys);
    if split.above >= count {
        return None;
    }
    let band = keys.get_mut(..split.band)?;
    let (band_sum, below_sum) = (split.band_sum, split.below_sum);
    // The answer is at a rank in [above, above + band]: f(above - 1) < 0 and f(above + band)
    // >= 0. The values next to the band are known only to lie beyond its ends: q > floor(high
    // scale) above it, q < floor(low scale) below it. (K - r - 1) s - T_(r+1) grows with s, so
    // f(above - 1) < 0 holds if it holds at the least s above, and f(above + band) = T - (K - r)
    // s falls with s, so it is >= 0 if it is at the largest s below.
    let end = |x: f64| to_fixed((x * scale).min(FIXED_CAP));
    let (least_above, largest_below) = (end(high) + 1, end(low).saturating_sub(1));
    let above = split.above;
    if above > 0 && holds(count, above - 1, least_above, below_sum + band_sum + least_above as u128) {
        return None;
    }
    if !holds(count, above + band.len(), largest_below, below_sum) {
        return None;
    }
    Some(ranked(band, band_sum, count, above, below_sum))
}

/// How the values fell against a bracket [low, high].
struct Split {
    /// How many above the band.
    above: usize,
    /// How many in the band: their q_j are at the front of keys.
    band: usize,
    /// The exact sum of the q_j in the band.
    band_sum: u128,
    /// The exact sum of the q_j below the band.
    below_sum: u128,
}

/// Quantises `a` and splits the q_j against the bracket [low, high] (in q units) in the same
/// pass: those inside are written to the front of keys, those above counted, those below summed.
/// Only the band's q_j are stored (a pass quantising every value into keys, then one reading
/// them back, cost the tau stage 6 us more on Art's pilot), and nothing reads a q_j twice.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn split(a: &[f64], scale: f64, low: f64, high: f64, keys: &mut [u64]) -> Split {
    let end = |x: f64| to_fixed((x * scale).min(FIXED_CAP));
    let (low, high) = (end(low), end(high));
    // Few values reach the bracket (about a fifth: the band and those above it), so a branch
    // that is mostly not taken costs less than a branch-free pass carrying every sum.
    let (mut above, mut band, mut band_sum, mut below_sum) = (0usize, 0usize, 0u128, 0u128);
    for &v in a {
        let q = to_fixed(v * scale);
        if q < low {
            below_sum += q as u128;
        } else if q > high {
            above += 1;
        } else {
            // band <= the values read so far <= keys.len() (`get_mut`, not an index, so that
            // no panic path is compiled in).
            if let Some(slot) = keys.get_mut(band) {
                *slot = q;
            }
            band += 1;
            band_sum += q as u128;
        }
    }
    Split { above, band, band_sum, below_sum }
}

/// q_j into `keys` and their exact sum, in limbs of 32 bits over eight lanes (each lane's limb
/// sums stay below 2^32 * 2^29), so that the sums vectorise.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn quantize_and_sum(a: &[f64], scale: f64, keys: &mut [u64]) -> u128 {
    const LOW_BITS: u32 = 32;
    const LOW_MASK: u64 = (1 << LOW_BITS) - 1;
    let (mut high, mut low) = ([0u64; 8], [0u64; 8]);
    let mut chunks = keys.chunks_exact_mut(8);
    let mut values = a.chunks_exact(8);
    for (out, chunk) in (&mut chunks).zip(&mut values) {
        for (((key, &v), h), l) in out.iter_mut().zip(chunk).zip(high.iter_mut()).zip(low.iter_mut()) {
            let q = to_fixed(v * scale);
            *key = q;
            *h += q >> LOW_BITS;
            *l += q & LOW_MASK;
        }
    }
    for (key, &v) in chunks.into_remainder().iter_mut().zip(values.remainder()) {
        let q = to_fixed(v * scale);
        *key = q;
        high[0] += q >> LOW_BITS;
        low[0] += q & LOW_MASK;
    }
    let sum = |lanes: [u64; 8]| lanes.iter().map(|&v| v as u128).sum::<u128>();
    (sum(high) << LOW_BITS) + sum(low)
}

/// theta = T_r / (K - r) at the answer, estimated in binary64 on every
/// [`ESTIMATE_STRIDE`]-th value (copied to `scratch`, as bits) with K scaled alike, by
/// Michelot's iteration: the values above theta saturate, theta is recomputed from the rest,
/// until no more saturate. `None` when the sample is too small to say.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn estimate_theta(a: &[f64], count: usize, scratch: &mut [u64]) -> Option<f64> {
    let sampled = a.len().div_ceil(ESTIMATE_STRIDE);
    let target = count as f64 * sampled as f64 / a.len() as f64;
    if sampled < 64 || target < 4.0 {
        return None;
    }
    let sample = scratch.get_mut(..sampled)?;
    for (slot, &v) in sample.iter_mut().zip(a.iter().step_by(ESTIMATE_STRIDE)) {
        *slot = v.to_bits();
    }
    // Every value exceeds -1 (they are checked non-negative), so this is the sample's sum, over
    // the pass's four lanes: one running sum would wait on each addition in turn.
    let (_, total) = over_threshold(sample, -1.0);
    let (mut theta, mut saturated) = (total / target, 0usize);
    // Each round saturates at least one more value or ends; a few rounds suffice in practice,
    // and the cap keeps a pathological sample from costing more than the sort.
    for _ in 0..16 {
        let (over, over_sum) = over_threshold(sample, theta);
        if over == saturated {
            return (theta > 0.0).then_some(theta);
        }
        if over as f64 >= target {
            return None;
        }
        saturated = over;
        theta = (total - over_sum) / (target - over as f64);
    }
    None
}

/// How many of the values (binary64 bits) exceed `theta`, and their sum, over four lanes.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn over_threshold(values: &[u64], theta: f64) -> (usize, f64) {
    let (mut over, mut sum) = ([0u64; 4], [0.0f64; 4]);
    let chunks = values.chunks_exact(4);
    let rest = chunks.remainder();
    for chunk in chunks {
        for ((n, s), &bits) in over.iter_mut().zip(sum.iter_mut()).zip(chunk) {
            let v = f64::from_bits(bits);
            let is_over = v > theta;
            *n += is_over as u64;
            *s += if is_over { v } else { 0.0 };
        }
    }
    for &bits in rest {
        let v = f64::from_bits(bits);
        over[0] += (v > theta) as u64;
        sum[0] += if v > theta { v } else { 0.0 };
    }
    (over.iter().sum::<u64>() as usize, (sum[0] + sum[1]) + (sum[2] + sum[3]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// §4's definition, straight: sort, then the smallest rank that holds.
    fn by_definition(a: &[f64], count: usize) -> Result<Tau> {
        let largest = a.iter().copied().fold(0.0, f64::max);
        let exponent = scale_exponent(largest);
        let scale = power_of_two(SCALE_BITS - exponent);
        let mut keys: Vec<u64> = a.iter().map(|&v| (v * scale).floor() as u64).collect();
        keys.sort_unstable_by(|x, y| y.cmp(x));
        let mut tail: u128 = keys.iter().map(|&q| q as u128).sum();
        for r in 0..count {
            if r > 0 {
                tail -= keys[r - 1] as u128;
            }
            if (count - r) as u128 * keys[r] as u128 <= tail {
                if tail == 0 {
                    return Err(Error::NoRoot);
                }
                return Ok(Tau { tau: (count - r) as f64 / (tail as f64 * power_of_two(exponent - SCALE_BITS)), iterations: 0, multiplier: 0 });
            }
        }
        unreachable!()
    }

    fn values(n: usize, seed: u64, kind: usize) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|i| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let u = (s >> 11) as f64 / (1u64 << 53) as f64;
                match kind {
                    0 => u,
                    1 => if i % 4 == 0 { 0.0 } else { u * u * u * u },
                    2 => [0.0, 0.25, 0.5, 0.25, 1.0][i % 5],
                    _ => if i % 97 == 0 { 1e6 * u } else { u * 1e-3 },
                }
            })
            .collect()
    }

    #[test]
    fn the_selection_gives_the_definition_s_answer() {
        for (n, seed) in [(70usize, 1u64), (999, 2), (5000, 3), (17082, 4)] {
            for kind in 0..4 {
                let a = values(n, seed, kind);
                let positives = a.iter().filter(|&&v| v > 0.0).count();
                let largest = a.iter().copied().fold(0.0, f64::max);
                let mut keys = vec![0u64; n];
                for count in [1, 2, n / 20, n / 8, n / 4, n / 2, positives - 1] {
                    if count == 0 || count >= positives {
                        continue;
                    }
                    let got = solve_exact(&a, count, largest, &mut keys);
                    assert_eq!(got, by_definition(&a, count), "n={n} kind={kind} K={count}");
                    let scale = power_of_two(SCALE_BITS - scale_exponent(largest));
                    let (mut fallback_keys, mut selection_keys) = (vec![0u64; n], vec![0u64; n]);
                    if let Some(found) = bracketed(&a, count, scale, &mut selection_keys) {
                        assert_eq!(found, unbracketed(&a, count, scale, &mut fallback_keys), "n={n} kind={kind} K={count}");
                    }
                }
            }
        }
    }

    /// The smallest rank that holds on the sorted integers, and its tail.
    fn rank_by_sorting(q: &[u64], count: usize) -> (usize, u128) {
        let mut s = q.to_vec();
        s.sort_unstable_by(|x, y| y.cmp(x));
        let mut tail: u128 = s.iter().map(|&v| v as u128).sum();
        for (r, &v) in s.iter().enumerate().take(count) {
            if (count - r) as u128 * v as u128 <= tail {
                return (r, tail);
            }
            tail -= v as u128;
        }
        unreachable!("f(K - 1) >= 0")
    }

    #[test]
    fn the_threshold_quickselect_gives_the_sorted_rank_and_tail() {
        // Windows past the insertion sort's length, with few distinct values (runs of ties that
        // straddle the answer) and with values near 2^63 (the limbs of the exact sums).
        let mut state = 7u64;
        for case in 0..400usize {
            let n = 25 + case % 300;
            let distinct = [2u64, 3, 9, 1000, u64::MAX][case % 5];
            let q: Vec<u64> = (0..n)
                .map(|_| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    let v = (state >> 33) % distinct.min(1 << 31);
                    if case % 7 == 0 { (1u64 << 63) - 1 - v } else { v * (1 << 20) }
                })
                .collect();
            let positives = q.iter().filter(|&&v| v > 0).count();
            for count in [1, 2, n / 3, n / 2, positives.saturating_sub(1)] {
                if count == 0 || count >= positives {
                    continue;
                }
                let mut window = q.clone();
                let total = q.iter().map(|&v| v as u128).sum();
                assert_eq!(ranked(&mut window, total, count, 0, 0), rank_by_sorting(&q, count), "case {case} K={count}");
            }
        }
    }

    #[test]
    fn the_split_counts_stores_and_sums_as_the_definition_does() {
        // The one pass against the q_j formed apart: the count above the bracket, the band's
        // values in their order with their sum, and the sum below, on brackets of every width.
        for kind in 0..4 {
            let a = values(3001, 5 + kind as u64, kind);
            let largest = a.iter().copied().fold(0.0, f64::max);
            let scale = power_of_two(SCALE_BITS - scale_exponent(largest));
            let q: Vec<u64> = a.iter().map(|&v| (v * scale).floor() as u64).collect();
            for (low, high) in [(0.0, largest), (0.1 * largest, 0.2 * largest), (0.5 * largest, 0.5 * largest), (2.0 * largest, 3.0 * largest)] {
                let mut keys = vec![u64::MAX; a.len()];
                let got = split(&a, scale, low, high, &mut keys);
                let end = |x: f64| to_fixed((x * scale).min(FIXED_CAP));
                let (lo, hi) = (end(low), end(high));
                let band: Vec<u64> = q.iter().copied().filter(|&v| v >= lo && v <= hi).collect();
                assert_eq!(got.above, q.iter().filter(|&&v| v > hi).count(), "kind {kind} [{low}, {high}]");
                assert_eq!(&keys[..got.band], &band[..], "kind {kind} [{low}, {high}]");
                assert_eq!(got.band_sum, band.iter().map(|&v| v as u128).sum::<u128>());
                assert_eq!(got.below_sum, q.iter().filter(|&&v| v < lo).map(|&v| v as u128).sum::<u128>());
            }
        }
    }

    #[test]
    fn the_bracket_holds_the_answer_on_a_depth_like_gradient() {
        // A quarter flat, the rest spread over four decades, K = M / 4 (xi = 0.2, alpha = 0.5).
        let a = values(17082, 9, 1);
        let scale = power_of_two(SCALE_BITS - scale_exponent(a.iter().copied().fold(0.0, f64::max)));
        let mut keys = vec![0u64; a.len()];
        assert!(bracketed(&a, a.len() / 4, scale, &mut keys).is_some());
    }

    #[test]
    fn the_scale_exponent_bounds_the_largest_value() {
        for v in [1.0, 0.75, 1.5, 2.0f64.powi(-900), 1e300, f64::MAX, 3.0] {
            let e = scale_exponent(v);
            assert!(v < 2.0f64.powi(e) || e == 1024 && v.is_finite(), "{v}");
            assert!(v >= 2.0f64.powi(e - 1), "{v}");
        }
        assert_eq!(scale_exponent(1e-300), SMALLEST_EXPONENT);
        assert_eq!(scale_exponent(5e-324), SMALLEST_EXPONENT);
    }

    #[test]
    fn a_gradient_spanning_more_than_63_binades_is_refused() {
        // Beside 1.0, the values 1e-30 scale to 0: the budget cannot be spent on them.
        let a = [1.0, 1e-30, 1e-30, 1e-30];
        let mut keys = [0u64; 4];
        assert_eq!(solve_exact(&a, 2, 1.0, &mut keys), Err(Error::NoRoot));
    }
}
