//! Gradient magnitude of the pilot image (eq. 5; docs/kernel.md §2).

use crate::{need, pixel_count, Error, Result};

/// `a = sqrt(gx*gx + gy*gy)` of the `height` x `width` image `x` (row-major) into `out`, with the
/// differences of MATLAB/numpy `gradient` at unit spacing: central `(x[+1] - x[-1]) / 2` inside,
/// one-sided at the borders, zero along an axis of length 1. A no-return (NaN) is unknown and
/// takes the place of the image's outside: a known pixel beside one takes the one-sided
/// difference towards its known neighbour (0 with none on that axis), and an unknown pixel has
/// gradient 0. The square root is single precision ([`magnitude_of`], docs/kernel.md §2 v1.2).
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn gradient_magnitude(x: &[f64], height: usize, width: usize, out: &mut [f64]) -> Result<()> {
    let n = pixel_count(height, width)?;
    if x.len() != n {
        return Err(Error::SizeMismatch);
    }
    need(out, n)?;
    // Without NaN (the usual case) no row needs looking at for unknown samples.
    let all_finite = finite(x);
    // Slices by `get`: in bounds by the checks above, which the optimiser does not carry into
    // the loop (an index would keep a path to a panic).
    let out = out.get_mut(..n).ok_or(Error::SizeMismatch)?;
    let row = |i: usize| x.get(i * width..(i + 1) * width).unwrap_or(&[]);
    // How many unknown samples each row holds, found (with the check for infinities) a row ahead.
    let unknowns = |i: usize| if all_finite || i >= height { Some(0) } else { unknown_count(row(i)) };
    let (mut above, mut here) = (0usize, unknowns(0).ok_or(Error::InvalidPilot)?);
    for r in 0..height {
        let below = unknowns(r + 1).ok_or(Error::InvalidPilot)?;
        let Some(out_row) = out.get_mut(r * width..(r + 1) * width) else {
            return Err(Error::SizeMismatch);
        };
        // A row outside the image is unknown; the four cases are separate loops so that the
        // interior needs no test of whether a neighbour row exists. An interior row whose
        // samples and neighbours are all known (most) takes the plain differences: the values
        // the selects would pick, in fewer instructions. One with a few unknown samples around
        // takes them too, and then the general form at the pixels whose differences read an
        // unknown sample; with many, the general form throughout.
        let unknown_around = above + here + below;
        match (r > 0, r + 1 < height) {
            (true, true) if width >= 2 && unknown_around.saturating_mul(PATCH_SHARE) <= width => {
                let (up, down) = (row(r - 1), row(r + 1));
                known_interior_row(up, row(r), down, out_row);
                if unknown_around > 0 {
                    patch_unknown_neighbours([(up, above > 0), (row(r), here > 0), (down, below > 0)], out_row);
                }
            }
            (true, true) => row_magnitudes::<true, true>(row(r - 1), row(r), row(r + 1), out_row),
            (false, true) => row_magnitudes::<false, true>(row(r), row(r), row(r + 1), out_row),
            (true, false) => row_magnitudes::<true, false>(row(r - 1), row(r), row(r), out_row),
            (false, false) => row_magnitudes::<false, false>(row(r), row(r), row(r), out_row),
        }
        (above, here) = (here, below);
    }
    Ok(())
}

/// An interior row is patched pixel by pixel while its three rows hold at most one unknown
/// sample per this many columns; beyond that, each unknown sample's scalar repairs (up to five
/// pixels) cost more than the general form's selects over the whole row.
const PATCH_SHARE: usize = 8;

/// The magnitude `a` of the squared sum `s = gx*gx + gy*gy` (docs/kernel.md §2, v1.2): the
/// binary32 square root of s rounded to binary32, widened back (exactly) to binary64. IEEE 754
/// rounds the narrowing (to nearest, ties to even) and the square root correctly, so every
/// implementation, numpy's `np.sqrt(s.astype(np.float32))` included, gives the same bits; four
/// lanes of it take one SSE2 instruction where two binary64 lanes take one of about twice the
/// cost. s above the binary32 range becomes +inf (a gradient the tau solvers refuse).
#[inline(always)]
pub(crate) fn magnitude_of(squared: f64) -> f64 {
    sqrt_f32(squared as f32) as f64
}

/// The binary32 square root (correctly rounded, as IEEE 754 requires).
#[inline(always)]
fn sqrt_f32(x: f32) -> f32 {
    #[cfg(any(test, feature = "std"))]
    {
        x.sqrt()
    }
    #[cfg(not(any(test, feature = "std")))]
    {
        libm::sqrtf(x)
    }
}

/// [`row_magnitudes`] of an interior row at least two wide whose samples and both neighbour
/// rows are all known: central differences inside, one-sided at the two ends.
#[inline(always)]
fn known_interior_row(up: &[f64], here: &[f64], down: &[f64], out: &mut [f64]) {
    let width = here.len();
    // Four rows of one width (the caller's); the test lets the optimiser drop the reads' checks.
    if width < 2 || up.len() != width || down.len() != width || out.len() != width {
        return;
    }
    let at = |gx: f64, gy: f64| magnitude_of(gx * gx + gy * gy);
    // Zipped iterators, not indices: the optimiser keeps index checks on c + 2 and c + 1.
    let ends = |c: usize, left: usize, right: usize| {
        let value = |row: &[f64], i: usize| row.get(i).copied().unwrap_or(0.0);
        at(value(here, right) - value(here, left), (value(down, c) - value(up, c)) / 2.0)
    };
    let (first, last) = (ends(0, 0, 1), ends(width - 1, width - 2, width - 1));
    let interior = here.iter().zip(here.iter().skip(2)).zip(up.iter().skip(1).zip(down.iter().skip(1)));
    for (slot, ((&left, &right), (&above, &below))) in out.iter_mut().skip(1).zip(interior) {
        *slot = at((right - left) / 2.0, (below - above) / 2.0);
    }
    if let Some(slot) = out.first_mut() {
        *slot = first;
    }
    if let Some(slot) = out.last_mut() {
        *slot = last;
    }
}

/// Redoes, with the general form, the magnitudes of an interior row (filled by
/// [`known_interior_row`]) whose differences read an unknown sample: an unknown pixel and its
/// left and right neighbours, and the pixels below and above an unknown one. `rows` are the rows
/// above, here and below, each with whether it holds an unknown sample; those that do are
/// searched eight samples at a time, so that a stretch without unknowns costs one vector test.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn patch_unknown_neighbours(rows: [(&[f64], bool); 3], out: &mut [f64]) {
    let [(up, _), (here, _), (down, _)] = rows;
    let width = here.len();
    if up.len() != width || down.len() != width || out.len() != width {
        return;
    }
    let value = |row: &[f64], c: usize| row.get(c).copied().unwrap_or(f64::NAN);
    let mut redo = |c: usize| {
        let centre = value(here, c);
        let left = if c > 0 { value(here, c - 1) } else { f64::NAN };
        let magnitude = pixel_magnitude(centre, axis_difference(left, centre, value(here, c + 1)),
                                        axis_difference(value(up, c), centre, value(down, c)));
        if let Some(slot) = out.get_mut(c) {
            *slot = magnitude;
        }
    };
    for (which, (samples, has_unknown)) in rows.into_iter().enumerate() {
        if !has_unknown {
            continue;
        }
        for (chunk, group) in samples.chunks(8).enumerate() {
            if !group.iter().fold(false, |any, v| any | v.is_nan()) {
                continue;
            }
            for (c, v) in group.iter().enumerate().map(|(i, v)| (chunk * 8 + i, v)) {
                if !v.is_nan() {
                    continue;
                }
                // Above or below: the pixel's vertical difference. Here: its own gradient (0)
                // and its neighbours' horizontal differences.
                if which == 1 {
                    for neighbour in c.saturating_sub(1)..(c + 2).min(width) {
                        redo(neighbour);
                    }
                } else {
                    redo(c);
                }
            }
        }
    }
}

/// The difference at `here` along one axis from its neighbours `previous` and `following` (NaN:
/// unknown, or outside the image): `(following - previous) / 2` when both are known, the
/// one-sided `following - here` or `here - previous` when one is, 0 when neither is (for a known
/// `here`). Selects, not branches, so that a row of them vectorises: an unknown neighbour stands
/// in as `here`, and the difference is halved (exactly) only when both are known.
#[inline(always)]
pub(crate) fn axis_difference(previous: f64, here: f64, following: f64) -> f64 {
    let (has_previous, has_following) = (!previous.is_nan(), !following.is_nan());
    let (previous, following) = (if has_previous { previous } else { here }, if has_following { following } else { here });
    let scale = if has_previous && has_following { 0.5 } else { 1.0 };
    (following - previous) * scale
}

/// `gx*gx + gy*gy` at a pixel of value `here`, 0 where it is unknown (NaN).
#[inline(always)]
fn pixel_square(here: f64, gx: f64, gy: f64) -> f64 {
    let square = gx * gx + gy * gy;
    if here.is_nan() {
        0.0
    } else {
        square
    }
}

/// [`magnitude_of`] the squared sum at a pixel of value `here`, 0 where it is unknown (NaN).
#[inline(always)]
pub(crate) fn pixel_magnitude(here: f64, gx: f64, gy: f64) -> f64 {
    magnitude_of(pixel_square(here, gx, gy))
}

/// One row's magnitudes in the general form; `UP` / `DOWN`: whether the row above / below is
/// inside the image (the slices stand in for an absent one and are not read). The interior
/// columns go through zipped iterators, so that they vectorise; the two end columns, whose
/// outside neighbour is unknown, are done on their own.
#[inline(always)]
fn row_magnitudes<const UP: bool, const DOWN: bool>(up: &[f64], here: &[f64], down: &[f64], out: &mut [f64]) {
    let width = here.len();
    // As in known_interior_row: one width for all, so that the reads need no checks.
    if width == 0 || up.len() != width || down.len() != width || out.len() != width {
        return;
    }
    let vertical = |above: f64, centre: f64, below: f64| {
        axis_difference(if UP { above } else { f64::NAN }, centre, if DOWN { below } else { f64::NAN })
    };
    // Reads by `get` at the two ends only (NaN outside the row, which the width test rules out).
    let value = |row: &[f64], c: usize| row.get(c).copied().unwrap_or(f64::NAN);
    let end = |c: usize, left: f64, right: f64| {
        let centre = value(here, c);
        pixel_magnitude(centre, axis_difference(left, centre, right), vertical(value(up, c), centre, value(down, c)))
    };
    if width == 1 {
        if let Some(slot) = out.first_mut() {
            *slot = end(0, f64::NAN, f64::NAN);
        }
        return;
    }
    let (first, last) = (end(0, f64::NAN, value(here, 1)), end(width - 1, value(here, width - 2), f64::NAN));
    let centres = here.iter().skip(1).zip(up.iter().skip(1).zip(down.iter().skip(1)));
    let interior = here.iter().zip(here.iter().skip(2)).zip(centres);
    for (slot, ((&left, &right), (&centre, (&above, &below)))) in out.iter_mut().skip(1).zip(interior) {
        *slot = pixel_magnitude(centre, axis_difference(left, centre, right), vertical(above, centre, below));
    }
    if let Some(slot) = out.first_mut() {
        *slot = first;
    }
    if let Some(slot) = out.last_mut() {
        *slot = last;
    }
}

/// Whether every value is finite (no NaN, no infinity): `v * 0` is NaN exactly for the others.
/// Branch-free over eight lanes, so that it vectorises.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn finite(x: &[f64]) -> bool {
    let mut poison = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (p, &v) in poison.iter_mut().zip(chunk) {
            *p += v * 0.0;
        }
    }
    poison.iter().all(|&p| p == 0.0) && rest.iter().all(|v| v.is_finite())
}

/// How many values are NaN, or None when one is infinite. Branch-free binary64 arithmetic over
/// eight lanes, so that it vectorises: with NaN folded to 0, `v * 0` is NaN exactly for an
/// infinite v; the count is a sum of ones (exact: a row is far shorter than 2^53).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn unknown_count(x: &[f64]) -> Option<usize> {
    let (mut poison, mut nans) = ([0.0f64; 8], [0.0f64; 8]);
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for chunk in chunks {
        for ((p, count), &v) in poison.iter_mut().zip(nans.iter_mut()).zip(chunk) {
            let unknown = v.is_nan();
            *p += if unknown { 0.0 } else { v } * 0.0;
            *count += if unknown { 1.0 } else { 0.0 };
        }
    }
    if !poison.iter().all(|&p| p == 0.0) || rest.iter().any(|v| v.is_infinite()) {
        return None;
    }
    Some(nans.iter().sum::<f64>() as usize + rest.iter().filter(|v| v.is_nan()).count())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_has_unit_gradient_and_an_unknown_sample_is_like_the_outside() {
        let x = [0.0, 1.0, 2.0, 0.0, 1.0, 2.0];
        let mut a = [9.0; 6];
        gradient_magnitude(&x, 2, 3, &mut a).unwrap();
        assert_eq!(a, [1.0; 6]);
        // The unknown corner has gradient 0; beside it, the axis towards it has no difference
        // ((0, 1): across 0, down 0.25 - 1; (1, 0): across 0.25 - 0.5, up 0), and the far
        // corner keeps both one-sided differences.
        let x = [f64::NAN, 1.0, 0.5, 0.25];
        gradient_magnitude(&x, 2, 2, &mut a[..4]).unwrap();
        assert_eq!(a[0], 0.0);
        assert_eq!(a[1], 0.75);
        assert_eq!(a[2], 0.25);
        assert_eq!(a[3], libm::sqrtf((0.25f64 * 0.25 + 0.75 * 0.75) as f32) as f64);
        // A sample whose neighbours on both axes are unknown has no difference at all.
        let x = [f64::NAN, 3.0, f64::NAN, 7.0];
        gradient_magnitude(&x, 1, 4, &mut a[..4]).unwrap();
        assert_eq!(&a[..4], &[0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn the_magnitude_is_the_binary32_root_of_the_rounded_square() {
        // 2 is no binary32 square: the root of its binary32 rounding, widened, is not f64's root.
        assert_eq!(magnitude_of(2.0), 1.414_213_538_169_860_8);
        assert_ne!(magnitude_of(2.0), 2f64.sqrt());
        assert_eq!(magnitude_of(0.0), 0.0);
        assert_eq!(magnitude_of(0.25), 0.5);
        // Beyond binary32's range the square rounds to +inf, below its subnormals to 0.
        assert_eq!(magnitude_of(1e39), f64::INFINITY);
        assert_eq!(magnitude_of(1e-46), 0.0);
    }

    /// The general form at every pixel, one by one: what the fast paths must reproduce.
    fn per_pixel(x: &[f64], height: usize, width: usize) -> Vec<f64> {
        let at = |r: isize, c: isize| {
            if r < 0 || c < 0 || r >= height as isize || c >= width as isize { f64::NAN } else { x[r as usize * width + c as usize] }
        };
        let mut out = vec![0.0; height * width];
        for r in 0..height as isize {
            for c in 0..width as isize {
                let here = at(r, c);
                let (gx, gy) = (axis_difference(at(r, c - 1), here, at(r, c + 1)), axis_difference(at(r - 1, c), here, at(r + 1, c)));
                out[r as usize * width + c as usize] = pixel_magnitude(here, gx, gy);
            }
        }
        out
    }

    #[test]
    fn rows_beside_few_or_many_unknowns_equal_the_general_form() {
        let mut state = 11u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for (height, width) in [(1usize, 1usize), (1, 9), (7, 1), (2, 2), (5, 17), (23, 40), (40, 23)] {
            // None, one in a hundred (patched rows), a third (the general form) and all unknown.
            for share in [0.0, 0.01, 0.05, 0.33, 1.0] {
                let x: Vec<f64> = (0..height * width).map(|_| if next() < share { f64::NAN } else { (next() * 8.0).floor() / 8.0 }).collect();
                let mut a = vec![-1.0; height * width];
                gradient_magnitude(&x, height, width, &mut a).unwrap();
                let expected = per_pixel(&x, height, width);
                assert!(a.iter().zip(&expected).all(|(u, v)| u.to_bits() == v.to_bits()), "{height}x{width} share {share}");
            }
        }
    }

    #[test]
    fn a_central_difference_needs_both_neighbours_known() {
        assert_eq!(axis_difference(1.0, 2.0, 4.0), 1.5);
        assert_eq!(axis_difference(f64::NAN, 2.0, 4.0), 2.0);
        assert_eq!(axis_difference(1.0, 2.0, f64::NAN), 1.0);
        assert_eq!(axis_difference(f64::NAN, 2.0, f64::NAN), 0.0);
    }

    #[test]
    fn infinity_is_refused_anywhere_and_nan_is_not() {
        let mut a = vec![0.0; 40];
        for at in [0usize, 7, 8, 15, 33, 39] {
            for bad in [f64::INFINITY, f64::NEG_INFINITY] {
                let mut x = vec![0.5; 40];
                x[at] = bad;
                x[(at + 3) % 40] = f64::NAN;
                assert_eq!(gradient_magnitude(&x, 5, 8, &mut a), Err(Error::InvalidPilot), "{bad} at {at}");
            }
            let mut x = vec![0.5; 40];
            x[at] = f64::NAN;
            assert!(gradient_magnitude(&x, 5, 8, &mut a).is_ok());
        }
    }

    #[test]
    fn infinite_pilot_and_wrong_sizes_are_refused() {
        let mut a = [0.0; 4];
        assert_eq!(gradient_magnitude(&[0.0, f64::INFINITY, 0.0, 0.0], 2, 2, &mut a), Err(Error::InvalidPilot));
        assert_eq!(gradient_magnitude(&[0.0; 3], 2, 2, &mut a), Err(Error::SizeMismatch));
        assert_eq!(gradient_magnitude(&[0.0; 4], 2, 2, &mut a[..3]), Err(Error::BufferTooShort));
        assert_eq!(gradient_magnitude(&[], 0, 2, &mut a), Err(Error::InvalidSize));
    }
}
