//! The k-NN expanding operator (Sec. IV-A, Fig. 3; docs/kernel.md §6).
//!
//! "Already emitted" is decided without an image-sized bitmap: a candidate pixel q can only have
//! been emitted by an earlier selected representative at q - o for an offset o of the
//! neighbourhood, and such a representative is a pilot pixel within two pilot rows and columns of
//! the current one.
//! The working memory is the S_eta bitmap itself (M bits) and the two position lists.

use crate::bitmap;
use crate::grid::check_positions;
use crate::{need, pixel_count, Error, Result};

/// The three k-NN neighbourhoods of Fig. 3 (NAMES.md: `neighbourhood`, values "square" |
/// "diamond" | "8nn"). The discriminants are the C ABI's codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Neighbourhood {
    /// 4-NN, the four diagonal neighbours (corners of a square), Fig. 3(d).
    Square = 0,
    /// 4-NN, the four axial neighbours, Fig. 3(e).
    Diamond = 1,
    /// 8-NN, all eight neighbours, Fig. 3(f).
    EightNn = 2,
}

const SQUARE: [(i8, i8); 4] = [(-1, -1), (-1, 1), (1, -1), (1, 1)];
const DIAMOND: [(i8, i8); 4] = [(-1, 0), (0, -1), (0, 1), (1, 0)];
const EIGHT: [(i8, i8); 8] = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)];

impl Neighbourhood {
    /// The neighbourhood for a C ABI code.
    pub fn from_code(code: u32) -> Result<Self> {
        match code {
            0 => Ok(Neighbourhood::Square),
            1 => Ok(Neighbourhood::Diamond),
            2 => Ok(Neighbourhood::EightNn),
            _ => Err(Error::InvalidArgument),
        }
    }

    /// The neighbour offsets (row, column) in emission order.
    pub const fn offsets(self) -> &'static [(i8, i8)] {
        match self {
            Neighbourhood::Square => &SQUARE,
            Neighbourhood::Diamond => &DIAMOND,
            Neighbourhood::EightNn => &EIGHT,
        }
    }

    /// k, the number of neighbours.
    pub const fn k(self) -> usize {
        self.offsets().len()
    }
}

/// The pilot grid: row and column positions on a `height` x `width` image.
#[derive(Debug, Clone, Copy)]
pub struct Grid<'a> {
    /// Row positions, strictly increasing.
    pub rows: &'a [u32],
    /// Column positions, strictly increasing.
    pub cols: &'a [u32],
    /// Image height H.
    pub height: usize,
    /// Image width W.
    pub width: usize,
}

impl<'a> Grid<'a> {
    /// Checks the positions against the image and returns the grid.
    pub fn new(rows: &'a [u32], cols: &'a [u32], height: usize, width: usize) -> Result<Self> {
        pixel_count(height, width)?;
        if rows.is_empty() || cols.is_empty() {
            return Err(Error::InvalidSize);
        }
        check_positions(rows, height)?;
        check_positions(cols, width)?;
        Ok(Grid { rows, cols, height, width })
    }

    /// How far apart consecutive pilot positions are, which decides the checks the expansion
    /// needs (see [`Spacing`]).
    #[cfg_attr(feature = "inline-stages", inline(always))]
    pub fn spacing(&self) -> Spacing {
        // Pairs by zip, not `windows(2)` indexed: the optimiser keeps a panic path for `w[1]`.
        let gap = |axis: &[u32]| axis.iter().zip(axis.iter().skip(1)).map(|(a, b)| b - a).min().unwrap_or(u32::MAX);
        match gap(self.rows).min(gap(self.cols)) {
            0..=1 => Spacing::Dense,
            2 => Spacing::Spaced,
            _ => Spacing::Sparse,
        }
    }

    /// M = nh * nw, the number of pilot pixels.
    pub fn pilot_count(&self) -> usize {
        self.rows.len() * self.cols.len()
    }

    /// The pilot index whose position on `axis` equals `target`, searched among indices within
    /// two of `near` (positions are strictly increasing integers, so no other index can match).
    #[inline]
    fn find(axis: &[u32], near: usize, target: i64) -> Option<usize> {
        let lo = near.saturating_sub(2);
        let hi = (near + 3).min(axis.len());
        (lo..hi).find(|&i| axis.get(i).is_some_and(|&position| position as i64 == target))
    }
}

/// The smallest gap between consecutive pilot positions on either axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spacing {
    /// Gaps of 1: a neighbour can be a pilot pixel, and neighbourhoods can overlap.
    Dense,
    /// Gaps of at least 2: no neighbour (at distance 1) is a pilot pixel; neighbourhoods can
    /// still overlap.
    Spaced,
    /// Gaps of at least 3: neither, so the expansion needs no check but the image border.
    Sparse,
}

/// Upper bound on the length of S2 for `selected_count` representatives (saturating: a count
/// that large cannot have come from a checked grid, and no buffer is that long).
pub const fn expansion_capacity(selected_count: usize, neighbourhood: Neighbourhood) -> usize {
    selected_count.saturating_mul(neighbourhood.k())
}

/// Expands the representatives set in `selected` (M bits in the pilot raster order) into S2,
/// written to `out` as flat indices `row * W + col` in emission order; returns the length of S2.
/// `out` must hold [`expansion_capacity`] of the number of set bits.
pub fn expand_representatives(selected: &[u8], grid: &Grid<'_>, neighbourhood: Neighbourhood, out: &mut [u32]) -> Result<usize> {
    let m = grid.pilot_count();
    need(selected, bitmap::bitmap_bytes(m))?;
    need(out, expansion_capacity(bitmap::count_ones(selected, m), neighbourhood))?;
    Ok(expand_checked(selected, grid, neighbourhood, out))
}

/// [`expand_representatives`] once `selected` and `out` are known to be long enough.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(crate) fn expand_checked(selected: &[u8], grid: &Grid<'_>, neighbourhood: Neighbourhood, out: &mut [u32]) -> usize {
    let m = grid.pilot_count();
    let nw = grid.cols.len();
    let offsets = neighbourhood.offsets();
    let spacing = grid.spacing();
    let mut written = 0usize;
    // nw >= 1 by Grid::new; the test lets the optimiser drop the division's zero check.
    if nw == 0 {
        return 0;
    }
    if spacing != Spacing::Sparse {
        bitmap::for_each_one(selected, m, #[cfg_attr(feature = "inline-stages", inline(always))] |j| {
            for_each_neighbour(selected, grid, spacing, offsets, j / nw, j % nw, |index| {
                // The caller sized `out` by expansion_capacity; `get_mut` has no panic path.
                if let Some(slot) = out.get_mut(written) {
                    *slot = index;
                }
                written += 1;
            });
        });
        return written;
    }
    // Sparse grid: a representative off the image border emits its k neighbours unchecked
    // (as in for_each_neighbour), at fixed offsets from its flat index. The pilot row is followed
    // along the raster order instead of divided out.
    let (height, width) = (grid.height, grid.width);
    let k = offsets.len();
    let mut deltas = [0i64; 8];
    for (delta, &(dr, dc)) in deltas.iter_mut().zip(offsets) {
        *delta = dr as i64 * width as i64 + dc as i64;
    }
    let deltas = &deltas[..k.min(8)];
    let (mut r, mut row_start) = (0usize, 0usize);
    let row_inside = |r: usize| {
        let row = grid.rows.get(r).map_or(0, |&row| row as usize);
        (row >= 1 && row + 1 < height, row * width)
    };
    let (mut inside, mut row_base) = row_inside(0);
    bitmap::for_each_one(selected, m, #[cfg_attr(feature = "inline-stages", inline(always))] |j| {
        if j >= row_start + nw {
            while j >= row_start + nw {
                row_start += nw;
                r += 1;
            }
            (inside, row_base) = row_inside(r);
        }
        let c = j - row_start;
        let col = grid.cols.get(c).map_or(0, |&col| col as usize);
        if inside && col >= 1 && col + 1 < width {
            let base = (row_base + col) as i64;
            if let Some(slots) = out.get_mut(written..written + k) {
                for (slot, &delta) in slots.iter_mut().zip(deltas) {
                    *slot = (base + delta) as u32;
                }
            }
            written += k;
        } else {
            for_each_neighbour(selected, grid, spacing, offsets, r, c, |index| {
                if let Some(slot) = out.get_mut(written) {
                    *slot = index;
                }
                written += 1;
            });
        }
    });
    written
}

/// Calls `emit` with the flat index of every neighbour of the representative at pilot (r, c)
/// that docs/kernel.md §6 emits: inside the image, not a pilot pixel, and not a neighbour of an
/// earlier selected representative. Reads S_eta only at pilot indices before (r, c). `spacing`
/// is [`Grid::spacing`], which lets the lookups that cannot succeed be skipped.
#[cfg_attr(feature = "inline-stages", inline(always))]
#[cfg_attr(not(feature = "inline-stages"), inline)]
pub fn for_each_neighbour(
    selected: &[u8],
    grid: &Grid<'_>,
    spacing: Spacing,
    offsets: &[(i8, i8)],
    r: usize,
    c: usize,
    mut emit: impl FnMut(u32),
) {
    let current = r * grid.cols.len() + c;
    // (r, c) is a pilot index by the callers; `get` has no panic path.
    let (Some(&row), Some(&col)) = (grid.rows.get(r), grid.cols.get(c)) else {
        return;
    };
    let (row, col) = (row as i64, col as i64);
    let (height, width) = (grid.height as i64, grid.width as i64);
    let sparse = spacing == Spacing::Sparse;
    if sparse && row >= 1 && col >= 1 && row + 1 < height && col + 1 < width {
        // Every neighbour is inside, off the grid and new: only the flat index is left to form.
        let base = row * width + col;
        for &(dr, dc) in offsets {
            emit((base + dr as i64 * width + dc as i64) as u32);
        }
        return;
    }
    for &(dr, dc) in offsets {
        let (y, x) = (row + dr as i64, col + dc as i64);
        if y < 0 || x < 0 || y >= grid.height as i64 || x >= grid.width as i64 {
            continue;
        }
        if sparse {
            emit((y as usize * grid.width + x as usize) as u32);
            continue;
        }
        if spacing == Spacing::Dense && Grid::find(grid.rows, r, y).is_some() && Grid::find(grid.cols, c, x).is_some() {
            continue;
        }
        if emitted_before(selected, grid, offsets, r, c, current, y, x) {
            continue;
        }
        emit((y as usize * grid.width + x as usize) as u32);
    }
}

/// Whether an earlier selected representative (pilot index < `current`) has (y, x) among its
/// neighbours.
#[allow(clippy::too_many_arguments)]
#[inline]
fn emitted_before(
    selected: &[u8],
    grid: &Grid<'_>,
    offsets: &[(i8, i8)],
    r: usize,
    c: usize,
    current: usize,
    y: i64,
    x: i64,
) -> bool {
    let nw = grid.cols.len();
    let (Some(&row), Some(&col)) = (grid.rows.get(r), grid.cols.get(c)) else {
        return false;
    };
    let (row, col) = (row as i64, col as i64);
    offsets.iter().any(|&(dr, dc)| {
        let (other_row, other_col) = (y - dr as i64, x - dc as i64);
        // Raster order: an earlier representative lies on an earlier row, or on this row to the
        // left; positions increase with the index, so the others need no lookup.
        if other_row > row || (other_row == row && other_col >= col) {
            return false;
        }
        let (Some(r2), Some(c2)) = (Grid::find(grid.rows, r, other_row), Grid::find(grid.cols, c, other_col)) else {
            return false;
        };
        let other = r2 * nw + c2;
        other < current && bitmap::get(selected, other)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_on_a_step_three_grid() {
        // 7x7 image, pilot rows/cols 1 and 4; representative (0, 0) at pixel (1, 1).
        let rows = [1u32, 4];
        let cols = [1u32, 4];
        let grid = Grid::new(&rows, &cols, 7, 7).unwrap();
        let selected = [0b0001u8];
        let mut out = [0u32; 4];
        let n = expand_representatives(&selected, &grid, Neighbourhood::Square, &mut out).unwrap();
        assert_eq!(&out[..n], &[0, 2, 14, 16]);
    }

    #[test]
    fn dense_grid_skips_pilots_and_duplicates() {
        // Step 2: neighbours of adjacent representatives coincide.
        let rows = [0u32, 2, 4];
        let cols = [0u32, 2, 4];
        let grid = Grid::new(&rows, &cols, 5, 5).unwrap();
        let selected = [0xFFu8, 0x01];
        let mut out = [0u32; 72];
        let n = expand_representatives(&selected, &grid, Neighbourhood::EightNn, &mut out).unwrap();
        let mut seen = [false; 25];
        for &i in &out[..n] {
            assert!(!seen[i as usize], "duplicate {i}");
            seen[i as usize] = true;
            let (y, x) = (i / 5, i % 5);
            assert!(!(y % 2 == 0 && x % 2 == 0), "pilot {i} emitted");
        }
        // Every non-pilot pixel of a 5x5 step-2 grid is next to some pilot.
        assert_eq!(n, 25 - 9);
    }

    #[test]
    fn sparse_fast_path_equals_the_checked_neighbours() {
        // Step-3 grid touching the border on both ends (positions 0 and H-1, W-1).
        let rows = [0u32, 3, 6, 9];
        let cols = [0u32, 3, 6, 9, 12];
        let grid = Grid::new(&rows, &cols, 10, 13).unwrap();
        assert_eq!(grid.spacing(), Spacing::Sparse);
        let m = grid.pilot_count();
        for pattern in [0xFFFF_FFFFu32, 0x5A5A_5A5A, 0x0F0F_1234, 0x8000_0001] {
            let selected = pattern.to_le_bytes();
            for neighbourhood in [Neighbourhood::Square, Neighbourhood::Diamond, Neighbourhood::EightNn] {
                let mut out = [0u32; 20 * 8];
                let n = expand_representatives(&selected, &grid, neighbourhood, &mut out).unwrap();
                let mut expected = Vec::new();
                bitmap::for_each_one(&selected, m, |j| {
                    for_each_neighbour(&selected, &grid, Spacing::Sparse, neighbourhood.offsets(), j / cols.len(), j % cols.len(), |i| expected.push(i));
                });
                assert_eq!(&out[..n], &expected[..], "{pattern:x} {neighbourhood:?}");
            }
        }
    }

    #[test]
    fn short_output_is_refused_without_writing() {
        let rows = [1u32, 4];
        let cols = [1u32, 4];
        let grid = Grid::new(&rows, &cols, 7, 7).unwrap();
        let mut out = [99u32; 3];
        assert_eq!(expand_representatives(&[0b0001], &grid, Neighbourhood::Square, &mut out), Err(Error::BufferTooShort));
        assert_eq!(out, [99; 3]);
    }

    #[test]
    fn the_capacity_of_a_huge_count_saturates_and_so_is_never_met() {
        assert_eq!(expansion_capacity(usize::MAX / 2, Neighbourhood::EightNn), usize::MAX);
        assert_eq!(expansion_capacity(crate::MAX_PIXELS, Neighbourhood::EightNn), 8 * crate::MAX_PIXELS);
    }

    #[test]
    fn positions_outside_or_unordered_are_refused() {
        assert_eq!(Grid::new(&[1, 7], &[1, 4], 7, 7).err(), Some(Error::InvalidArgument));
        assert_eq!(Grid::new(&[4, 1], &[1, 4], 7, 7).err(), Some(Error::InvalidArgument));
    }
}
