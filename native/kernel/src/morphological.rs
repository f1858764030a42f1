//! Ku, Harakeh and Waslander's classical depth completion (CRV 2018) with a single Gaussian blur
//! of the result: the real-time core of `sparsescan.reconstruct.morphological` for
//! `blur="gaussian"` and `blur="none"` (its numpy reference, the same operations in float32;
//! results agree to float32 rounding).
//!
//! On the inverted depth `d_max - z` (empty = 0): a 5 x 5 diamond dilation, a 5 x 5 closing, the
//! empty pixels filled from a 7 x 7 dilation, each column's topmost value extended to the top
//! (optional), the empty pixels filled from a 31 x 31 dilation, any pixel still empty from the
//! nearest filled one in its column (else its row); then back to depth, the 5 x 5 Gaussian of
//! sigma 1.1 (mirrored border, optional), clipped to the samples' range. Windows are clipped at
//! the border (an edge pixel replicated, for a maximum or minimum the same). Along the rows the
//! box filters are van Herk / Gil-Werman's (three comparisons a pixel whatever the window); down
//! the columns, whole rows at a time (which vectorises), and the hole fills only near a hole.
//! Every loop is bounded by the image size checked first; every buffer is the caller's.
//!
//! [`morphological_near_far`] is `surfaces="near-far"`: the same fill with the inversion flipped
//! (the farther surface wins), and per pixel the nearer fill or the mean of the two. The two fills
//! run side by side (`fill_surfaces`): their hole masks are the same at every step, so what
//! depends on the mask alone (the rows' hole counts, the columns' topmost filled rows, the columns
//! left with a hole) is found once for both.
//!
//! Maxima and minima are plain comparisons (`larger`, `smaller`), the Gaussian's mirrored row
//! is a copy with its four end values, and the pixels still empty after the fills are found by
//! walking only the columns that hold one: on the shared drive's frames 5-14, 24.1 / 21.5 ms ->
//! 14.4 / 11.2 ms a frame for `blur="gaussian", surfaces="near-far"` and 14.6 / 13.2 -> 7.8 /
//! 7.3 ms for `blur="gaussian"` (alternated runs at load 3.1-5.5, `python
//! benchmarks/bench_completion.py --frames 5,6,7,8,9,10,11,12,13,14 --methods
//! morphological:blur=gaussian+surfaces=near-far,morphological:blur=gaussian --repeats 7`), the
//! output the same bit for bit on frames 1-18 (both surfaces settings, with and without blur and
//! extension).

use crate::{need, pixel_count, Error, Result};

/// The Gaussian's sigma (OpenCV's for a 5 x 5 kernel) and its radius.
pub const GAUSSIAN_SIGMA: f64 = 1.1;
const GAUSSIAN_RADIUS: usize = 2;
/// exp(-x^2 / (2 sigma^2)) for x = -2..2, normalised to sum 1, as scipy.ndimage builds them
/// (`no_std` has no `exp`; the test below recomputes them).
const GAUSSIAN_WEIGHTS: [f64; 5] =
    [0.07076637133154647, 0.2444603989116239, 0.36954645951365933, 0.2444603989116239, 0.07076637133154647];
/// `surfaces="near-far"`: the fills differ by more than this fraction of the nearer at a depth edge.
pub const SURFACE_SPLIT: f64 = 0.1;
/// `surfaces="near-far"`: the square in which a return the nearer fill covered makes the nearer win.
pub const COVERED_WINDOW: usize = 7;
/// `surfaces="near-far"`'s Gaussian sigma (5 x 5) and its weights, built as the ones above.
pub const NEAR_FAR_SIGMA: f64 = 1.4;
const NEAR_FAR_WEIGHTS: [f64; 5] =
    [0.11020945604615712, 0.23691201406344845, 0.30575705978078893, 0.23691201406344845, 0.11020945604615712];

/// f32 elements of scratch [`morphological_fill`] needs for a `height` x `width` image.
pub fn morphological_scratch_len(height: usize, width: usize) -> Result<usize> {
    let n = pixel_count(height, width)?;
    // Three image-sized arrays and five line buffers of the longer side plus the widest window.
    Ok(3 * n + 5 * line_len(height, width))
}

/// The widest window's radius (the 31 x 31 fill).
const MAX_RADIUS: usize = 15;

fn line_len(height: usize, width: usize) -> usize {
    height.max(width) + 2 * MAX_RADIUS
}

#[derive(Clone, Copy)]
enum Order {
    Max,
    Min,
}

impl Order {
    #[inline(always)]
    fn pick(self, a: f32, b: f32) -> f32 {
        match self {
            Order::Max => larger(a, b),
            Order::Min => smaller(a, b),
        }
    }
}

/// The larger of two values by one comparison (one `maxps` a vector): the images filtered here
/// hold no NaN and no -0 (finite samples inverted to values > 0, empty = +0, the covered map 0
/// or 1), and there it is `f32::max`, whose NaN rule cost three more instructions a vector and
/// made the filters 28 % of the near-far fill's time (perf, frame 8 of the shared drive).
#[inline(always)]
fn larger(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// The smaller of two values by one comparison: `f32::min` here (see [`larger`]).
#[inline(always)]
fn smaller(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `out[x] = order over line[x - r ..= x + r]` (clipped to the line), by van Herk /
/// Gil-Werman on the line padded with its end values: `padded`, `forward`, `backward` hold at
/// least `len + 2 r` values.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn filter_line(line: &[f32], out: &mut [f32], radius: usize, order: Order, padded: &mut [f32], forward: &mut [f32],
               backward: &mut [f32]) {
    let len = line.len();
    if radius <= DIRECT_RADIUS {
        match order {
            Order::Max => shifted_line(line, &mut out[..len], radius, larger),
            Order::Min => shifted_line(line, &mut out[..len], radius, smaller),
        }
        return;
    }
    let total = len + 2 * radius;
    let size = 2 * radius + 1;
    let (first, last) = (line[0], line[len - 1]);
    padded[..radius].fill(first);
    padded[radius..radius + len].copy_from_slice(line);
    padded[radius + len..total].fill(last);
    // forward: the running order from each block's start; backward: to each block's end.
    for (src, dst) in padded[..total].chunks(size).zip(forward[..total].chunks_mut(size)) {
        let mut best = src[0];
        for (d, &v) in dst.iter_mut().zip(src) {
            best = order.pick(best, v);
            *d = best;
        }
    }
    for (src, dst) in padded[..total].chunks(size).zip(backward[..total].chunks_mut(size)) {
        let mut best = src[src.len() - 1];
        for (d, &v) in dst.iter_mut().zip(src).rev() {
            best = order.pick(best, v);
            *d = best;
        }
    }
    // The window of x is [x, x + 2r] in padded coordinates: a block's end, then the next's start.
    for ((o, &b), &f) in out[..len].iter_mut().zip(&backward[..len]).zip(&forward[2 * radius..2 * radius + len]) {
        *o = order.pick(b, f);
    }
}

/// A row with at least one empty pixel in this many takes the whole-row column pass of
/// `fill_empty` (strided reads per empty pixel cost more beyond it).
const DENSE_HOLE_ROW: usize = 16;

/// Up to this radius a line's window order is taken from shifted copies of the line (2 r
/// passes that vectorise), beyond it by van Herk / Gil-Werman (three passes whatever r).
const DIRECT_RADIUS: usize = 3;

/// `out[x] = pick over line[x - r ..= x + r]` (clipped), one shift at a time each way.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn shifted_line(line: &[f32], out: &mut [f32], radius: usize, pick: impl Fn(f32, f32) -> f32 + Copy) {
    let len = line.len();
    out.copy_from_slice(line);
    for shift in 1..=radius.min(len.saturating_sub(1)) {
        for (o, &v) in out[..len - shift].iter_mut().zip(&line[shift..]) {
            *o = pick(*o, v);
        }
        for (o, &v) in out[shift..].iter_mut().zip(&line[..len - shift]) {
            *o = pick(*o, v);
        }
    }
}

/// A (2 r + 1) x (2 r + 1) box filter of `image` (h x w) into `out`: rows into `temp` (van Herk
/// / Gil-Werman, through three of the line buffers of `lines`), then columns into `out`, whole
/// rows at a time (each output row the order of 2 r + 1 rows of `temp`, which vectorises).
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
fn box_filter(image: &[f32], out: &mut [f32], temp: &mut [f32], h: usize, w: usize, radius: usize, order: Order,
              lines: &mut [f32]) {
    let span = line_len(h, w);
    let (padded, rest) = lines.split_at_mut(span);
    let (forward, rest) = rest.split_at_mut(span);
    let backward = &mut rest[..span];
    for r in 0..h {
        filter_line(&image[r * w..(r + 1) * w], &mut temp[r * w..(r + 1) * w], radius, order, padded, forward, backward);
    }
    for r in 0..h {
        let target = &mut out[r * w..(r + 1) * w];
        let (low, high) = (r.saturating_sub(radius), (r + radius + 1).min(h));
        target.copy_from_slice(&temp[low * w..(low + 1) * w]);
        for rr in low + 1..high {
            for (o, &v) in target.iter_mut().zip(&temp[rr * w..(rr + 1) * w]) {
                *o = order.pick(*o, v);
            }
        }
    }
}

/// Dilation by the 3 x 3 cross, `image` into `out`, row by row.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn dilate_cross(image: &[f32], out: &mut [f32], h: usize, w: usize) {
    for r in 0..h {
        let row = &image[r * w..(r + 1) * w];
        let target = &mut out[r * w..(r + 1) * w];
        shifted_line(row, target, 1, larger);
        if r > 0 {
            for (o, &v) in target.iter_mut().zip(&image[(r - 1) * w..r * w]) {
                *o = larger(*o, v);
            }
        }
        if r + 1 < h {
            for (o, &v) in target.iter_mut().zip(&image[(r + 1) * w..(r + 2) * w]) {
                *o = larger(*o, v);
            }
        }
    }
}

/// Per row of `image` (h x w), its count of empty pixels (<= 0) into `holes` (exact in f32 below
/// 2^24); whether there is any.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn count_holes(image: &[f32], h: usize, w: usize, holes: &mut [f32]) -> bool {
    let mut any = false;
    for (count, row) in holes[..h].iter_mut().zip(image.chunks_exact(w)) {
        let empty = row.iter().filter(|&&v| v <= 0.0).count();
        *count = empty as f32;
        any |= empty > 0;
    }
    any
}

/// The empty pixels (<= 0) of `image`, counted per row in `holes` ([`count_holes`]), take the
/// (2 r + 1)-box dilation's value. Only the rows that hold an empty pixel are filtered down the
/// columns, and only the rows within `radius` of one along them (`dilated` holds the row pass),
/// so a few holes cost a few rows. `lines` holds three line buffers and a row.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn fill_empty(image: &mut [f32], dilated: &mut [f32], h: usize, w: usize, radius: usize, holes: &[f32],
              lines: &mut [f32]) {
    let span = line_len(h, w);
    let (padded, rest) = lines.split_at_mut(span);
    let (forward, rest) = rest.split_at_mut(span);
    let (backward, rest) = rest.split_at_mut(span);
    let column_max = &mut rest[..w];
    let near = |r: usize, holes: &[f32]| holes[r.saturating_sub(radius)..(r + radius + 1).min(h)].iter().any(|&x| x > 0.0);
    for r in 0..h {
        if near(r, holes) {
            filter_line(&image[r * w..(r + 1) * w], &mut dilated[r * w..(r + 1) * w], radius, Order::Max, padded, forward,
                        backward);
        }
    }
    // The column pass reads the row pass of the rows around r, and writes only empty pixels of
    // image, whose own row pass is already taken: so it can write in place.
    for r in 0..h {
        if holes[r] == 0.0 {
            continue;
        }
        let (low, high) = (r.saturating_sub(radius), (r + radius + 1).min(h));
        if holes[r] as usize * DENSE_HOLE_ROW >= w {
            // Many holes in the row: the whole row's column pass, row by row (which vectorises).
            column_max.copy_from_slice(&dilated[low * w..(low + 1) * w]);
            for rr in low + 1..high {
                for (o, &v) in column_max.iter_mut().zip(&dilated[rr * w..(rr + 1) * w]) {
                    *o = larger(*o, v);
                }
            }
            for (o, &v) in image[r * w..(r + 1) * w].iter_mut().zip(column_max.iter()) {
                if *o <= 0.0 {
                    *o = v;
                }
            }
            continue;
        }
        for c in 0..w {
            if image[r * w + c] > 0.0 {
                continue;
            }
            let mut best = 0.0f32;
            for rr in low..high {
                best = larger(best, dilated[rr * w + c]);
            }
            image[r * w + c] = best;
        }
    }
}

/// Mirrored index (d c b | a b c d | c b a) of `i` in a line of `len`.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn mirror(i: isize, len: usize) -> usize {
    if len == 1 {
        return 0;
    }
    let period = 2 * (len as isize - 1);
    let j = i.rem_euclid(period);
    (if j >= len as isize { period - j } else { j }) as usize
}

/// The 5-tap Gaussian down the columns (`src` into `dst`), mirrored border, whole rows at a
/// time (in f32, which vectorises; scipy accumulates in f64: the two agree to f32 rounding).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn gaussian_columns(src: &[f32], dst: &mut [f32], h: usize, w: usize, weights: &[f64; 5]) {
    for r in 0..h {
        let target = &mut dst[r * w..(r + 1) * w];
        target.fill(0.0);
        for (k, &weight) in weights.iter().enumerate() {
            let rr = mirror(r as isize + k as isize - GAUSSIAN_RADIUS as isize, h);
            let weight = weight as f32;
            for (o, &v) in target.iter_mut().zip(&src[rr * w..(rr + 1) * w]) {
                *o += weight * v;
            }
        }
    }
}

/// The 5-tap Gaussian along the rows, `src` into `dst`, through `line` (w + 4 values).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn gaussian_rows(src: &[f32], dst: &mut [f32], h: usize, w: usize, line: &mut [f32], weights: &[f64; 5]) {
    let taps = weights.map(|weight| weight as f32);
    for r in 0..h {
        let row = &src[r * w..(r + 1) * w];
        // The row mirrored at both ends: a copy, and 2 r values by `mirror` (per value it costs a
        // remainder, which over the whole row was 5 % of the near-far fill's time).
        let padded = &mut line[..w + 2 * GAUSSIAN_RADIUS];
        padded[GAUSSIAN_RADIUS..GAUSSIAN_RADIUS + w].copy_from_slice(row);
        for k in 0..GAUSSIAN_RADIUS {
            padded[k] = row[mirror(k as isize - GAUSSIAN_RADIUS as isize, w)];
            padded[GAUSSIAN_RADIUS + w + k] = row[mirror((w + k) as isize, w)];
        }
        let target = &mut dst[r * w..(r + 1) * w];
        target.fill(0.0);
        for (k, &weight) in taps.iter().enumerate() {
            for (o, &v) in target.iter_mut().zip(&line[k..k + w]) {
                *o += weight * v;
            }
        }
    }
}

/// Ku et al.'s completion of the samples (`values` at the flat `indices` of a `height` x `width`
/// image) into `out`, the Gaussian of the result when `blur`, the top extension when
/// `extrapolate` (module notes). `scratch` holds [`morphological_scratch_len`] f32.
///
/// Errors: [`Error::InvalidSize`] for a zero or too large image; [`Error::SizeMismatch`] when
/// indices and values differ in length; [`Error::InvalidArgument`] for no sample, an index
/// outside the image, or a value that is not finite; [`Error::BufferTooShort`].
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn morphological_fill(height: usize, width: usize, indices: &[u32], values: &[f64], extrapolate: bool, blur: bool,
                          scratch: &mut [f32], out: &mut [f64]) -> Result<()> {
    let n = check_fill(height, width, indices, values, out)?;
    need(scratch, morphological_scratch_len(height, width)?)?;
    let (h, w) = (height, width);
    let (image, rest) = scratch.split_at_mut(n);
    let (second, rest) = rest.split_at_mut(n);
    let (temp, lines) = rest.split_at_mut(n);
    let (low, high) = value_range(values);
    fill_surfaces(h, w, indices, values, extrapolate, &mut [Surface { image: &mut *image, nearer: true }], second, temp,
                  lines);
    if blur {
        gaussian(image, temp, h, w, lines, &GAUSSIAN_WEIGHTS);
    }
    for (o, &v) in out[..n].iter_mut().zip(image.iter()) {
        *o = f64::from(v).clamp(low, high);
    }
    Ok(())
}

/// f32 elements of scratch [`morphological_near_far`] needs for a `height` x `width` image.
pub fn morphological_near_far_scratch_len(height: usize, width: usize) -> Result<usize> {
    // Two image-sized arrays beyond the fill's: the second surface and the covered returns' window.
    Ok(morphological_scratch_len(height, width)? + 2 * pixel_count(height, width)?)
}

/// `surfaces="near-far"` of `sparsescan.reconstruct.morphological`: the fill where the nearer
/// surface wins and the fill where the farther wins (both as [`morphological_fill`] without its
/// Gaussian); where they differ by more than [`SURFACE_SPLIT`] of the nearer and a return the
/// nearer fill covered (its value above the mean of the two fills at its pixel, by more than
/// float32 rounding) lies within the [`COVERED_WINDOW`]-wide square, the nearer; their mean
/// elsewhere; then the 5 x 5 Gaussian of sigma [`NEAR_FAR_SIGMA`] when `blur`, clipped to the
/// samples' range. `scratch` holds [`morphological_near_far_scratch_len`] f32.
///
/// Errors: those of [`morphological_fill`].
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn morphological_near_far(height: usize, width: usize, indices: &[u32], values: &[f64], extrapolate: bool,
                              blur: bool, scratch: &mut [f32], out: &mut [f64]) -> Result<()> {
    let n = check_fill(height, width, indices, values, out)?;
    need(scratch, morphological_near_far_scratch_len(height, width)?)?;
    let (h, w) = (height, width);
    let (near, rest) = scratch.split_at_mut(n);
    let (far, rest) = rest.split_at_mut(n);
    let (covered, rest) = rest.split_at_mut(n);
    let (second, rest) = rest.split_at_mut(n);
    let (temp, lines) = rest.split_at_mut(n);
    let (low, high) = value_range(values);
    let mut surfaces = [Surface { image: &mut *near, nearer: true }, Surface { image: &mut *far, nearer: false }];
    fill_surfaces(h, w, indices, values, extrapolate, &mut surfaces, second, temp, lines);
    second.fill(0.0);
    for (&i, &v) in indices.iter().zip(values) {
        let i = i as usize;
        let pair = f64::from(near[i]) + f64::from(far[i]);
        if 2.0 * v > pair * (1.0 + 1e-4) {
            second[i] = 1.0;
        }
    }
    box_filter(second, covered, temp, h, w, COVERED_WINDOW / 2, Order::Max, lines);
    let split = SURFACE_SPLIT as f32;
    for ((n_value, &f_value), &covered_near) in near.iter_mut().zip(far.iter()).zip(covered.iter()) {
        let edge = f_value - *n_value > split * n_value.abs();
        if !(edge && covered_near > 0.0) {
            *n_value = 0.5 * (*n_value + f_value);
        }
    }
    if blur {
        gaussian(near, temp, h, w, lines, &NEAR_FAR_WEIGHTS);
    }
    for (o, &v) in out[..n].iter_mut().zip(near.iter()) {
        *o = f64::from(v).clamp(low, high);
    }
    Ok(())
}

/// The pixel count after the checks both entries share (module notes, "Errors").
#[cfg_attr(feature = "inline-stages", inline(always))]
fn check_fill(height: usize, width: usize, indices: &[u32], values: &[f64], out: &[f64]) -> Result<usize> {
    let n = pixel_count(height, width)?;
    if indices.len() != values.len() {
        return Err(Error::SizeMismatch);
    }
    if indices.is_empty() || indices.iter().any(|&i| i as usize >= n) || values.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument);
    }
    need(out, n)?;
    Ok(n)
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn value_range(values: &[f64]) -> (f64, f64) {
    let low = values.iter().copied().fold(f64::INFINITY, f64::min);
    let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (low, high)
}

/// The 5-tap Gaussian of `weights`, columns then rows as scipy does, `image` in place through `temp`.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn gaussian(image: &mut [f32], temp: &mut [f32], h: usize, w: usize, lines: &mut [f32], weights: &[f64; 5]) {
    gaussian_columns(image, temp, h, w, weights);
    gaussian_rows(temp, image, h, w, lines, weights);
}

/// One surface of [`fill_surfaces`]: its image and which surface wins where two meet.
struct Surface<'a> {
    image: &'a mut [f32],
    nearer: bool,
}

/// Steps 1-6 of the module notes into each surface's image as depth (float32): with the nearer
/// surface winning where two meet (`nearer`, the paper's inversion `d_max - z`) or the farther
/// (`z - d_min`, `d_min` as far below the nearest return as `d_max` lies above the farthest).
///
/// The surfaces are filled side by side: every value a fill writes is above zero (at least the
/// margin), so which pixels are empty after each step depends on the samples' positions alone,
/// the same for every surface; the per-row hole counts, each column's topmost filled row and
/// the test for pixels left empty are taken once, on the first surface, for all of them.
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
fn fill_surfaces(h: usize, w: usize, indices: &[u32], values: &[f64], extrapolate: bool, surfaces: &mut [Surface<'_>],
                 second: &mut [f32], temp: &mut [f32], lines: &mut [f32]) {
    let (low, high) = value_range(values);
    let span = high.abs().max(high - low) * 0.25;
    let margin = if span > 0.0 { span } else { 1.0 };
    let frame = |nearer: bool| if nearer { (high + margin, -1.0) } else { (low - margin, 1.0) };
    for surface in surfaces.iter_mut() {
        let (reference, sign) = frame(surface.nearer);
        let image = &mut *surface.image;
        image.iter_mut().for_each(|v| *v = 0.0);
        for (&i, &v) in indices.iter().zip(values) {
            image[i as usize] = (sign * (v - reference)) as f32;
        }
        // The 5 x 5 diamond: the 3 x 3 cross twice.
        dilate_cross(image, second, h, w);
        dilate_cross(second, image, h, w);
        // The closing: a 5 x 5 dilation, then a 5 x 5 erosion.
        box_filter(image, second, temp, h, w, 2, Order::Max, lines);
        box_filter(second, image, temp, h, w, 2, Order::Min, lines);
    }
    let (holes, fill_lines) = lines.split_at_mut(line_len(h, w));
    let fill_all = |surfaces: &mut [Surface<'_>], second: &mut [f32], radius: usize, holes: &mut [f32],
                    fill_lines: &mut [f32]| {
        if count_holes(surfaces[0].image, h, w, holes) {
            for surface in surfaces.iter_mut() {
                fill_empty(surface.image, second, h, w, radius, holes, fill_lines);
            }
        }
    };
    fill_all(surfaces, second, 3, holes, fill_lines);
    if extrapolate {
        // Each column's topmost filled row (as f32, exact below 2^24) in `second`, found row by
        // row; then per surface the value there (in `temp`) up the column above it.
        let rows_seen = &mut second[..w];
        rows_seen.fill(-1.0);
        for (r, row) in surfaces[0].image.chunks_exact(w).enumerate() {
            for (seen, &v) in rows_seen.iter_mut().zip(row) {
                if *seen < 0.0 && v > 0.0 {
                    *seen = r as f32;
                }
            }
        }
        let tops = &mut temp[..w];
        for surface in surfaces.iter_mut() {
            let image = &mut *surface.image;
            for (c, (t, &seen)) in tops.iter_mut().zip(rows_seen.iter()).enumerate() {
                *t = if seen < 0.0 { 0.0 } else { image[seen as usize * w + c] };
            }
            for r in 0..h {
                for ((o, &t), &seen) in image[r * w..(r + 1) * w].iter_mut().zip(tops.iter()).zip(rows_seen.iter()) {
                    if (r as f32) < seen {
                        *o = t;
                    }
                }
            }
        }
    }
    fill_all(surfaces, second, MAX_RADIUS, holes, fill_lines);
    let holed = &mut temp[..w];
    let left_empty = holed_columns(surfaces[0].image, w, holed);
    for surface in surfaces.iter_mut() {
        let (reference, sign) = frame(surface.nearer);
        let image = &mut *surface.image;
        if left_empty {
            // (`holed` is marked again for each surface: the same marks.)
            fill_left_empty(image, h, w, holed, second);
        }
        for v in image.iter_mut() {
            *v = (reference + sign * f64::from(*v)) as f32;
        }
    }
}

/// The pixels still empty after the fills (`holed`, per column: 1 where it holds one, as
/// [`holed_columns`] found): the nearest filled pixel of the column (the upper on a tie), else of
/// the row (the left on a tie), the sources being the pixels filled before this step. Walks
/// only the columns with a hole (usually a few: the image's lower corners) and, for the second
/// rule, only the columns with no filled pixel at all (marked 2 in `holed` on the way);
/// `distance` (h values) holds a column's distance to the nearest filled pixel below each of its
/// empty pixels (f32, exact below 2^24), and -1 at a filled one.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn fill_left_empty(image: &mut [f32], h: usize, w: usize, holed: &mut [f32], distance: &mut [f32]) {
    const ALL_EMPTY: f32 = 2.0;
    let distance = &mut distance[..h];
    let mut any_all_empty = false;
    for c in 0..w {
        if holed[c] <= 0.0 {
            continue;
        }
        // From the bottom: each empty pixel takes the nearest filled value below; then from the
        // top, the nearest above where it is as near or nearer.
        let mut below: Option<(usize, f32)> = None;
        for r in (0..h).rev() {
            let slot = &mut image[r * w + c];
            if *slot > 0.0 {
                below = Some((r, *slot));
                distance[r] = -1.0;
            } else if let Some((row, value)) = below {
                *slot = value;
                distance[r] = (row - r) as f32;
            } else {
                distance[r] = f32::INFINITY;
            }
        }
        if below.is_none() {
            holed[c] = ALL_EMPTY;
            any_all_empty = true;
            continue;
        }
        let mut above: Option<(usize, f32)> = None;
        for r in 0..h {
            let slot = &mut image[r * w + c];
            if distance[r] < 0.0 {
                above = Some((r, *slot));
            } else if let Some((row, value)) = above {
                if (r - row) as f32 <= distance[r] {
                    *slot = value;
                }
            }
        }
    }
    if !any_all_empty {
        return;
    }
    // A column with no filled pixel stays empty through the above; its pixels take those of
    // the nearest column that had one (all filled now), the left on a tie.
    for c in 0..w {
        if holed[c] != ALL_EMPTY {
            continue;
        }
        let has_source = |k: usize| holed[k] != ALL_EMPTY;
        let source = (1..w).find_map(|d| {
            if c >= d && has_source(c - d) {
                Some(c - d)
            } else if c + d < w && has_source(c + d) {
                Some(c + d)
            } else {
                None
            }
        });
        if let Some(source) = source {
            for r in 0..h {
                image[r * w + c] = image[r * w + source];
            }
        }
    }
}

/// Per column of `image` (h x w): 1 where it holds an empty pixel (<= 0), else 0, into `holed`;
/// whether any column does.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn holed_columns(image: &[f32], w: usize, holed: &mut [f32]) -> bool {
    let holed = &mut holed[..w];
    holed.fill(0.0);
    for row in image.chunks_exact(w) {
        for (flag, &v) in holed.iter_mut().zip(row) {
            if v <= 0.0 {
                *flag = 1.0;
            }
        }
    }
    holed.iter().any(|&flag| flag > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The still-empty fill as whole-image sweeps (what ran before [`fill_left_empty`]): from the
    /// bottom and from the top over every column, then the nearest filled pixel of the row.
    fn fill_left_empty_by_sweeps(image: &mut [f32], h: usize, w: usize) {
        let temp = image.to_vec();
        let mut distance = vec![0f32; h * w];
        let (mut column_value, mut column_row) = (vec![0f32; w], vec![-1f32; w]);
        for r in (0..h).rev() {
            for c in 0..w {
                if temp[r * w + c] > 0.0 {
                    column_value[c] = temp[r * w + c];
                    column_row[c] = r as f32;
                } else if column_row[c] >= 0.0 {
                    image[r * w + c] = column_value[c];
                    distance[r * w + c] = column_row[c] - r as f32;
                } else {
                    distance[r * w + c] = f32::INFINITY;
                }
            }
        }
        column_row.fill(-1.0);
        for r in 0..h {
            for c in 0..w {
                if temp[r * w + c] > 0.0 {
                    column_value[c] = temp[r * w + c];
                    column_row[c] = r as f32;
                } else if column_row[c] >= 0.0 && r as f32 - column_row[c] <= distance[r * w + c] {
                    image[r * w + c] = column_value[c];
                }
            }
        }
        let temp = image.to_vec();
        for r in 0..h {
            for c in 0..w {
                if temp[r * w + c] > 0.0 {
                    continue;
                }
                for d in 1..w {
                    if c >= d && temp[r * w + c - d] > 0.0 {
                        image[r * w + c] = temp[r * w + c - d];
                        break;
                    }
                    if c + d < w && temp[r * w + c + d] > 0.0 {
                        image[r * w + c] = temp[r * w + c + d];
                        break;
                    }
                }
            }
        }
    }

    #[test]
    fn the_column_walks_fill_what_the_whole_image_sweeps_filled() {
        let mut seed = 11u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as usize
        };
        for case in 0..200 {
            let (h, w) = (1 + next() % 9, 1 + next() % 13);
            // Some columns wholly empty, the rest filled at random (ties included).
            let empty_columns: Vec<bool> = (0..w).map(|_| next() % 3 == 0).collect();
            let mut image: Vec<f32> = (0..h * w)
                .map(|i| if empty_columns[i % w] || next() % 2 == 0 { 0.0 } else { 1.0 + (next() % 50) as f32 })
                .collect();
            if image.iter().all(|&v| v <= 0.0) {
                image[next() % (h * w)] = 3.0;
            }
            let mut expected = image.clone();
            fill_left_empty_by_sweeps(&mut expected, h, w);
            let (mut holed, mut distance) = (vec![0f32; w], vec![0f32; h]);
            if holed_columns(&image, w, &mut holed) {
                fill_left_empty(&mut image, h, w, &mut holed, &mut distance);
            }
            assert_eq!(image, expected, "case {case}: {h} x {w}");
        }
    }

    #[test]
    fn the_gaussian_weights_are_the_normalised_exponentials() {
        for (sigma, weights) in [(GAUSSIAN_SIGMA, GAUSSIAN_WEIGHTS), (NEAR_FAR_SIGMA, NEAR_FAR_WEIGHTS)] {
            let raw: Vec<f64> = (-2..=2).map(|x: i32| (-0.5 * f64::from(x * x) / (sigma * sigma)).exp()).collect();
            let total: f64 = raw.iter().sum();
            for (weight, value) in weights.iter().zip(&raw) {
                assert!((weight - value / total).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn near_far_is_finite_within_the_samples_range_lies_between_the_fills_and_refuses_bad_input() {
        let (h, w) = (20usize, 30usize);
        let indices = [5u32, 77, 300, 301, 330, 599];
        let values = [4.0, 30.0, 12.5, 40.0, 12.0, 8.0];
        let mut scratch = vec![0f32; morphological_near_far_scratch_len(h, w).unwrap()];
        let (mut blended, mut near, mut far) = (vec![0f64; h * w], vec![0f64; h * w], vec![0f64; h * w]);
        morphological_near_far(h, w, &indices, &values, true, false, &mut scratch, &mut blended).unwrap();
        morphological_fill(h, w, &indices, &values, true, false, &mut scratch, &mut near).unwrap();
        let flipped: Vec<f64> = values.iter().map(|v| 100.0 - v).collect();
        morphological_fill(h, w, &indices, &flipped, true, false, &mut scratch, &mut far).unwrap();
        for ((&b, &n), &f) in blended.iter().zip(&near).zip(&far) {
            let f = 100.0 - f;
            assert!((4.0..=40.0).contains(&b));
            assert!((b - n).abs() < 1e-4 || (b - 0.5 * (n + f)).abs() < 1e-4, "{b} is neither {n} nor the mean with {f}");
        }
        morphological_near_far(h, w, &indices, &values, true, true, &mut scratch, &mut blended).unwrap();
        assert!(blended.iter().all(|&v| (4.0..=40.0).contains(&v)));
        let short = morphological_scratch_len(h, w).unwrap();
        assert_eq!(morphological_near_far(h, w, &indices, &values, true, true, &mut scratch[..short], &mut blended),
                   Err(Error::BufferTooShort));
        assert_eq!(morphological_near_far(h, w, &[600], &[1.0], true, true, &mut scratch, &mut blended),
                   Err(Error::InvalidArgument));
    }

    #[test]
    fn the_box_filter_is_the_clipped_window_maximum() {
        let (h, w) = (7usize, 9usize);
        let image: Vec<f32> = (0..h * w).map(|i| ((i * 37) % 11) as f32).collect();
        for radius in [1usize, 2, 3] {
            let (mut out, mut temp) = (vec![0f32; h * w], vec![0f32; h * w]);
            let mut lines = vec![0f32; 5 * line_len(h, w)];
            box_filter(&image, &mut out, &mut temp, h, w, radius, Order::Max, &mut lines);
            for r in 0..h {
                for c in 0..w {
                    let mut best = f32::MIN;
                    for rr in r.saturating_sub(radius)..(r + radius + 1).min(h) {
                        for cc in c.saturating_sub(radius)..(c + radius + 1).min(w) {
                            best = best.max(image[rr * w + cc]);
                        }
                    }
                    assert_eq!(out[r * w + c], best, "radius {radius} at ({r}, {c})");
                }
            }
        }
    }

    #[test]
    fn a_fill_is_finite_within_the_samples_range_and_bad_input_is_refused() {
        let (h, w) = (20usize, 30usize);
        let indices = [5u32, 77, 300, 599];
        let values = [4.0, 30.0, 12.5, 8.0];
        let mut scratch = vec![0f32; morphological_scratch_len(h, w).unwrap()];
        let mut out = vec![0f64; h * w];
        morphological_fill(h, w, &indices, &values, true, true, &mut scratch, &mut out).unwrap();
        assert!(out.iter().all(|&v| (4.0..=30.0).contains(&v)));
        assert_eq!(morphological_fill(h, w, &[600], &[1.0], true, true, &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(morphological_fill(h, w, &[], &[], true, true, &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(morphological_fill(h, w, &[1], &[f64::NAN], true, true, &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(morphological_fill(0, w, &[1], &[1.0], true, true, &mut scratch, &mut out), Err(Error::InvalidSize));
        assert_eq!(morphological_fill(h, w, &[1], &[1.0], true, true, &mut scratch[..10], &mut out), Err(Error::BufferTooShort));
    }
}
