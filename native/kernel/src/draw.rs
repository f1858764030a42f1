//! Drawing the representatives S_eta (eq. 7; docs/kernel.md §5).

use crate::bitmap;
use crate::tau::{check_gradient, check_sizes, checked_stats, order_key, quantize, solve_tau_checked, Solver, Tau, FIXED_ONE};
use crate::{check_iterations, need, Error, Result};

/// SplitMix64's increment (the golden ratio in 64 bits).
pub const SPLITMIX_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The j-th output (0-based) of SplitMix64 seeded with `seed`: the generator's state after j + 1
/// steps is `seed + (j + 1) * gamma`, so each draw is computed on its own, in any order.
#[inline]
pub fn splitmix64(seed: u64, j: u64) -> u64 {
    splitmix64_mix(seed.wrapping_add(j.wrapping_add(1).wrapping_mul(SPLITMIX_GAMMA)))
}

/// SplitMix64's output function on the state `z`.
#[inline(always)]
fn splitmix64_mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The uniform of the SplitMix64 output `z`: `(z >> 11) * 2^-53`. The shifted value is below
/// 2^53, so converting it as a signed integer gives the same (exact) binary64 with one instruction.
#[inline(always)]
fn uniform_of(z: u64) -> f64 {
    ((z >> 11) as i64) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// The j-th uniform in [0, 1): the top 53 bits of [`splitmix64`] times 2^-53.
#[inline]
pub fn splitmix64_uniform(seed: u64, j: u64) -> f64 {
    (splitmix64(seed, j) >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// Writes `out.len()` uniforms of the stream of `seed`.
pub fn fill_uniform(seed: u64, out: &mut [f64]) {
    for (j, u) in out.iter_mut().enumerate() {
        *u = splitmix64_uniform(seed, j as u64);
    }
}

/// How to choose the representatives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Draw {
    /// Bernoulli(p_j) with the SplitMix64 stream of `seed`, one draw per pixel in raster order.
    Random {
        /// The generator's initial state.
        seed: u64,
    },
    /// Exactly the K pixels of largest a_j, ties by lower index (Sec. IV-C).
    Deterministic,
}

impl Draw {
    /// The draw for a C ABI code (0 random, 1 deterministic).
    pub fn from_code(code: u32, seed: u64) -> Result<Self> {
        match code {
            0 => Ok(Draw::Random { seed }),
            1 => Ok(Draw::Deterministic),
            _ => Err(Error::InvalidArgument),
        }
    }
}

/// Chooses about `count` of the M = `a.len()` pixels of the gradient `a` into the bitmap
/// `selected` (M bits, see [`crate::bitmap`]) and returns the solved tau. `scratch` holds M words.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn select_representatives(
    a: &[f64],
    count: usize,
    draw: Draw,
    solver: Solver,
    iterations: u32,
    scratch: &mut [u64],
    selected: &mut [u8],
) -> Result<Tau> {
    // Every size before the pass over the values.
    let m = a.len();
    check_sizes(m, count)?;
    check_iterations(iterations)?;
    need(scratch, m)?;
    need(selected, bitmap::bitmap_bytes(m))?;
    let stats = checked_stats(a, count)?;
    bitmap::clear(selected, m)?;
    match draw {
        Draw::Deterministic => {
            select_largest(a, count, &mut scratch[..m], selected);
            solve_tau_checked(a, count, stats, solver, iterations, scratch)
        }
        Draw::Random { seed } => {
            let tau = solve_tau_checked(a, count, stats, solver, iterations, scratch)?;
            if solver == Solver::Fixed {
                draw_fixed(a, count, &tau, seed, selected);
            } else {
                draw_binary64(a, count, &tau, seed, selected);
            }
            Ok(tau)
        }
    }
}

/// The K largest, ties by lower index: the K-th largest value v by selection, then every a_j > v
/// and the first (K - #{a_j > v}) pixels equal to v in raster order.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn select_largest(a: &[f64], count: usize, keys: &mut [u64], selected: &mut [u8]) {
    for (key, &v) in keys.iter_mut().zip(a) {
        *key = order_key(v);
    }
    // None when count is 0 (nothing to select) or beyond the keys, which the callers rule out.
    let Some(threshold) = count.checked_sub(1).and_then(|nth| crate::order::nth_largest(keys, nth)) else {
        return;
    };
    let above = a.iter().filter(|&&v| order_key(v) > threshold).count();
    let mut ties_left = count - above;
    for (j, &v) in a.iter().enumerate() {
        let key = order_key(v);
        if key > threshold {
            bitmap::set(selected, j);
        } else if key == threshold && ties_left > 0 {
            bitmap::set(selected, j);
            ties_left -= 1;
        }
    }
}

/// Fills the bitmap `selected` with `taken(a_j, z_j)` for the pixels j of `a` and the SplitMix64
/// outputs z_j of `seed`, eight pixels a byte. With `skip_flat`, a byte whose eight values are
/// all +0.0 is written as 0 without running the generator (`taken` must then be false for 0):
/// it is counter-based, so skipping costs no bits.
#[inline(always)]
fn draw_bits(a: &[f64], seed: u64, selected: &mut [u8], skip_flat: bool, taken: impl Fn(f64, u64) -> bool) {
    let mut state = seed;
    let (head, tail) = a.split_at(a.len() / 8 * 8);
    // The callers cleared bitmap_bytes(M) bytes; the test lets the optimiser drop the split's
    // own check, a path to a panic (split_at_mut_checked is newer than the MSRV).
    if head.len() / 8 > selected.len() {
        return;
    }
    let (bytes, last) = selected.split_at_mut(head.len() / 8);
    for (chunk, out) in head.chunks_exact(8).zip(bytes.iter_mut()) {
        if skip_flat && chunk.iter().fold(0u64, |bits, v| bits | v.to_bits()) == 0 {
            *out = 0;
            state = state.wrapping_add(8u64.wrapping_mul(SPLITMIX_GAMMA));
            continue;
        }
        let mut byte = 0u8;
        for (bit, &v) in chunk.iter().enumerate() {
            state = state.wrapping_add(SPLITMIX_GAMMA);
            byte |= (taken(v, splitmix64_mix(state)) as u8) << bit;
        }
        *out = byte;
    }
    if !tail.is_empty() {
        let mut byte = 0u8;
        for (bit, &v) in tail.iter().enumerate() {
            state = state.wrapping_add(SPLITMIX_GAMMA);
            byte |= (taken(v, splitmix64_mix(state)) as u8) << bit;
        }
        if let Some(slot) = last.first_mut() {
            *slot = byte;
        }
    }
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn draw_binary64(a: &[f64], count: usize, tau: &Tau, seed: u64, selected: &mut [u8]) {
    let m = a.len();
    // tau is +inf in the degenerate case, but also when the bisection's upper bound overflowed
    // on a subnormal gradient; only the count tells them apart (as in the numpy reference).
    let positives = if tau.tau.is_infinite() { a.iter().filter(|&&v| v > 0.0).count() } else { m };
    let degenerate = tau.tau.is_infinite() && count >= positives;
    if degenerate {
        let zero_probability = if m > positives { (count - positives) as f64 / (m - positives) as f64 } else { 0.0 };
        draw_bits(a, seed, selected, false, |v, z| {
            let p = if v > 0.0 { 1.0 } else { zero_probability };
            uniform_of(z) < p
        });
        return;
    }
    let t = tau.tau;
    // u is in [0, 1), so `u < min(t a_j, 1)` is `u < t a_j` (NaN, from 0 * inf, selects nothing
    // either way), and a_j = 0 gives 0 or NaN: never taken.
    draw_bits(a, seed, selected, true, |v, z| uniform_of(z) < t * v);
}

/// Q32 draw: pixel j is taken iff the top 32 bits of its SplitMix64 output are below
/// `min(m * q_j, 2^32)`, with `q_j` the Q16 value of `a_j` (recomputed here).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn draw_fixed(a: &[f64], count: usize, tau: &Tau, seed: u64, selected: &mut [u8]) {
    let m = a.len();
    // The fixed-point tau is finite except in the degenerate case; checked like the binary64 one.
    let positives = if tau.tau.is_infinite() { a.iter().filter(|&&v| quantize(v) > 0).count() } else { m };
    let degenerate = tau.tau.is_infinite() && count >= positives;
    if degenerate {
        let zero_probability = if m > positives { (((count - positives) as u64) << 32) / (m - positives) as u64 } else { 0 };
        draw_bits(a, seed, selected, false, |v, z| {
            let p = if quantize(v) > 0 { FIXED_ONE } else { zero_probability };
            (z >> 32) < p
        });
        return;
    }
    let multiplier = tau.multiplier;
    // q_j = 0 where a_j = 0: probability 0, never taken.
    draw_bits(a, seed, selected, true, |v, z| (z >> 32) < (multiplier * quantize(v)).min(FIXED_ONE));
}

/// Q16 quantisation of a whole gradient (the input of [`crate::tau::solve_tau_fixed`]).
pub fn quantize_gradient(a: &[f64], out: &mut [u64]) -> Result<()> {
    check_gradient(a, 0)?;
    need(out, a.len())?;
    for (q, &v) in out.iter_mut().zip(a) {
        *q = quantize(v);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tau::GRADIENT_SCALE;

    #[test]
    fn splitmix64_matches_the_published_sequence() {
        // SplitMix64 seeded with 1234567 (Vigna's reference splitmix64.c).
        assert_eq!(splitmix64(1234567, 0), 6457827717110365317);
        assert_eq!(splitmix64(1234567, 1), 3203168211198807973);
        assert_eq!(splitmix64(1234567, 2), 9817491932198370423);
    }

    #[test]
    fn deterministic_takes_the_largest_with_ties_by_index() {
        let a = [0.5, 0.9, 0.5, 0.1, 0.5, 0.9];
        let mut scratch = [0u64; 6];
        let mut selected = [0u8; 1];
        select_representatives(&a, 3, Draw::Deterministic, Solver::Exact, 64, &mut scratch, &mut selected).unwrap();
        assert_eq!(selected[0], 0b0010_0011);
    }

    #[test]
    fn random_draw_is_reproducible_and_near_budget() {
        let a: Vec<f64> = (0..10_000).map(|j| ((j * 7919) % 1000) as f64 / 1000.0).collect();
        let mut scratch = vec![0u64; a.len()];
        let mut first = vec![0u8; a.len().div_ceil(8)];
        let mut second = first.clone();
        for solver in [Solver::Exact, Solver::Bisection, Solver::Fixed] {
            select_representatives(&a, 2500, Draw::Random { seed: 9 }, solver, 64, &mut scratch, &mut first).unwrap();
            select_representatives(&a, 2500, Draw::Random { seed: 9 }, solver, 64, &mut scratch, &mut second).unwrap();
            assert_eq!(first, second);
            let taken = bitmap::count_ones(&first, a.len()) as f64;
            // Bernoulli sum: standard deviation below sqrt(2500) = 50.
            assert!((taken - 2500.0).abs() < 250.0, "{solver:?}: {taken}");
        }
    }

    /// The per-pixel form of docs/kernel.md §4-5 (the draws before the byte-wise rewrite).
    fn reference_bits(a: &[f64], count: usize, tau: &Tau, solver: Solver, seed: u64) -> Vec<u8> {
        let m = a.len();
        let old_quantize = |v: f64| ((v * GRADIENT_SCALE + 0.5) as u64).min(u32::MAX as u64);
        let positive = |v: f64| if solver == Solver::Fixed { old_quantize(v) > 0 } else { v > 0.0 };
        let positives = a.iter().filter(|&&v| positive(v)).count();
        let degenerate = tau.tau.is_infinite() && count >= positives;
        let mut bits = vec![0u8; m.div_ceil(8)];
        for (j, &v) in a.iter().enumerate() {
            let taken = if solver == Solver::Fixed {
                let p = if degenerate {
                    if positive(v) { FIXED_ONE } else if m > positives { (((count - positives) as u64) << 32) / (m - positives) as u64 } else { 0 }
                } else {
                    (tau.multiplier * old_quantize(v)).min(FIXED_ONE)
                };
                (splitmix64(seed, j as u64) >> 32) < p
            } else {
                let p = if degenerate {
                    if v > 0.0 { 1.0 } else if m > positives { (count - positives) as f64 / (m - positives) as f64 } else { 0.0 }
                } else {
                    crate::tau::min_one(tau.tau * v)
                };
                splitmix64_uniform(seed, j as u64) < p
            };
            if taken {
                bitmap::set(&mut bits, j);
            }
        }
        bits
    }

    #[test]
    fn draws_equal_the_per_pixel_form() {
        let mut state = 7u64;
        for n in [1usize, 5, 8, 13, 64, 999, 4096] {
            let a: Vec<f64> = (0..n)
                .map(|i| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    // Flat runs (whole zero bytes), tiny values (Q16 zero) and a spread.
                    if (i / 16) % 3 == 0 || i % 7 == 0 { 0.0 } else if i % 11 == 0 { 1e-6 } else { (state >> 11) as f64 / (1u64 << 53) as f64 }
                })
                .collect();
            let mut scratch = vec![0u64; n];
            let mut selected = vec![0u8; n.div_ceil(8)];
            for count in [0, 1, n / 4, n / 2, n * 9 / 10, n] {
                for solver in [Solver::Exact, Solver::Bisection, Solver::Fixed] {
                    for seed in [0u64, 3, u64::MAX] {
                        let tau = select_representatives(&a, count, Draw::Random { seed }, solver, 64, &mut scratch, &mut selected).unwrap();
                        assert_eq!(selected, reference_bits(&a, count, &tau, solver, seed), "n={n} K={count} {solver:?} seed {seed}");
                    }
                }
            }
        }
    }

    #[test]
    fn quantize_keeps_its_saturating_semantics() {
        let old = |v: f64| ((v * GRADIENT_SCALE + 0.5) as u64).min(u32::MAX as u64);
        for v in [0.0, -0.0, -1.0, 1e-9, 7.6e-6, 7.7e-6, 0.25, 1.0, 65535.99999, 65536.0, 1e300, f64::INFINITY, f64::NAN, -f64::INFINITY] {
            assert_eq!(quantize(v), old(v), "{v}");
        }
    }

    #[test]
    fn short_bitmap_is_refused_without_writing() {
        let a = [0.5; 20];
        let mut scratch = [0u64; 20];
        let mut selected = [0xAAu8; 2];
        assert_eq!(
            select_representatives(&a, 3, Draw::Deterministic, Solver::Exact, 64, &mut scratch, &mut selected),
            Err(Error::BufferTooShort)
        );
        assert_eq!(selected, [0xAA, 0xAA]);
    }
}
