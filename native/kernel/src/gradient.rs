//! Gradient magnitude of the pilot image (eq. 5; docs/kernel.md §2).

use crate::{need, pixel_count, Error, Result};

/// `a = sqrt(gx*gx + gy*gy)` of the `height` x `width` image `x` (row-major) into `out`, with the
/// differences of MATLAB/numpy `gradient` at unit spacing: central `(x[+1] - x[-1]) / 2` inside,
/// one-sided at the borders, zero along an axis of length 1. A no-return (NaN) is unknown and
/// takes the place of the image's outside: a known pixel beside one takes the one-sided
/// difference towards its known neighbour (0 with none on that axis), and an unknown pixel has
/// gradient 0.
pub fn gradient_magnitude(x: &[f64], height: usize, width: usize, out: &mut [f64]) -> Result<()> {
    let n = pixel_count(height, width)?;
    if x.len() != n {
        return Err(Error::SizeMismatch);
    }
    need(out, n)?;
    // Without NaN (the usual case) no row needs looking at for unknown samples.
    let all_finite = finite(x);
    if !all_finite && !no_infinity(x) {
        return Err(Error::InvalidPilot);
    }
    // Slices by `get`: in bounds by the checks above, which the optimiser does not carry into
    // the loop (an index would keep a path to a panic).
    let out = out.get_mut(..n).ok_or(Error::SizeMismatch)?;
    let row = |i: usize| x.get(i * width..(i + 1) * width).unwrap_or(&[]);
    // Whether a row is free of unknown samples: a fold without early exit, so that it vectorises.
    let known_row = |i: usize| all_finite || !row(i).iter().fold(false, |unknown, v| unknown | v.is_nan());
    let (mut above_known, mut here_known) = (true, known_row(0));
    for r in 0..height {
        let below_known = r + 1 >= height || known_row(r + 1);
        let Some(out_row) = out.get_mut(r * width..(r + 1) * width) else {
            return Err(Error::SizeMismatch);
        };
        // A row outside the image is unknown; the four cases are separate loops so that the
        // interior needs no test of whether a neighbour row exists. An interior row whose
        // samples and neighbours are all known (most) takes the plain differences: the values
        // the selects would pick, in fewer instructions.
        match (r > 0, r + 1 < height) {
            (true, true) if above_known && here_known && below_known && width >= 2 => {
                known_interior_row(row(r - 1), row(r), row(r + 1), out_row)
            }
            (true, true) => row_magnitudes::<true, true>(row(r - 1), row(r), row(r + 1), out_row),
            (false, true) => row_magnitudes::<false, true>(row(r), row(r), row(r + 1), out_row),
            (true, false) => row_magnitudes::<true, false>(row(r - 1), row(r), row(r), out_row),
            (false, false) => row_magnitudes::<false, false>(row(r), row(r), row(r), out_row),
        }
        (above_known, here_known) = (here_known, below_known);
    }
    Ok(())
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
    let at = |gx: f64, gy: f64| crate::sqrt(gx * gx + gy * gy);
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

/// The difference at `here` along one axis from its neighbours `previous` and `following` (NaN:
/// unknown, or outside the image): `(following - previous) / 2` when both are known, the
/// one-sided `following - here` or `here - previous` when one is, 0 when neither is. Selects, not
/// branches, so that a row of them vectorises.
#[inline(always)]
pub(crate) fn axis_difference(previous: f64, here: f64, following: f64) -> f64 {
    let (has_previous, has_following) = (!previous.is_nan(), !following.is_nan());
    let central = (following - previous) / 2.0;
    let one_sided = if has_following { following - here } else { here - previous };
    if has_previous && has_following {
        central
    } else if has_previous || has_following {
        one_sided
    } else {
        0.0
    }
}

/// `sqrt(gx*gx + gy*gy)` at a pixel of value `here`, 0 where it is unknown (NaN).
#[inline(always)]
pub(crate) fn pixel_magnitude(here: f64, gx: f64, gy: f64) -> f64 {
    let magnitude = crate::sqrt(gx * gx + gy * gy);
    if here.is_nan() {
        0.0
    } else {
        magnitude
    }
}

/// One row's magnitudes; `UP` / `DOWN`: whether the row above / below is inside the image (the
/// slices stand in for an absent one and are not read).
#[inline(always)]
fn row_magnitudes<const UP: bool, const DOWN: bool>(up: &[f64], here: &[f64], down: &[f64], out: &mut [f64]) {
    let width = here.len();
    // As in known_interior_row: one width for all, so that the reads need no checks.
    if width == 0 || up.len() != width || down.len() != width || out.len() != width {
        return;
    }
    // Reads by `get` (NaN outside the row, which the width test above rules out): the
    // optimiser keeps index checks here; these rows (the image's first and last, and rows next
    // to unknown samples) are few.
    let value = |row: &[f64], c: usize| row.get(c).copied().unwrap_or(f64::NAN);
    let vertical = |c: usize| {
        let above = if UP { value(up, c) } else { f64::NAN };
        let below = if DOWN { value(down, c) } else { f64::NAN };
        axis_difference(above, value(here, c), below)
    };
    let at = |c: usize, left: f64, right: f64| {
        let centre = value(here, c);
        pixel_magnitude(centre, axis_difference(left, centre, right), vertical(c))
    };
    for (c, slot) in out.iter_mut().enumerate() {
        let left = if c > 0 { value(here, c - 1) } else { f64::NAN };
        *slot = at(c, left, value(here, c + 1));
    }
}

/// Whether every value is finite (no NaN, no infinity): `v * 0` is NaN exactly for the others.
/// Branch-free over eight lanes, so that it vectorises.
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

/// Whether no value is infinite (NaN allowed). Branch-free over eight lanes so that it
/// vectorises: with NaN folded to 0, `v * 0` is NaN exactly for an infinite v.
fn no_infinity(x: &[f64]) -> bool {
    let mut poison = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (p, &v) in poison.iter_mut().zip(chunk) {
            *p += if v.is_nan() { 0.0 } else { v } * 0.0;
        }
    }
    poison.iter().all(|&p| p == 0.0) && !rest.iter().any(|v| v.is_infinite())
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
        assert_eq!(a[3], libm::sqrt(0.25f64 * 0.25 + 0.75 * 0.75));
        // A sample whose neighbours on both axes are unknown has no difference at all.
        let x = [f64::NAN, 3.0, f64::NAN, 7.0];
        gradient_magnitude(&x, 1, 4, &mut a[..4]).unwrap();
        assert_eq!(&a[..4], &[0.0, 0.0, 0.0, 0.0]);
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
