//! Pilot grid positions (eq. 25-26, start offset of Sec. IV-C; docs/kernel.md §1).

use crate::{need, Error, Result, MAX_PIXELS};

/// `step = sqrt(1 / ratio)`, after checking that `ratio` lies strictly inside (0, 1).
pub fn grid_step(ratio: f64) -> Result<f64> {
    // `!(x > 0)` also rejects NaN.
    if !(ratio > 0.0 && ratio < 1.0) {
        return Err(Error::RatioOutOfRange);
    }
    Ok(libm::sqrt(1.0 / ratio))
}

/// How many positions [`grid_positions`] gives on an axis of `length` pixels: 1 to
/// [`MAX_PIXELS`] (else [`Error::InvalidSize`]). Found by a binary search on the position
/// formula, not by walking the positions, so a long axis costs 33 steps, not one per position.
pub fn grid_len(length: usize, ratio: f64) -> Result<usize> {
    check_length(length)?;
    let step = grid_step(ratio)?;
    let last = length as f64 - 1.0;
    // position(step, i) is non-decreasing in i (each rounding is monotone), and position(length)
    // >= length * step > length - 1 (step > 1), so the count is the first i in [0, length]
    // with position(i) > length - 1: the number of positions the spec's walk would visit.
    let (mut lo, mut hi) = (0usize, length);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if position(step, mid) <= last {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// Writes the 0-based positions `floor(0.5*step + i*step)` that fall inside an axis of `length`
/// pixels (1 to [`MAX_PIXELS`]) into `out` and returns how many there are. `out` must hold
/// [`grid_len`] elements.
pub fn grid_positions(length: usize, ratio: f64, out: &mut [u32]) -> Result<usize> {
    check_length(length)?;
    let step = grid_step(ratio)?;
    let count = grid_len(length, ratio)?;
    need(out, count)?;
    for (i, slot) in out[..count].iter_mut().enumerate() {
        // Truncation is floor here: the position is non-negative and below `length`.
        *slot = position(step, i) as u32;
    }
    Ok(count)
}

/// An axis has 1 to [`MAX_PIXELS`] pixels.
fn check_length(length: usize) -> Result<()> {
    if length == 0 || length > MAX_PIXELS {
        Err(Error::InvalidSize)
    } else {
        Ok(())
    }
}

/// Like [`grid_positions`], but refuses an axis with fewer than two positions, which has no
/// gradient and no neighbours to expand into ("image too small for a grid of step ...").
pub fn pilot_axis(length: usize, ratio: f64, out: &mut [u32]) -> Result<usize> {
    let count = grid_positions(length, ratio, out)?;
    if count < 2 {
        return Err(Error::ImageTooSmall);
    }
    Ok(count)
}

#[inline]
fn position(step: f64, i: usize) -> f64 {
    // The order of operations is the spec's: (0.5*step) + (i*step), then floor.
    libm::floor(0.5 * step + (i as f64) * step)
}

/// Checks that `positions` are strictly increasing and inside an axis of `length` pixels.
pub fn check_positions(positions: &[u32], length: usize) -> Result<()> {
    let inside = positions.last().map_or(true, |&last| (last as usize) < length);
    let increasing = positions.iter().zip(positions.iter().skip(1)).all(|(a, b)| a < b);
    if inside && increasing {
        Ok(())
    } else {
        Err(Error::InvalidArgument)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn section_iv_c_example_has_eight_positions() {
        // 25 pixels at step sqrt(10): the paper's Fig. 6(a), 1-based start index 2.
        let mut out = [0u32; 16];
        let n = grid_positions(25, 0.1, &mut out).unwrap();
        assert_eq!(&out[..n], &[1, 4, 7, 11, 14, 17, 20, 23]);
    }

    #[test]
    fn ratio_outside_open_interval_is_refused() {
        let mut out = [0u32; 4];
        for bad in [0.0, 1.0, -0.5, 2.0, f64::NAN, f64::INFINITY] {
            assert_eq!(grid_positions(10, bad, &mut out), Err(Error::RatioOutOfRange));
        }
    }

    #[test]
    fn short_buffer_is_refused_without_writing() {
        let mut out = [7u32; 3];
        assert_eq!(grid_positions(25, 0.1, &mut out), Err(Error::BufferTooShort));
        assert_eq!(out, [7, 7, 7]);
    }

    /// The spec's walk: i = 0, 1, ... while the position is inside.
    fn walked_len(length: usize, ratio: f64) -> usize {
        let step = grid_step(ratio).unwrap();
        (0..).take_while(|&i| position(step, i) <= length as f64 - 1.0).count()
    }

    #[test]
    fn the_searched_count_equals_the_walk() {
        for ratio in [0.01, 0.0625, 0.1, 0.2, 0.25, 0.3, 0.5, 0.9, 0.999_999, 1e-9] {
            for length in (1..300).chain([463, 1024, 1241, 2048, 100_003]) {
                assert_eq!(grid_len(length, ratio).unwrap(), walked_len(length, ratio), "L={length} ratio={ratio}");
            }
        }
    }

    #[test]
    fn axis_lengths_outside_one_to_the_maximum_are_refused_at_once() {
        let mut out = [0u32; 4];
        for bad in [0, MAX_PIXELS + 1, usize::MAX] {
            assert_eq!(grid_len(bad, 0.5), Err(Error::InvalidSize), "{bad}");
            assert_eq!(grid_positions(bad, 0.5, &mut out), Err(Error::InvalidSize), "{bad}");
        }
        // The longest axis accepted is counted by the search, without a walk over its positions.
        let n = grid_len(MAX_PIXELS, 0.5).unwrap();
        let step = grid_step(0.5).unwrap();
        assert!(position(step, n - 1) <= (MAX_PIXELS - 1) as f64 && position(step, n) > (MAX_PIXELS - 1) as f64);
        assert_eq!(grid_positions(MAX_PIXELS, 0.5, &mut out), Err(Error::BufferTooShort));
    }

    #[test]
    fn single_position_axis_is_too_small_for_a_pilot() {
        let mut out = [0u32; 4];
        assert_eq!(pilot_axis(3, 0.1, &mut out), Err(Error::ImageTooSmall));
    }
}
