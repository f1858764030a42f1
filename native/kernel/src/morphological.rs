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
//! (the farther surface wins), and per pixel the nearer fill or the mean of the two.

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
    fn pick(self, a: f32, b: f32) -> f32 {
        match self {
            Order::Max => a.max(b),
            Order::Min => a.min(b),
        }
    }
}

/// `out[x] = order over line[x - r ..= x + r]` (clipped to the line), by van Herk /
/// Gil-Werman on the line padded with its end values: `padded`, `forward`, `backward` hold at
/// least `len + 2 r` values.
fn filter_line(line: &[f32], out: &mut [f32], radius: usize, order: Order, padded: &mut [f32], forward: &mut [f32],
               backward: &mut [f32]) {
    let len = line.len();
    if radius <= DIRECT_RADIUS {
        match order {
            Order::Max => shifted_line(line, &mut out[..len], radius, f32::max),
            Order::Min => shifted_line(line, &mut out[..len], radius, f32::min),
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
        target.copy_from_slice(&temp[r * w..(r + 1) * w]);
        for rr in r.saturating_sub(radius)..(r + radius + 1).min(h) {
            for (o, &v) in target.iter_mut().zip(&temp[rr * w..(rr + 1) * w]) {
                *o = order.pick(*o, v);
            }
        }
    }
}

/// Dilation by the 3 x 3 cross, `image` into `out`, row by row.
fn dilate_cross(image: &[f32], out: &mut [f32], h: usize, w: usize) {
    for r in 0..h {
        let row = &image[r * w..(r + 1) * w];
        let target = &mut out[r * w..(r + 1) * w];
        shifted_line(row, target, 1, f32::max);
        if r > 0 {
            for (o, &v) in target.iter_mut().zip(&image[(r - 1) * w..r * w]) {
                *o = o.max(v);
            }
        }
        if r + 1 < h {
            for (o, &v) in target.iter_mut().zip(&image[(r + 1) * w..(r + 2) * w]) {
                *o = o.max(v);
            }
        }
    }
}

/// The empty pixels (<= 0) of `image` take the (2 r + 1)-box dilation's value. Only the rows
/// that hold an empty pixel are filtered down the columns, and only the rows within `radius` of
/// one along them (`dilated` holds the row pass), so a few holes cost a few rows.
fn fill_empty(image: &mut [f32], dilated: &mut [f32], h: usize, w: usize, radius: usize, lines: &mut [f32]) {
    let span = line_len(h, w);
    let (padded, rest) = lines.split_at_mut(span);
    let (forward, rest) = rest.split_at_mut(span);
    let (backward, rest) = rest.split_at_mut(span);
    // Per row: its count of empty pixels (in the fourth line buffer, h <= span values, exact in
    // f32 below 2^24); the fifth holds a row's column pass.
    let (holes, rest) = rest.split_at_mut(span);
    let column_max = &mut rest[..w];
    let mut any = false;
    for r in 0..h {
        let empty = image[r * w..(r + 1) * w].iter().filter(|&&v| v <= 0.0).count();
        holes[r] = empty as f32;
        any |= empty > 0;
    }
    if !any {
        return;
    }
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
                    *o = o.max(v);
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
                best = best.max(dilated[rr * w + c]);
            }
            image[r * w + c] = best;
        }
    }
}

/// Mirrored index (d c b | a b c d | c b a) of `i` in a line of `len`.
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
fn gaussian_rows(src: &[f32], dst: &mut [f32], h: usize, w: usize, line: &mut [f32], weights: &[f64; 5]) {
    let taps = weights.map(|weight| weight as f32);
    for r in 0..h {
        let row = &src[r * w..(r + 1) * w];
        for (k, slot) in line[..w + 2 * GAUSSIAN_RADIUS].iter_mut().enumerate() {
            *slot = row[mirror(k as isize - GAUSSIAN_RADIUS as isize, w)];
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
pub fn morphological_fill(height: usize, width: usize, indices: &[u32], values: &[f64], extrapolate: bool, blur: bool,
                          scratch: &mut [f32], out: &mut [f64]) -> Result<()> {
    let n = check_fill(height, width, indices, values, out)?;
    need(scratch, morphological_scratch_len(height, width)?)?;
    let (h, w) = (height, width);
    let (image, rest) = scratch.split_at_mut(n);
    let (second, rest) = rest.split_at_mut(n);
    let (temp, lines) = rest.split_at_mut(n);
    let (low, high) = value_range(values);
    fill_surface(h, w, indices, values, extrapolate, true, image, second, temp, lines);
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
    fill_surface(h, w, indices, values, extrapolate, true, near, second, temp, lines);
    fill_surface(h, w, indices, values, extrapolate, false, far, second, temp, lines);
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

fn value_range(values: &[f64]) -> (f64, f64) {
    let low = values.iter().copied().fold(f64::INFINITY, f64::min);
    let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (low, high)
}

/// The 5-tap Gaussian of `weights`, columns then rows as scipy does, `image` in place through `temp`.
fn gaussian(image: &mut [f32], temp: &mut [f32], h: usize, w: usize, lines: &mut [f32], weights: &[f64; 5]) {
    gaussian_columns(image, temp, h, w, weights);
    gaussian_rows(temp, image, h, w, lines, weights);
}

/// Steps 1-6 of the module notes into `image` as depth (float32): with the nearer surface
/// winning where two meet (`nearer`, the paper's inversion `d_max - z`) or the farther
/// (`z - d_min`, `d_min` as far below the nearest return as `d_max` lies above the farthest).
#[allow(clippy::too_many_arguments)]
fn fill_surface(h: usize, w: usize, indices: &[u32], values: &[f64], extrapolate: bool, nearer: bool,
                image: &mut [f32], second: &mut [f32], temp: &mut [f32], lines: &mut [f32]) {
    let (low, high) = value_range(values);
    let span = high.abs().max(high - low) * 0.25;
    let margin = if span > 0.0 { span } else { 1.0 };
    let (reference, sign) = if nearer { (high + margin, -1.0) } else { (low - margin, 1.0) };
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
    fill_empty(image, second, h, w, 3, lines);
    if extrapolate {
        // Each column's topmost filled row, found row by row: its value in `temp`, its row (as
        // f32, exact below 2^24) in `second`.
        let tops = &mut temp[..w];
        let rows_seen = &mut second[..w];
        tops.fill(0.0);
        rows_seen.fill(-1.0);
        for r in 0..h {
            for ((t, seen), &v) in tops.iter_mut().zip(rows_seen[..w].iter_mut()).zip(&image[r * w..(r + 1) * w]) {
                if *seen < 0.0 && v > 0.0 {
                    *seen = r as f32;
                    *t = v;
                }
            }
        }
        for r in 0..h {
            for ((o, &t), &seen) in image[r * w..(r + 1) * w].iter_mut().zip(tops.iter()).zip(rows_seen[..w].iter()) {
                if (r as f32) < seen {
                    *o = t;
                }
            }
        }
    }
    fill_empty(image, second, h, w, MAX_RADIUS, lines);
    // Still empty: the nearest filled pixel of the column (the upper on a tie), else of the row.
    if image.iter().any(|&v| v <= 0.0) {
        // Two sweeps of whole rows: from the bottom, each empty pixel takes the nearest filled
        // value below it and keeps its distance (in `second`; f32, exact below 2^24); from the
        // top, the nearest above replaces it where it is as near or nearer. `temp` holds the
        // first sweep's input, `lines` the per-column state (value, row) of a sweep.
        temp.copy_from_slice(image);
        let (column_value, rest) = lines.split_at_mut(w);
        let column_row = &mut rest[..w];
        column_row.fill(-1.0);
        column_value.fill(0.0);
        for r in (0..h).rev() {
            let source = &temp[r * w..(r + 1) * w];
            let target = &mut image[r * w..(r + 1) * w];
            let distance = &mut second[r * w..(r + 1) * w];
            for c in 0..w {
                if source[c] > 0.0 {
                    column_value[c] = source[c];
                    column_row[c] = r as f32;
                } else if column_row[c] >= 0.0 {
                    target[c] = column_value[c];
                    distance[c] = column_row[c] - r as f32;
                } else {
                    distance[c] = f32::INFINITY;
                }
            }
        }
        column_row.fill(-1.0);
        for r in 0..h {
            let source = &temp[r * w..(r + 1) * w];
            let target = &mut image[r * w..(r + 1) * w];
            let distance = &second[r * w..(r + 1) * w];
            for c in 0..w {
                if source[c] > 0.0 {
                    column_value[c] = source[c];
                    column_row[c] = r as f32;
                } else if column_row[c] >= 0.0 && r as f32 - column_row[c] <= distance[c] {
                    target[c] = column_value[c];
                }
            }
        }
        temp.copy_from_slice(image);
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
    for v in image.iter_mut() {
        *v = (reference + sign * f64::from(*v)) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
