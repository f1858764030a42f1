//! Streaming single-pass refinement (beyond the paper; docs/kernel.md §7).
//!
//! The two-pass sampler needs the whole pilot image before it can solve tau. Here pilot rows
//! arrive in raster order and the refinement positions of pilot row r are emitted as soon as row
//! r + 1 has arrived (its central differences need it): one pilot row of latency and three rows
//! of working memory instead of the whole gradient. tau is either given (carried from the previous
//! frame) or a running estimate, updated once per pilot row from the gradient seen so far and the
//! budget still unspent:
//!
//! `tau_r = (K - E_<r) / ((S_<=r / ((r + 1) nw)) * (M - r nw))`, 0 when the budget is spent or no
//! gradient has been seen, where `S_<=r` is the sum of a over rows 0..=r and `E_<r` the sum of the
//! probabilities already used (both sequential in raster order). It is the unsaturated solution
//! of eq. 8 for the rest of the frame with the mean gradient seen so far; saturation (p = 1)
//! shows up as an unspent budget that raises the next rows' tau.
//!
//! Each pixel's draw uses the same SplitMix64 stream position j as the two-pass sampler, and the
//! expansion rule (and so the emission order) is the two-pass one, so with the same tau the two
//! give the same pattern.

use crate::bitmap;
use crate::draw::splitmix64_uniform;
use crate::expand::{Grid, Neighbourhood};
use crate::gradient::{axis_difference, pixel_magnitude};
use crate::{need, Error, Result};

/// Where the streaming sampler takes tau from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TauSource {
    /// A fixed tau, e.g. the previous frame's.
    Given(f64),
    /// The running estimate of the module documentation.
    Running,
}

/// Options of the streaming sampler.
#[derive(Debug, Clone, Copy)]
pub struct StreamOptions {
    /// K, the number of representatives aimed for over the frame.
    pub count: usize,
    /// The expansion neighbourhood.
    pub neighbourhood: Neighbourhood,
    /// SplitMix64 seed.
    pub seed: u64,
    /// Where tau comes from.
    pub tau: TauSource,
}

/// The end of a streamed frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamEnd {
    /// tau used for the last pilot row (carry it to the next frame).
    pub tau: f64,
    /// Expected number of representatives, sum of the probabilities used.
    pub expected: f64,
    /// Representatives drawn.
    pub selected: usize,
    /// Refinement positions emitted.
    pub emitted: usize,
}

/// A [`Streamer`]'s progress between two rows (see [`Streamer::suspend`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamState {
    rows_in: usize,
    seen_sum: f64,
    expected: f64,
    tau: f64,
    selected_count: usize,
    emitted: usize,
}

impl StreamState {
    /// Pilot rows pushed so far.
    #[cfg_attr(feature = "inline-stages", inline(always))]
    pub fn rows_in(&self) -> usize {
        self.rows_in
    }
}

/// Working memory (f64 elements) the streaming sampler needs for `nw` pilot columns.
pub const fn stream_scratch_len(nw: usize) -> usize {
    4 * nw
}

/// A streamed frame in progress. Feed pilot rows with [`Streamer::push_row`], then
/// [`Streamer::finish`].
pub struct Streamer<'a, 'g> {
    grid: &'a Grid<'g>,
    options: StreamOptions,
    /// Three pilot rows (ring, NaN kept: an unknown sample) and one row of gradient.
    scratch: &'a mut [f64],
    selected: &'a mut [u8],
    rows_in: usize,
    seen_sum: f64,
    expected: f64,
    tau: f64,
    selected_count: usize,
    emitted: usize,
}

impl<'a, 'g> Streamer<'a, 'g> {
    /// Starts a frame; `scratch` holds [`stream_scratch_len`] values, `selected` the S_eta bitmap.
    #[cfg_attr(feature = "inline-stages", inline(always))]
    pub fn new(grid: &'a Grid<'g>, options: StreamOptions, scratch: &'a mut [f64], selected: &'a mut [u8]) -> Result<Self> {
        let (nh, nw) = (grid.rows.len(), grid.cols.len());
        if nh < 2 || nw < 2 {
            return Err(Error::ImageTooSmall);
        }
        let m = nh * nw;
        if options.count > m {
            return Err(Error::CountOutOfRange);
        }
        if let TauSource::Given(t) = options.tau {
            // NaN and the infinities are not finite.
            if !t.is_finite() || t < 0.0 {
                return Err(Error::InvalidArgument);
            }
        }
        need(scratch, stream_scratch_len(nw))?;
        bitmap::clear(selected, m)?;
        let tau = match options.tau {
            TauSource::Given(t) => t,
            TauSource::Running => 0.0,
        };
        Ok(Streamer {
            grid,
            options,
            scratch,
            selected,
            rows_in: 0,
            seen_sum: 0.0,
            expected: 0.0,
            tau,
            selected_count: 0,
            emitted: 0,
        })
    }

    /// The next pilot row (nw values, NaN = no return); emits the refinement positions that
    /// became known.
    #[cfg_attr(feature = "inline-stages", inline(always))]
    pub fn push_row(&mut self, values: &[f64], emit: &mut impl FnMut(u32)) -> Result<()> {
        let nw = self.grid.cols.len();
        if values.len() != nw {
            return Err(Error::SizeMismatch);
        }
        if self.rows_in >= self.grid.rows.len() {
            return Err(Error::SizeMismatch);
        }
        if values.iter().any(|v| v.is_infinite()) {
            return Err(Error::InvalidPilot);
        }
        let slot = self.rows_in % 3;
        // values.len() == nw, checked above; zip instead of copy_from_slice (whose length check
        // is a path to a panic the optimiser keeps).
        for (cell, &v) in self.scratch.iter_mut().skip(slot * nw).take(nw).zip(values) {
            *cell = v;
        }
        self.rows_in += 1;
        if self.rows_in >= 2 {
            self.draw_row(self.rows_in - 2, emit)?;
        }
        Ok(())
    }

    /// Ends the borrows and keeps the frame's progress, for a caller that cannot hold them
    /// between rows (the Python binding owns its buffers); continue with [`Streamer::resume`].
    #[cfg_attr(feature = "inline-stages", inline(always))]
    pub fn suspend(self) -> StreamState {
        StreamState {
            rows_in: self.rows_in,
            seen_sum: self.seen_sum,
            expected: self.expected,
            tau: self.tau,
            selected_count: self.selected_count,
            emitted: self.emitted,
        }
    }

    /// Continues a suspended frame on the same grid, options and buffers (their contents are the
    /// frame's: the last pilot rows and the S_eta drawn so far).
    #[cfg_attr(feature = "inline-stages", inline(always))]
    pub fn resume(
        grid: &'a Grid<'g>,
        options: StreamOptions,
        scratch: &'a mut [f64],
        selected: &'a mut [u8],
        state: StreamState,
    ) -> Result<Self> {
        need(scratch, stream_scratch_len(grid.cols.len()))?;
        need(selected, bitmap::bitmap_bytes(grid.pilot_count()))?;
        if state.rows_in > grid.rows.len() {
            return Err(Error::SizeMismatch);
        }
        let StreamState { rows_in, seen_sum, expected, tau, selected_count, emitted } = state;
        Ok(Streamer { grid, options, scratch, selected, rows_in, seen_sum, expected, tau, selected_count, emitted })
    }

    /// Ends the frame once every pilot row was pushed: draws and expands the last row.
    #[cfg_attr(feature = "inline-stages", inline(always))]
    pub fn finish(mut self, emit: &mut impl FnMut(u32)) -> Result<StreamEnd> {
        let nh = self.grid.rows.len();
        if self.rows_in != nh {
            return Err(Error::SizeMismatch);
        }
        self.draw_row(nh - 1, emit)?;
        Ok(StreamEnd { tau: self.tau, expected: self.expected, selected: self.selected_count, emitted: self.emitted })
    }

    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn row(&self, r: usize) -> &[f64] {
        let nw = self.grid.cols.len();
        let slot = r % 3;
        // `new` sized the scratch for four rows; `get` keeps the row read free of a panic path.
        self.scratch.get(slot * nw..(slot + 1) * nw).unwrap_or(&[])
    }

    /// Gradient of pilot row `r` into the fourth scratch row (the differences of
    /// [`crate::gradient::gradient_magnitude`], so the values are bit-identical to it).
    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn row_gradient(&mut self, r: usize) {
        let (nh, nw) = (self.grid.rows.len(), self.grid.cols.len());
        // A row of nw samples (`row`), read by `get`: outside the image, and outside the row,
        // counts as unknown (NaN), as in the two-pass gradient.
        let at = |row: &[f64], c: usize| row.get(c).copied().unwrap_or(f64::NAN);
        for c in 0..nw {
            let here = self.row(r);
            let left = if c > 0 { at(here, c - 1) } else { f64::NAN };
            let right = at(here, c + 1);
            let above = if r > 0 { at(self.row(r - 1), c) } else { f64::NAN };
            let below = if r + 1 < nh { at(self.row(r + 1), c) } else { f64::NAN };
            let centre = at(here, c);
            let gx = axis_difference(left, centre, right);
            let gy = axis_difference(above, centre, below);
            let magnitude = pixel_magnitude(centre, gx, gy);
            if let Some(slot) = self.scratch.get_mut(3 * nw + c) {
                *slot = magnitude;
            }
        }
    }

    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn draw_row(&mut self, r: usize, emit: &mut impl FnMut(u32)) -> Result<()> {
        let (nh, nw) = (self.grid.rows.len(), self.grid.cols.len());
        let m = nh * nw;
        self.row_gradient(r);
        // Finite pilot values so large that their differences overflow: refused, as the two-pass
        // sampler refuses a non-finite gradient.
        if self.scratch.iter().skip(3 * nw).take(nw).any(|a| !a.is_finite()) {
            return Err(Error::InvalidGradient);
        }
        if let TauSource::Running = self.options.tau {
            // Iterators, not indices: the row's slots are in bounds by `new`'s check, which the
            // optimiser does not carry here (an index would keep a path to a panic).
            for &a in self.scratch.iter().skip(3 * nw).take(nw) {
                self.seen_sum += a;
            }
            let left = self.options.count as f64 - self.expected;
            let mean = self.seen_sum / ((r + 1) * nw) as f64;
            self.tau = if left <= 0.0 || mean <= 0.0 { 0.0 } else { left / (mean * (m - r * nw) as f64) };
        }
        let seed = self.options.seed;
        for (c, &a) in self.scratch.iter().skip(3 * nw).take(nw).enumerate() {
            // p = 0 on flat pixels, also when tau overflowed to +inf (0 * inf would be NaN).
            let p = if a > 0.0 { crate::tau::min_one(self.tau * a) } else { 0.0 };
            self.expected += p;
            let j = r * nw + c;
            let taken = if p > 0.0 && p < 1.0 { splitmix64_uniform(seed, j as u64) < p } else { p >= 1.0 };
            if taken {
                bitmap::set(self.selected, j);
                self.selected_count += 1;
            }
        }
        // The expansion of row r reads S_eta only before each representative: all drawn by now.
        let offsets = self.options.neighbourhood.offsets();
        let spacing = self.grid.spacing();
        for c in 0..nw {
            let j = r * nw + c;
            if bitmap::get(self.selected, j) {
                let emitted = &mut self.emitted;
                crate::expand::for_each_neighbour(self.selected, self.grid, spacing, offsets, r, c, |index| {
                    emit(index);
                    *emitted += 1;
                });
            }
        }
        Ok(())
    }
}

/// Streams a whole pilot image `x1` (nh x nw, raster order) row by row; `emit` receives each
/// refinement position as soon as it is known.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn stream_refine(
    x1: &[f64],
    grid: &Grid<'_>,
    options: &StreamOptions,
    scratch: &mut [f64],
    selected: &mut [u8],
    mut emit: impl FnMut(u32),
) -> Result<StreamEnd> {
    let nw = grid.cols.len();
    if x1.len() != grid.pilot_count() {
        return Err(Error::SizeMismatch);
    }
    let mut streamer = Streamer::new(grid, *options, scratch, selected)?;
    for row in x1.chunks(nw) {
        streamer.push_row(row, &mut emit)?;
    }
    streamer.finish(&mut emit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::draw::{select_representatives, Draw};
    use crate::expand::expand_representatives;
    use crate::gradient::gradient_magnitude;
    use crate::grid::pilot_axis;
    use crate::tau::{solve_tau, Solver};

    fn scene(height: usize, width: usize) -> (Vec<u32>, Vec<u32>, Vec<f64>) {
        let (mut rows, mut cols) = (vec![0u32; height], vec![0u32; width]);
        let nh = pilot_axis(height, 0.1, &mut rows).unwrap();
        let nw = pilot_axis(width, 0.1, &mut cols).unwrap();
        rows.truncate(nh);
        cols.truncate(nw);
        let x1 = (0..nh * nw)
            .map(|j| {
                let (r, c) = ((j / nw) as f64, (j % nw) as f64);
                if (r - 10.0).powi(2) + (c - 15.0).powi(2) < 40.0 { 0.7 } else { 0.1 + 0.01 * c }
            })
            .collect();
        (rows, cols, x1)
    }

    #[test]
    fn given_tau_reproduces_the_two_pass_pattern() {
        let (height, width) = (70, 100);
        let (rows, cols, x1) = scene(height, width);
        let grid = Grid::new(&rows, &cols, height, width).unwrap();
        let m = grid.pilot_count();
        let count = m / 8;
        let mut a = vec![0.0; m];
        gradient_magnitude(&x1, rows.len(), cols.len(), &mut a).unwrap();
        let mut keys = vec![0u64; m];
        let tau = solve_tau(&a, count, Solver::Exact, 64, &mut keys).unwrap();
        let mut two_pass = vec![0u8; m.div_ceil(8)];
        select_representatives(&a, count, Draw::Random { seed: 5 }, Solver::Exact, 64, &mut keys, &mut two_pass).unwrap();
        let mut s2 = vec![0u32; m * 4];
        let n = expand_representatives(&two_pass, &grid, Neighbourhood::Square, &mut s2).unwrap();

        let options = StreamOptions { count, neighbourhood: Neighbourhood::Square, seed: 5, tau: TauSource::Given(tau.tau) };
        let mut scratch = vec![0.0; stream_scratch_len(cols.len())];
        let mut streamed = vec![0u8; m.div_ceil(8)];
        let mut order = Vec::new();
        let end = stream_refine(&x1, &grid, &options, &mut scratch, &mut streamed, |i| order.push(i)).unwrap();
        assert_eq!(streamed, two_pass);
        assert_eq!(order, &s2[..n]);
        assert_eq!(end.emitted, n);
    }

    #[test]
    fn running_tau_spends_about_the_budget() {
        let (height, width) = (70, 100);
        let (rows, cols, x1) = scene(height, width);
        let grid = Grid::new(&rows, &cols, height, width).unwrap();
        let m = grid.pilot_count();
        let options = StreamOptions { count: m / 8, neighbourhood: Neighbourhood::Diamond, seed: 1, tau: TauSource::Running };
        let mut scratch = vec![0.0; stream_scratch_len(cols.len())];
        let mut selected = vec![0u8; m.div_ceil(8)];
        let end = stream_refine(&x1, &grid, &options, &mut scratch, &mut selected, |_| {}).unwrap();
        // Saturation in the last rows can leave a little budget unspent, never more than K.
        assert!(end.expected <= (m / 8) as f64 + 1e-9, "{end:?}");
        assert!(end.expected >= 0.9 * (m / 8) as f64, "{end:?}");
    }

    #[test]
    fn suspending_between_rows_changes_nothing() {
        let (height, width) = (70, 100);
        let (rows, cols, x1) = scene(height, width);
        let grid = Grid::new(&rows, &cols, height, width).unwrap();
        let m = grid.pilot_count();
        let options = StreamOptions { count: m / 8, neighbourhood: Neighbourhood::Square, seed: 3, tau: TauSource::Running };
        let mut scratch = vec![0.0; stream_scratch_len(cols.len())];
        let mut one_shot = vec![0u8; m.div_ceil(8)];
        let mut expected = Vec::new();
        let end = stream_refine(&x1, &grid, &options, &mut scratch, &mut one_shot, |i| expected.push(i)).unwrap();

        let mut scratch = vec![0.0; stream_scratch_len(cols.len())];
        let mut selected = vec![0u8; m.div_ceil(8)];
        let mut order = Vec::new();
        let mut state = Streamer::new(&grid, options, &mut scratch, &mut selected).unwrap().suspend();
        for row in x1.chunks(cols.len()) {
            let mut streamer = Streamer::resume(&grid, options, &mut scratch, &mut selected, state).unwrap();
            streamer.push_row(row, &mut |i| order.push(i)).unwrap();
            state = streamer.suspend();
        }
        assert_eq!(state.rows_in(), rows.len());
        let resumed = Streamer::resume(&grid, options, &mut scratch, &mut selected, state).unwrap();
        assert_eq!(resumed.finish(&mut |i| order.push(i)).unwrap(), end);
        assert_eq!(order, expected);
        assert_eq!(selected, one_shot);
        let mut short = vec![0u8; 1];
        assert!(Streamer::resume(&grid, options, &mut scratch, &mut short, state).is_err());
    }

    #[test]
    fn rows_must_match_the_grid() {
        let (rows, cols, _) = scene(70, 100);
        let grid = Grid::new(&rows, &cols, 70, 100).unwrap();
        let options = StreamOptions { count: 3, neighbourhood: Neighbourhood::Square, seed: 1, tau: TauSource::Running };
        let mut scratch = vec![0.0; stream_scratch_len(cols.len())];
        let mut selected = vec![0u8; grid.pilot_count().div_ceil(8)];
        let mut streamer = Streamer::new(&grid, options, &mut scratch, &mut selected).unwrap();
        assert_eq!(streamer.push_row(&[0.0; 3], &mut |_| {}), Err(Error::SizeMismatch));
        assert_eq!(streamer.finish(&mut |_| {}), Err(Error::SizeMismatch));
        let mut short = vec![0.0; 3];
        assert!(Streamer::new(&grid, options, &mut short, &mut selected).is_err());
    }
}
