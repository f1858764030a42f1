//! The visibility step of a camera plane: which returns of a projected scan lie behind a nearer
//! surface in the camera's view (`sparsescan.visibility.hidden_returns`, its numpy reference,
//! bit for bit the same mask).
//!
//! A return at depth d is hidden when, within `reach` pixels, there are nearer returns (nearer
//! than `d - max(tolerance_m, tolerance x d)`) on both sides of it: left and right in its row, or
//! above and below in its column. The reference takes four one-sided minimum filters over the
//! whole image; this walks the returns only (4.5 % of a KITTI camera plane's pixels) and stops at
//! the first nearer return on each side: "the minimum is below the limit" and "some return is
//! below the limit" are the same test, so the mask is the same. Work: one pass over the pixels
//! plus at most `4 x reach` reads a return.
//!
//! A pixel is a return when its depth is finite and > 0 (NaN, +-inf and <= 0 are none), as in
//! the reference; every buffer is the caller's, every loop bounded by the checked image size.

use crate::{need, pixel_count, Error, Result};

/// The largest `reach` accepted (the reference's `MAX_REACH`).
pub const MAX_REACH: usize = 64;

/// Marks in `hidden` (the first `height * width` entries, row-major) the returns of `depth` hidden
/// behind a nearer surface (module notes); every other entry is set false. Returns how many
/// returns are hidden.
///
/// # Errors
/// [`Error::InvalidSize`] for a zero side or more than [`crate::MAX_PIXELS`] pixels;
/// [`Error::SizeMismatch`] when `depth` is not `height * width` long; [`Error::BufferTooShort`]
/// when `hidden` is shorter; [`Error::InvalidArgument`] for `reach` outside 1..=[`MAX_REACH`],
/// `tolerance` outside [0, 1) or `tolerance_m` not a finite number > 0.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn hidden_returns(
    height: usize,
    width: usize,
    depth: &[f64],
    reach: usize,
    tolerance: f64,
    tolerance_m: f64,
    hidden: &mut [bool],
) -> Result<usize> {
    let n = pixel_count(height, width)?;
    if depth.len() != n {
        return Err(Error::SizeMismatch);
    }
    need(hidden, n)?;
    let accepted = (1..=MAX_REACH).contains(&reach) && (0.0..1.0).contains(&tolerance) && tolerance_m.is_finite() && tolerance_m > 0.0;
    if !accepted {
        return Err(Error::InvalidArgument);
    }
    let mut count = 0;
    for row in 0..height {
        let first = row * width;
        let Some(line) = depth.get(first..first + width) else { return Err(Error::SizeMismatch) };
        let Some(marks) = hidden.get_mut(first..first + width) else { return Err(Error::BufferTooShort) };
        marks.fill(false);
        // Most pixels are no return: skip a block of them with one vector comparison (NaN > 0 is
        // false), and test the pixels of a block only where one compares above zero.
        for (block, values) in line.chunks(BLOCK).enumerate() {
            if !values.iter().fold(false, |any, &value| any | (value > 0.0)) {
                continue;
            }
            for (offset, &value) in values.iter().enumerate() {
                let col = block * BLOCK + offset;
                if !is_return(value) {
                    continue;
                }
                let limit = value - tolerance_m.max(tolerance * value);
                let nearer = |other: &f64| is_return(*other) && *other < limit;
                let side = |range: core::ops::Range<usize>| line.get(range).is_some_and(|side| side.iter().any(nearer));
                // Down the column: row r of it is depth[r * width + col].
                let column = |rows: core::ops::Range<usize>| rows.into_iter().any(|r| depth.get(r * width + col).is_some_and(nearer));
                let hidden_here = (side(col.saturating_sub(reach)..col) && side(col + 1..(col + 1 + reach).min(width)))
                    || (column(row.saturating_sub(reach)..row) && column(row + 1..(row + 1 + reach).min(height)));
                if let (true, Some(mark)) = (hidden_here, marks.get_mut(col)) {
                    *mark = true;
                    count += 1;
                }
            }
        }
    }
    Ok(count)
}

/// Pixels skipped at once where none is above zero.
const BLOCK: usize = 16;

/// Whether a depth is a return: finite and > 0.
#[inline(always)]
fn is_return(value: f64) -> bool {
    value > 0.0 && value.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference's definition, spelled out with full-window minima (an independent check of
    /// the early-stopping walk).
    fn by_minima(height: usize, width: usize, depth: &[f64], reach: usize, tolerance: f64, tolerance_m: f64) -> Vec<bool> {
        let surface = |r: isize, c: isize| -> f64 {
            if r < 0 || c < 0 || r >= height as isize || c >= width as isize {
                return f64::INFINITY;
            }
            let v = depth[r as usize * width + c as usize];
            if is_return(v) { v } else { f64::INFINITY }
        };
        let mut out = vec![false; height * width];
        for r in 0..height as isize {
            for c in 0..width as isize {
                let v = surface(r, c);
                if !v.is_finite() {
                    continue;
                }
                let limit = v - tolerance_m.max(tolerance * v);
                let reach = reach as isize;
                let min = |f: &dyn Fn(isize) -> f64| (1..=reach).map(f).fold(f64::INFINITY, f64::min);
                let left = min(&|k| surface(r, c - k));
                let right = min(&|k| surface(r, c + k));
                let up = min(&|k| surface(r - k, c));
                let down = min(&|k| surface(r + k, c));
                out[r as usize * width + c as usize] = (left < limit && right < limit) || (up < limit && down < limit);
            }
        }
        out
    }

    #[test]
    fn a_return_between_nearer_ones_is_hidden_and_one_beside_an_edge_is_kept() {
        let nan = f64::NAN;
        // Row 1: far returns at columns 1 and 3 framed by near ones; column 3 has a near one on one side only.
        let depth = [
            nan, nan, nan, nan, nan, //
            5.0, 20.0, 5.0, 20.0, nan, //
            nan, nan, nan, nan, nan, //
        ];
        let mut hidden = [true; 15];
        assert_eq!(hidden_returns(3, 5, &depth, 2, 0.05, 0.5, &mut hidden), Ok(1));
        assert!(hidden[6] && !hidden[8] && !hidden[5] && !hidden[0]);
    }

    #[test]
    fn the_walk_agrees_with_the_minima_on_a_pseudo_random_map() {
        let (height, width) = (23, 31);
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let depth: Vec<f64> = (0..height * width)
            .map(|_| {
                state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                match state >> 61 {
                    0 | 1 => (state >> 11) as f64 / (1u64 << 53) as f64 * 80.0,
                    2 => -1.0,
                    3 => f64::INFINITY,
                    _ => f64::NAN,
                }
            })
            .collect();
        for reach in [1, 2, 4, 7, 40, MAX_REACH] {
            let mut hidden = vec![false; height * width];
            let count = hidden_returns(height, width, &depth, reach, 0.05, 0.5, &mut hidden).unwrap();
            let expected = by_minima(height, width, &depth, reach, 0.05, 0.5);
            assert_eq!(hidden, expected, "reach {reach}");
            assert_eq!(count, expected.iter().filter(|&&h| h).count());
        }
    }

    #[test]
    fn bad_sizes_and_options_are_refused() {
        let depth = [1.0; 6];
        let mut hidden = [false; 6];
        assert_eq!(hidden_returns(0, 6, &depth, 1, 0.0, 0.5, &mut hidden), Err(Error::InvalidSize));
        assert_eq!(hidden_returns(2, 2, &depth, 1, 0.0, 0.5, &mut hidden), Err(Error::SizeMismatch));
        assert_eq!(hidden_returns(2, 3, &depth, 1, 0.0, 0.5, &mut hidden[..5]), Err(Error::BufferTooShort));
        for (reach, tolerance, tolerance_m) in
            [(0, 0.0, 0.5), (MAX_REACH + 1, 0.0, 0.5), (1, 1.0, 0.5), (1, -0.1, 0.5), (1, f64::NAN, 0.5), (1, 0.0, 0.0), (1, 0.0, f64::INFINITY)]
        {
            assert_eq!(hidden_returns(2, 3, &depth, reach, tolerance, tolerance_m, &mut hidden), Err(Error::InvalidArgument));
        }
    }
}
