//! tau, the root of g(tau) = sum_j min(tau a_j, 1) - K (eq. 7-8; docs/kernel.md §4).
//!
//! Three solvers:
//! - [`Solver::Exact`]: the tail sums in integers, found by a selection ([`crate::exact`]).
//! - [`Solver::Bisection`]: the binary search of Appendix B in binary64.
//! - [`Solver::Fixed`]: the same binary search on integers (docs/kernel.md §4b). The gradient is
//!   quantised to Q16 (`a_q = floor(a * 2^16 + 0.5)`), probabilities are Q32 and tau is the
//!   integer multiplier `m` with `p_j = min(m * a_q[j], 2^32)`, so `tau = m * 2^-16`. Integer sums
//!   are exact, so any evaluation order gives the same answer. [`solve_tau_fixed_shift_add`] is the
//!   multiplication-free form of Fig. 13 (each iteration adds `a_q << s` to a running product);
//!   [`solve_tau_fixed`] computes the same products with one multiply each, which is cheaper on a
//!   core that has a multiplier. Both give the same `m` (checked by the tests).

use crate::{check_iterations, need, Error, Result, MAX_PIXELS};

/// Which tau solver to use. The discriminants are the C ABI's codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Solver {
    /// Integer tail sums, the smallest rank that holds (docs/kernel.md §4, "Exact solver").
    Exact = 0,
    /// Binary64 bisection (Appendix B).
    Bisection = 1,
    /// Fixed-point bisection on Q16 gradients and Q32 probabilities (docs/kernel.md §4b).
    Fixed = 2,
}

impl Solver {
    /// The solver for a C ABI code.
    pub fn from_code(code: u32) -> Result<Self> {
        match code {
            0 => Ok(Solver::Exact),
            1 => Ok(Solver::Bisection),
            2 => Ok(Solver::Fixed),
            _ => Err(Error::InvalidArgument),
        }
    }
}

/// A solved tau.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tau {
    /// tau itself; `+inf` in the degenerate case (K at least the number of positive a_j).
    pub tau: f64,
    /// Iterations the solver used (0 for the exact solver and the trivial cases).
    pub iterations: u32,
    /// The fixed-point multiplier m (`tau = m * 2^-16`); 0 unless the solver is [`Solver::Fixed`].
    pub multiplier: u64,
}

impl Tau {
    const fn trivial(tau: f64) -> Self {
        Tau { tau, iterations: 0, multiplier: 0 }
    }
}

/// `numpy.minimum(x, 1.0)`: NaN stays NaN (0 * inf, when tau overflowed to +inf on a subnormal
/// gradient), so a NaN probability selects nothing, as in the numpy reference.
#[inline(always)]
pub(crate) fn min_one(x: f64) -> f64 {
    if x.is_nan() || x < 1.0 {
        x
    } else {
        1.0
    }
}

/// Q32 probability 1.
pub const FIXED_ONE: u64 = 1 << 32;
/// Scale of the Q16 gradient.
pub const GRADIENT_SCALE: f64 = 65536.0;

/// Checks that a gradient of `m` values is non-empty and at most [`MAX_PIXELS`] long
/// ([`Error::InvalidSize`]) and that `count` <= m ([`Error::CountOutOfRange`]): the sizes, checked
/// before any pass over the values.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(crate) fn check_sizes(m: usize, count: usize) -> Result<()> {
    if m == 0 || m > MAX_PIXELS {
        return Err(Error::InvalidSize);
    }
    if count > m {
        return Err(Error::CountOutOfRange);
    }
    Ok(())
}

/// Checks the sizes (1 to [`MAX_PIXELS`] values, `count` at most that many), then that every
/// a_j is finite and non-negative.
pub fn check_gradient(a: &[f64], count: usize) -> Result<()> {
    checked_stats(a, count).map(|_| ())
}

/// What the solvers need to know of a checked gradient, found by the check's own pass.
#[derive(Debug, Clone, Copy)]
pub(crate) struct GradientStats {
    /// #{a_j > 0}.
    pub(crate) positives: usize,
    /// max a_j (0 for an all-zero gradient).
    pub(crate) largest: f64,
}

/// [`check_gradient`], returning the [`GradientStats`] its pass finds on the way.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(crate) fn checked_stats(a: &[f64], count: usize) -> Result<GradientStats> {
    check_sizes(a.len(), count)?;
    all_finite_non_negative(a).ok_or(Error::InvalidGradient)
}

/// The stats of `a` if every value is finite and non-negative (-0.0 included), else `None`.
/// Branch-free arithmetic over four lanes, so that the check vectorises: `v * 0` is NaN exactly
/// for an infinite or NaN v (and a NaN poisons the lane's sum), and the lane minimum catches a
/// negative v. (Eight lanes of four running values would not fit the vector registers.)
#[cfg_attr(feature = "inline-stages", inline(always))]
#[cfg_attr(not(feature = "inline-stages"), inline)]
pub(crate) fn all_finite_non_negative(a: &[f64]) -> Option<GradientStats> {
    const LANES: usize = 4;
    let (mut poison, mut low, mut high, mut positives) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES], [0u64; LANES]);
    let chunks = a.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for lane in 0..LANES {
            let v = chunk[lane];
            poison[lane] += v * 0.0;
            low[lane] = if v < low[lane] { v } else { low[lane] };
            high[lane] = if v > high[lane] { v } else { high[lane] };
            positives[lane] += (v > 0.0) as u64;
        }
    }
    let valid = poison.iter().all(|&p| p == 0.0) && low.iter().all(|&l| l >= 0.0) && rest.iter().all(|v| (0.0..f64::INFINITY).contains(v));
    if !valid {
        return None;
    }
    let mut largest = high.iter().fold(0.0f64, |m, &v| if v > m { v } else { m });
    let mut count = positives.iter().sum::<u64>() as usize;
    for &v in rest {
        count += (v > 0.0) as usize;
        largest = if v > largest { v } else { largest };
    }
    Some(GradientStats { positives: count, largest })
}

/// The Q16 gradient `floor(a * 2^16 + 0.5)`, saturated to `u32::MAX`.
#[inline]
pub fn quantize(a: f64) -> u64 {
    // Truncation toward zero is floor for a non-negative value; `as u32` saturates (a negative
    // value and NaN to 0, 2^32 - 1 and above to u32::MAX), which is the cap.
    (a * GRADIENT_SCALE + 0.5) as u32 as u64
}

/// 2^52: adding it to a binary64 in [0, 2^52) rounds to an integer held in the low mantissa bits.
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// [`quantize`] of a finite non-negative `a` (a checked gradient) without a conversion
/// instruction, so that a loop of it vectorises: x = a * 2^16 + 0.5 (the same rounding), capped
/// at 2^32 - 1; x + 2^52 rounds x to an integer n (exact below 2^52), whose value is the low bits
/// of the sum; floor(x) is n, or n - 1 where the rounding went up.
#[inline(always)]
pub(crate) fn quantize_checked(a: f64) -> u64 {
    let x = a * GRADIENT_SCALE + 0.5;
    let x = if x < 4_294_967_295.0 { x } else { 4_294_967_295.0 };
    let y = x + TWO_52;
    let rounded_up = ((y - TWO_52) > x) as u64;
    y.to_bits() - TWO_52.to_bits() - rounded_up
}

/// Bits of a non-negative binary64 as a key that sorts like the value (`+ 0.0` folds -0 into +0).
#[inline]
pub(crate) fn order_key(a: f64) -> u64 {
    (a + 0.0).to_bits()
}

/// Solves for tau. `scratch` must hold M = `a.len()` words of working memory (its contents on
/// return are unspecified).
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn solve_tau(a: &[f64], count: usize, solver: Solver, iterations: u32, scratch: &mut [u64]) -> Result<Tau> {
    // Every size before the pass over the values.
    check_sizes(a.len(), count)?;
    check_iterations(iterations)?;
    need(scratch, a.len())?;
    let stats = checked_stats(a, count)?;
    solve_tau_checked(a, count, stats, solver, iterations, scratch)
}

/// [`solve_tau`] for a gradient already checked by [`checked_stats`], with what it found.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(crate) fn solve_tau_checked(
    a: &[f64],
    count: usize,
    stats: GradientStats,
    solver: Solver,
    iterations: u32,
    scratch: &mut [u64],
) -> Result<Tau> {
    check_iterations(iterations)?;
    need(scratch, a.len())?;
    if solver == Solver::Fixed {
        // Quantise in a pass that vectorises, then keep the positive values (zeros add nothing
        // to any sum), counting them and finding the smallest.
        let scratch = scratch.get_mut(..a.len()).unwrap_or_default();
        for (slot, &v) in scratch.iter_mut().zip(a) {
            *slot = quantize_checked(v);
        }
        let (mut positives, mut smallest) = (0usize, u64::MAX);
        for i in 0..scratch.len() {
            let value = scratch[i];
            // positives <= i: in bounds (`get_mut`, since the optimiser does not see it and an
            // index would keep a path to a panic), and only entries already read are overwritten.
            if let Some(slot) = scratch.get_mut(positives) {
                *slot = value;
            }
            positives += (value > 0) as usize;
            smallest = smallest.min(if value > 0 { value } else { u64::MAX });
        }
        let search = match FixedSearch::from_stats(count, iterations, positives, smallest) {
            Ok(search) => search,
            Err(trivial) => return Ok(trivial),
        };
        // positives <= scratch.len(); `get_mut` keeps the slice free of a panic path.
        return Ok(search.run_partitioned(scratch.get_mut(..positives).unwrap_or_default()));
    }
    if count == 0 {
        return Ok(Tau::trivial(0.0));
    }
    let GradientStats { positives, largest } = stats;
    if count >= positives {
        return Ok(Tau::trivial(f64::INFINITY));
    }
    match solver {
        // need() above: `get_mut` keeps the slice free of a panic path.
        Solver::Exact => crate::exact::solve_exact(a, count, largest, scratch.get_mut(..a.len()).unwrap_or_default()),
        _ => Ok(solve_bisection(a, count, iterations, scratch.get_mut(..a.len()).unwrap_or_default())),
    }
}


/// min{a_j > 0} (+inf when there is none), over eight lanes: a single running minimum is a
/// chain of dependent compare-and-selects.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn smallest_positive(a: &[f64]) -> f64 {
    let take = |m: f64, v: f64| if v > 0.0 && v < m { v } else { m };
    let mut lanes = [f64::INFINITY; 8];
    let chunks = a.chunks_exact(8);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, &v) in lanes.iter_mut().zip(chunk) {
            *lane = take(*lane, v);
        }
    }
    rest.iter().fold(lanes.iter().fold(f64::INFINITY, |m, &v| take(m, v)), |m, &v| take(m, v))
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn solve_bisection(a: &[f64], count: usize, iterations: u32, scratch: &mut [u64]) -> Tau {
    let smallest = smallest_positive(a);
    let target = count as f64;
    let (mut lo, mut hi) = (0.0f64, 1.0 / smallest);
    let mut mid = hi;
    // The spec fixes the rounding to a sequential raster-order sum of min(mid a_j, 1). Each step
    // is decided instead from an estimate with an error bound (see `bounded_step`) whenever the
    // bound cannot change the decision, and from the sequential sum otherwise. The estimate
    // needs no pass over all pixels: rounding is monotone, so a term with fl(mid a_j) >= 1 stays
    // 1 for every larger mid and one with fl(mid a_j) < 1 stays fl(mid a_j) for every smaller
    // mid, and every later mid lies in [lo, hi]. After `lo = mid` the saturated terms are
    // counted once for all, after `hi = mid` the others are summed (as a_j, times mid later);
    // only the undecided a_j, the window, are partitioned again.
    let mut len = 0usize;
    for &v in a {
        // len <= the index of v < a.len(): in bounds (`get_mut`: an index would keep a panic path).
        if let Some(slot) = scratch.get_mut(len) {
            *slot = v.to_bits();
        }
        len += (v > 0.0) as usize;
    }
    let (mut below_sum, mut saturated) = (0.0f64, 0usize);
    // Some(v) once every undecided value equals v; the window is then classified at once.
    let mut uniform: Option<f64> = None;
    for it in 1..=iterations {
        mid = 0.5 * (lo + hi);
        // A finite mid and finite a_j give no NaN term (0 * inf is the sequential sum's business).
        let scan = if mid.is_finite() {
            let (below, active_sum) = match uniform {
                Some(v) if mid * v < 1.0 => (len, len as f64 * v),
                Some(_) => (0, 0.0),
                None => scan_window(scratch.get(..len).unwrap_or_default(), mid),
            };
            let estimate = mid * (below_sum + active_sum) + (saturated + (len - below)) as f64;
            Some((below, active_sum, estimate))
        } else {
            None
        };
        let step = match scan.and_then(|(_, _, estimate)| bounded_step(estimate, a.len(), target)) {
            Some(step) => step,
            None => {
                let mut expected = 0.0f64;
                for &v in a {
                    expected += min_one(mid * v);
                }
                bisection_step(expected, target)
            }
        };
        match step {
            Step::Stop => return Tau { tau: mid, iterations: it, multiplier: 0 },
            Step::Raise => lo = mid,
            Step::Lower => hi = mid,
        }
        let Some((below, active_sum, _)) = scan else { continue };
        let keep_below = step == Step::Raise;
        if keep_below {
            saturated += len - below;
        } else {
            below_sum += active_sum;
        }
        let kept = if keep_below { below } else { len - below };
        if uniform.is_none() && kept != len {
            let (_, same) = compact_window(scratch.get_mut(..len).unwrap_or_default(), |bits| (mid * f64::from_bits(bits) < 1.0) == keep_below);
            if same {
                uniform = scratch.first().map(|&bits| f64::from_bits(bits));
            }
        }
        len = kept;
    }
    Tau { tau: mid, iterations, multiplier: 0 }
}

/// How many of the window's values (binary64 bits of positive values) have fl(mid v) < 1, and
/// their sum. Branch-free (masks, not selects: the sides interleave unpredictably), over four
/// lanes (one running sum would be a chain of dependent additions).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn scan_window(window: &[u64], mid: f64) -> (usize, f64) {
    const LANES: usize = 4;
    let (mut below, mut sum) = ([0u64; LANES], [0.0f64; LANES]);
    let chunks = window.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for ((count, total), &bits) in below.iter_mut().zip(sum.iter_mut()).zip(chunk) {
            let is_below = (mid * f64::from_bits(bits) < 1.0) as u64;
            *count += is_below;
            *total += f64::from_bits(bits & is_below.wrapping_neg());
        }
    }
    for &bits in rest {
        let is_below = (mid * f64::from_bits(bits) < 1.0) as u64;
        below[0] += is_below;
        sum[0] += f64::from_bits(bits & is_below.wrapping_neg());
    }
    (below.iter().sum::<u64>() as usize, (sum[0] + sum[1]) + (sum[2] + sum[3]))
}

/// Keeps, in place and in order, the values of `window` for which `keep` holds (the write index
/// never passes the read index); returns how many and whether they are all equal.
#[cfg_attr(feature = "inline-stages", inline(always))]
#[cfg_attr(not(feature = "inline-stages"), inline)]
fn compact_window(window: &mut [u64], keep: impl Fn(u64) -> bool) -> (usize, bool) {
    let (mut w, mut low, mut high) = (0usize, u64::MAX, 0u64);
    for i in 0..window.len() {
        let v = window[i];
        let mask = (keep(v) as u64).wrapping_neg();
        // w <= i, which the optimiser does not see: `get_mut` has no panic path.
        if let Some(slot) = window.get_mut(w) {
            *slot = v;
        }
        w += (mask & 1) as usize;
        low = low.min(v | !mask);
        high = high.max(v & mask);
    }
    (w, w > 0 && low == high)
}

/// What one bisection step does with its midpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    /// |g| <= 0.5: mid is tau.
    Stop,
    /// g < 0: lo = mid.
    Raise,
    /// otherwise (g > 0.5 or NaN): hi = mid.
    Lower,
}

/// The step for the sum `expected` (docs/kernel.md §4): `g = expected - K`.
#[inline]
fn bisection_step(expected: f64, target: f64) -> Step {
    let g = expected - target;
    if g.abs() <= 0.5 {
        Step::Stop
    } else if g < 0.0 {
        Step::Raise
    } else {
        Step::Lower
    }
}

/// The step of the sequential sum S of the n terms `min(fl(mid a_j), 1)`, decided from an
/// estimate E of the same exact sum T, or `None` when the sequential sum is needed.
///
/// E is `fl(fl(mid * A) + N)` with A a binary64 sum (any order) of the unsaturated a_j and N the
/// number of saturated terms (1 each). A recursive sum of n non-negative terms is within
/// `gamma_n T` of their exact sum (Higham, Accuracy and Stability of Numerical Algorithms,
/// eq. 4.4: `gamma_n = n u / (1 - n u)`, u = 2^-53), and each of the few further roundings (the
/// terms fl(mid a_j) against mid * a_j, the product, the final sum) adds at most u T; subnormal
/// terms add at most 2^-1074 each. So |E - S| <= (2 n + 4) u T + n 2^-1074, and `bound` is four
/// times that. The step is a monotone function of the sum (`fl(S - K)` is monotone, and the
/// three outcomes are consecutive ranges of g), so when both ends of [E - bound, E + bound] give
/// the same step, S gives it too.
#[cfg_attr(feature = "inline-stages", inline(always))]
#[cfg_attr(not(feature = "inline-stages"), inline)]
fn bounded_step(estimate: f64, n: usize, target: f64) -> Option<Step> {
    let bound = estimate * ((n + 8) as f64 * (1.0 / 1_125_899_906_842_624.0)) // (n + 8) 2^-50
        + n as f64 * f64::MIN_POSITIVE;
    if !(estimate.is_finite() && bound.is_finite()) {
        return None;
    }
    let (low, high) = (bisection_step(estimate - bound, target), bisection_step(estimate + bound, target));
    if low == high {
        Some(low)
    } else {
        None
    }
}

/// The fixed-point bisection on an already quantised gradient (docs/kernel.md §4b).
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn solve_tau_fixed(quantized: &[u64], count: usize, iterations: u32) -> Result<Tau> {
    let search = FixedSearch::new(quantized, count, iterations)?;
    let search = match search {
        Ok(search) => search,
        Err(trivial) => return Ok(trivial),
    };
    Ok(search.run(|mid| expected_fixed(quantized, mid)))
}

#[inline]
fn expected_fixed(quantized: &[u64], mid: u64) -> u64 {
    // Both factors are below 2^32 (mid < hi <= 2^32, q <= 2^32 - 1); saying so lets the compiler
    // use a 32x32 -> 64-bit multiply.
    let mid = mid as u32 as u64;
    quantized.iter().map(|&q| ((q as u32 as u64) * mid).min(FIXED_ONE)).sum()
}

/// The multiplication-free form of the fixed-point bisection (Appendix B, Fig. 13): every
/// iteration adds `a_q << s` to the running products of the lower bound instead of multiplying.
/// `lower` and `trial` are caller-provided state of M words each. Gives the same result as
/// [`solve_tau_fixed`].
pub fn solve_tau_fixed_shift_add(
    quantized: &[u64],
    count: usize,
    iterations: u32,
    lower: &mut [u64],
    trial: &mut [u64],
) -> Result<Tau> {
    let m = quantized.len();
    need(lower, m)?;
    need(trial, m)?;
    let search = match FixedSearch::new(quantized, count, iterations)? {
        Ok(search) => search,
        Err(trivial) => return Ok(trivial),
    };
    let (mut lower, mut trial) = (&mut lower[..m], &mut trial[..m]);
    lower.fill(0);
    let target = count as u64 * FIXED_ONE;
    let (mut lo, mut hi) = (0u64, 1u64 << search.exponent);
    let mut shift = search.exponent;
    let mut mid = hi;
    for it in 1..=iterations {
        shift -= 1;
        mid = lo + (1u64 << shift);
        let mut expected = 0u64;
        for ((t, &l), &q) in trial.iter_mut().zip(lower.iter()).zip(quantized) {
            *t = (l + (q << shift)).min(FIXED_ONE);
            expected += *t;
        }
        if expected.abs_diff(target) <= FIXED_ONE / 2 {
            return Ok(search.fixed(mid, it));
        }
        if expected < target {
            lo = mid;
            core::mem::swap(&mut lower, &mut trial);
        } else {
            hi = mid;
        }
        if hi - lo <= 1 {
            return Ok(search.fixed(mid, it));
        }
    }
    Ok(search.fixed(mid, iterations))
}

/// How many of `window` are below `threshold`, and their sum. Branch-free: the sides interleave
/// unpredictably.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn scan_fixed(window: &[u64], threshold: u64) -> (usize, u128) {
    let (mut below, mut sum) = (0usize, 0u128);
    for &v in window {
        let is_below = (v < threshold) as u64;
        below += is_below as usize;
        sum += (v & is_below.wrapping_neg()) as u128;
    }
    (below, sum)
}

struct FixedSearch {
    count: usize,
    iterations: u32,
    /// hi = 2^exponent is the smallest power of two with hi * min{a_q > 0} >= 2^32.
    exponent: u32,
}

impl FixedSearch {
    /// `Ok(Err(tau))` for the trivial cases (K = 0, degenerate), `Ok(Ok(search))` otherwise.
    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn new(quantized: &[u64], count: usize, iterations: u32) -> Result<core::result::Result<Self, Tau>> {
        check_sizes(quantized.len(), count)?;
        check_iterations(iterations)?;
        if quantized.iter().any(|&q| q > u32::MAX as u64) {
            return Err(Error::InvalidGradient);
        }
        let positives = quantized.iter().filter(|&&q| q > 0).count();
        let smallest = quantized.iter().copied().filter(|&q| q > 0).min().unwrap_or(u64::MAX);
        Ok(Self::from_stats(count, iterations, positives, smallest))
    }

    /// The search for `count` among values with `positives` non-zero ones, the smallest of
    /// which is `smallest`; `Err(tau)` for the trivial cases (K = 0, degenerate).
    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn from_stats(count: usize, iterations: u32, positives: usize, smallest: u64) -> core::result::Result<Self, Tau> {
        if count == 0 {
            return Err(Tau::trivial(0.0));
        }
        if count >= positives {
            return Err(Tau::trivial(f64::INFINITY));
        }
        let mut exponent = 0u32;
        while (smallest << exponent) < FIXED_ONE {
            exponent += 1;
        }
        Ok(FixedSearch { count, iterations, exponent })
    }

    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn fixed(&self, multiplier: u64, iterations: u32) -> Tau {
        Tau { tau: multiplier as f64 / GRADIENT_SCALE, iterations, multiplier }
    }

    /// [`Self::run`] with the sums `sum_j min(mid * q_j, 2^32)` over the positive values `q`
    /// (reordered in place) evaluated on a shrinking window.
    ///
    /// `mid * q >= 2^32` iff `q >= c(mid) = ceil(2^32 / mid)`, and c decreases with mid. Every
    /// later mid lies strictly between lo and hi, so after `lo = mid` the values `q >= c(mid)`
    /// saturate for the rest of the search (their terms are 2^32), and after `hi = mid` the values
    /// `q < c(mid)` stay unsaturated (their terms are mid * q, summed as mid * (sum of q)). Each
    /// iteration partitions only the values still undecided, so the work shrinks with the
    /// bracket. The integer sums are exact, so every iteration sees the same sum as the direct
    /// form and the search takes the same steps.
    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn run_partitioned(&self, q: &mut [u64]) -> Tau {
        let target = self.count as u64 * FIXED_ONE;
        let (mut lo, mut hi) = (0u64, 1u64 << self.exponent);
        let mut mid = hi;
        // Undecided values are q[..len]; below_sum sums those known below saturation and
        // saturated counts those known saturated.
        let mut len = q.len();
        let (mut below_sum, mut saturated) = (0u128, 0u128);
        // Some(v) once every undecided value equals v (many equal gradients: flat slopes of a
        // quantised depth map); the window is then summed without a pass.
        let mut uniform: Option<u64> = None;
        for it in 1..=self.iterations {
            mid = (lo + hi) >> 1;
            let threshold = if mid == 0 { u64::MAX } else { FIXED_ONE.div_ceil(mid) };
            let (below, active_sum) = match uniform {
                Some(v) if v < threshold => (len, len as u128 * v as u128),
                Some(_) => (0, 0),
                None => scan_fixed(q.get(..len).unwrap_or_default(), threshold),
            };
            let sum = mid as u128 * (below_sum + active_sum) + FIXED_ONE as u128 * (saturated + (len - below) as u128);
            // At most M * 2^32 < 2^64: the same value as the direct form's u64 sum.
            let sum = sum as u64;
            if sum.abs_diff(target) <= FIXED_ONE / 2 {
                return self.fixed(mid, it);
            }
            let keep_below = sum < target;
            if keep_below {
                lo = mid;
                saturated += (len - below) as u128;
            } else {
                hi = mid;
                below_sum += active_sum;
            }
            let kept = if keep_below { below } else { len - below };
            if uniform.is_none() && kept != len {
                let (_, same) = compact_window(q.get_mut(..len).unwrap_or_default(), |v| (v < threshold) == keep_below);
                if same {
                    uniform = q.first().copied();
                }
            }
            len = kept;
            if hi - lo <= 1 {
                return self.fixed(mid, it);
            }
        }
        self.fixed(mid, self.iterations)
    }

    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn run(&self, expected: impl Fn(u64) -> u64) -> Tau {
        let target = self.count as u64 * FIXED_ONE;
        let (mut lo, mut hi) = (0u64, 1u64 << self.exponent);
        let mut mid = hi;
        for it in 1..=self.iterations {
            mid = (lo + hi) >> 1;
            let sum = expected(mid);
            if sum.abs_diff(target) <= FIXED_ONE / 2 {
                return self.fixed(mid, it);
            }
            if sum < target {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1 {
                return self.fixed(mid, it);
            }
        }
        self.fixed(mid, self.iterations)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg_gradient(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|i| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if i % 5 == 0 { 0.0 } else { (s >> 11) as f64 / (1u64 << 53) as f64 }
            })
            .collect()
    }

    fn expected_count(a: &[f64], tau: f64) -> f64 {
        a.iter().map(|&v| (tau * v).min(1.0)).sum()
    }

    #[test]
    fn all_solvers_meet_the_budget() {
        let a = lcg_gradient(4000, 3);
        let mut scratch = vec![0u64; a.len()];
        for count in [1, 17, 500, 2000, 3100] {
            for solver in [Solver::Exact, Solver::Bisection, Solver::Fixed] {
                let tau = solve_tau(&a, count, solver, 64, &mut scratch).unwrap();
                let got = expected_count(&a, tau.tau);
                let tolerance = if solver == Solver::Exact { 1e-6 } else { 0.5 + 1e-3 * count as f64 };
                assert!((got - count as f64).abs() <= tolerance, "{solver:?} K={count}: {got}");
            }
        }
    }

    #[test]
    fn shift_add_form_equals_multiply_form() {
        let a = lcg_gradient(3000, 11);
        let quantized: Vec<u64> = a.iter().map(|&v| quantize(v)).collect();
        let (mut lower, mut trial) = (vec![0u64; a.len()], vec![0u64; a.len()]);
        for count in [1, 10, 300, 1500, 2399, 2400] {
            for iterations in [1, 5, 64] {
                let mul = solve_tau_fixed(&quantized, count, iterations).unwrap();
                let add = solve_tau_fixed_shift_add(&quantized, count, iterations, &mut lower, &mut trial).unwrap();
                assert_eq!(mul, add, "K={count} iterations={iterations}");
            }
        }
    }

    #[test]
    fn partitioned_search_equals_the_direct_sums() {
        let mut state = 99u64;
        for n in [2usize, 7, 64, 1000, 5003] {
            let a: Vec<f64> = (0..n)
                .map(|i| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    match i % 9 {
                        0 => 0.0,
                        1 => 0.25,
                        2 => 1e-5,
                        3 => 70000.0,
                        _ => (state >> (11 + i % 40)) as f64 / (1u64 << 53) as f64,
                    }
                })
                .collect();
            let quantized: Vec<u64> = a.iter().map(|&v| quantize(v)).collect();
            let mut scratch = vec![0u64; n];
            for count in [1, 2, n / 3, n / 2, n * 3 / 4, n - 1] {
                for iterations in [1, 3, 64] {
                    let direct = solve_tau_fixed(&quantized, count, iterations).unwrap();
                    let partitioned = solve_tau(&a, count, Solver::Fixed, iterations, &mut scratch).unwrap();
                    assert_eq!(direct, partitioned, "n={n} K={count} iterations={iterations}");
                }
            }
        }
    }

    #[test]
    fn bisection_equals_the_sequential_form() {
        // The bisection of docs/kernel.md §4 with every sum sequential.
        fn reference(a: &[f64], count: usize, iterations: u32) -> Tau {
            let smallest = a.iter().copied().filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min);
            let (mut lo, mut hi) = (0.0f64, 1.0 / smallest);
            let mut mid = hi;
            for it in 1..=iterations {
                mid = 0.5 * (lo + hi);
                let mut expected = 0.0f64;
                for &v in a {
                    expected += min_one(mid * v);
                }
                let g = expected - count as f64;
                if g.abs() <= 0.5 {
                    return Tau { tau: mid, iterations: it, multiplier: 0 };
                }
                if g < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            Tau { tau: mid, iterations, multiplier: 0 }
        }
        for (n, seed) in [(10usize, 1u64), (333, 2), (4000, 3), (20000, 4)] {
            let a = lcg_gradient(n, seed);
            let mut scratch = vec![0u64; n];
            for count in [1, 2, n / 10, n / 3, n * 7 / 10] {
                for iterations in [1, 4, 64] {
                    let got = solve_tau(&a, count, Solver::Bisection, iterations, &mut scratch).unwrap();
                    assert_eq!(got, reference(&a, count, iterations), "n={n} K={count} iterations={iterations}");
                }
            }
        }
        // Subnormal smallest value: hi overflows to +inf and the sums are NaN.
        let a = [0.0, 5e-324, 0.5, 0.25];
        let mut scratch = [0u64; 4];
        assert_eq!(solve_tau(&a, 1, Solver::Bisection, 64, &mut scratch).unwrap(), reference(&a, 1, 64));
    }

    #[test]
    fn checked_quantisation_equals_quantize() {
        let mut values = vec![0.0, -0.0, 1e-9, 7.62939453125e-6, 1.5 / 65536.0, 2.5 / 65536.0, 0.25, 1.0, 65535.99999, 65535.999999999, 65536.0, 1e300, f64::MAX];
        let mut state = 3u64;
        for i in 0..20000 {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            values.push((state >> 11) as f64 / (1u64 << 53) as f64 * [1e-4, 1.0, 3.0, 70000.0][i % 4]);
            // Halfway points of the scaled value, the integers, and their neighbours.
            let k = (state >> 40) as f64;
            for x in [(k + 0.5) / 65536.0, (k - 0.5) / 65536.0, k / 65536.0] {
                values.extend([x, f64::from_bits(x.to_bits() + 1), f64::from_bits(x.to_bits().saturating_sub(1))]);
            }
        }
        for v in values {
            assert_eq!(quantize_checked(v), quantize(v), "{v}");
        }
    }

    #[test]
    fn degenerate_and_trivial_cases() {
        let a = [0.0, 0.5, 0.0, 0.25];
        let mut scratch = [0u64; 4];
        for solver in [Solver::Exact, Solver::Bisection, Solver::Fixed] {
            assert_eq!(solve_tau(&a, 0, solver, 64, &mut scratch).unwrap().tau, 0.0);
            assert_eq!(solve_tau(&a, 2, solver, 64, &mut scratch).unwrap().tau, f64::INFINITY);
            assert_eq!(solve_tau(&a, 5, solver, 64, &mut scratch), Err(Error::CountOutOfRange));
        }
    }

    #[test]
    fn gradient_check_sees_every_position() {
        let mut scratch = vec![0u64; 37];
        for bad in [f64::NAN, -1.0, -1e-300, f64::INFINITY, f64::NEG_INFINITY] {
            for at in [0usize, 5, 7, 8, 31, 32, 36] {
                let mut a = vec![0.25; 37];
                a[at] = bad;
                assert_eq!(solve_tau(&a, 1, Solver::Exact, 64, &mut scratch), Err(Error::InvalidGradient), "{bad} at {at}");
            }
        }
        let mut a = vec![0.25; 37];
        a[3] = -0.0;
        a[20] = f64::MAX;
        assert!(solve_tau(&a, 1, Solver::Exact, 64, &mut scratch).is_ok());
    }

    #[test]
    fn bad_gradients_and_buffers_are_refused() {
        let mut scratch = [0u64; 3];
        for bad in [f64::NAN, -1.0, f64::INFINITY] {
            assert_eq!(solve_tau(&[0.1, bad, 0.2], 1, Solver::Exact, 64, &mut scratch), Err(Error::InvalidGradient));
        }
        assert_eq!(solve_tau(&[0.1, 0.3, 0.2], 1, Solver::Exact, 0, &mut scratch), Err(Error::InvalidIterations));
        assert_eq!(solve_tau(&[0.1, 0.3, 0.2], 1, Solver::Exact, 64, &mut scratch[..2]), Err(Error::BufferTooShort));
    }

    #[test]
    fn iteration_limits_above_the_maximum_are_refused_before_any_iteration() {
        let a = [0.1, 0.3, 0.2];
        let q = [6554u64, 19661, 13107];
        let (mut scratch, mut lower, mut trial) = ([0u64; 3], [0u64; 3], [0u64; 3]);
        for iterations in [0, crate::MAX_ITERATIONS + 1, u32::MAX] {
            for solver in [Solver::Exact, Solver::Bisection, Solver::Fixed] {
                assert_eq!(solve_tau(&a, 1, solver, iterations, &mut scratch), Err(Error::InvalidIterations));
            }
            assert_eq!(solve_tau_fixed(&q, 1, iterations), Err(Error::InvalidIterations));
            assert_eq!(solve_tau_fixed_shift_add(&q, 1, iterations, &mut lower, &mut trial), Err(Error::InvalidIterations));
        }
    }

    #[test]
    fn the_iteration_cap_is_past_the_point_where_the_bisection_stops_moving() {
        // The longest searches: hi = 1 / min a_j = 2^1022 halves down to a root near 1e-300,
        // and a subnormal minimum (hi = +inf, g = NaN) that never stops.
        let mut wide = [1e300; 10];
        wide[0] = f64::MIN_POSITIVE;
        let mut subnormal = [0.5; 10];
        subnormal[3] = 1e-310;
        let mut scratch = [0u64; 10];
        for (a, count) in [(wide, 5), (subnormal, 4)] {
            let capped = solve_tau(&a, count, Solver::Bisection, crate::MAX_ITERATIONS, &mut scratch).unwrap();
            let earlier = solve_tau(&a, count, Solver::Bisection, 2200, &mut scratch).unwrap();
            assert_eq!(earlier.tau.to_bits(), capped.tau.to_bits(), "{a:?}");
            assert!(capped.tau.is_infinite() || capped.iterations < 2200, "{capped:?}");
            let fixed = solve_tau(&a, count, Solver::Fixed, crate::MAX_ITERATIONS, &mut scratch).unwrap();
            assert!(fixed.iterations <= 33, "{fixed:?}");
        }
        let long = solve_tau(&wide, 5, Solver::Bisection, crate::MAX_ITERATIONS, &mut scratch).unwrap();
        assert!(long.iterations > 1000, "{long:?}");
    }
}
