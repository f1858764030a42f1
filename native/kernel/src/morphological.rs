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

use crate::{need, pixel_count, Error, Result};

/// The Gaussian's sigma (OpenCV's for a 5 x 5 kernel) and its radius.
pub const GAUSSIAN_SIGMA: f64 = 1.1;
const GAUSSIAN_RADIUS: usize = 2;
/// exp(-x^2 / (2 sigma^2)) for x = -2..2, normalised to sum 1, as scipy.ndimage builds them
/// (`no_std` has no `exp`; the test below recomputes them).
const GAUSSIAN_WEIGHTS: [f64; 5] =
    [0.07076637133154647, 0.2444603989116239, 0.36954645951365933, 0.2444603989116239, 0.07076637133154647];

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
        target.copy_from_slice(row);
        for c in 1..w {
            target[c] = target[c].max(row[c - 1]);
            target[c - 1] = target[c - 1].max(row[c]);
        }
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
    // Per row: 1 where it holds an empty pixel (in the fourth line buffer, h <= span values).
    let holes = &mut rest[..span];
    let mut any = false;
    for r in 0..h {
        let empty = image[r * w..(r + 1) * w].iter().any(|&v| v <= 0.0);
        holes[r] = if empty { 1.0 } else { 0.0 };
        any |= empty;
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
fn gaussian_columns(src: &[f32], dst: &mut [f32], h: usize, w: usize) {
    for r in 0..h {
        let target = &mut dst[r * w..(r + 1) * w];
        target.fill(0.0);
        for (k, &weight) in GAUSSIAN_WEIGHTS.iter().enumerate() {
            let rr = mirror(r as isize + k as isize - GAUSSIAN_RADIUS as isize, h);
            let weight = weight as f32;
            for (o, &v) in target.iter_mut().zip(&src[rr * w..(rr + 1) * w]) {
                *o += weight * v;
            }
        }
    }
}

/// The 5-tap Gaussian along the rows, `src` into `dst`, through `line` (w + 4 values).
fn gaussian_rows(src: &[f32], dst: &mut [f32], h: usize, w: usize, line: &mut [f32]) {
    let taps = GAUSSIAN_WEIGHTS.map(|weight| weight as f32);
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
    let n = pixel_count(height, width)?;
    if indices.len() != values.len() {
        return Err(Error::SizeMismatch);
    }
    if indices.is_empty() || indices.iter().any(|&i| i as usize >= n) || values.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument);
    }
    need(out, n)?;
    need(scratch, morphological_scratch_len(height, width)?)?;
    let (h, w) = (height, width);
    let (image, rest) = scratch.split_at_mut(n);
    let (second, rest) = rest.split_at_mut(n);
    let (temp, lines) = rest.split_at_mut(n);
    let low = values.iter().copied().fold(f64::INFINITY, f64::min);
    let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = high.abs().max(high - low) * 0.25;
    let d_max = high + if span > 0.0 { span } else { 1.0 };

    image.iter_mut().for_each(|v| *v = 0.0);
    for (&i, &v) in indices.iter().zip(values) {
        image[i as usize] = (d_max - v) as f32;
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
        temp.copy_from_slice(image);
        for c in 0..w {
            for r in 0..h {
                if temp[r * w + c] > 0.0 {
                    continue;
                }
                let mut found = None;
                for d in 1..h {
                    if r >= d && temp[(r - d) * w + c] > 0.0 {
                        found = Some(temp[(r - d) * w + c]);
                        break;
                    }
                    if r + d < h && temp[(r + d) * w + c] > 0.0 {
                        found = Some(temp[(r + d) * w + c]);
                        break;
                    }
                }
                if let Some(v) = found {
                    image[r * w + c] = v;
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
        *v = (d_max - f64::from(*v)) as f32;
    }
    if blur {
        // scipy filters axis 0 first, then axis 1.
        gaussian_columns(image, temp, h, w);
        gaussian_rows(temp, image, h, w, lines);
    }
    for (o, &v) in out[..n].iter_mut().zip(image.iter()) {
        *o = f64::from(v).clamp(low, high);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gaussian_weights_are_the_normalised_exponentials() {
        let raw: Vec<f64> = (-2..=2).map(|x: i32| (-0.5 * f64::from(x * x) / (GAUSSIAN_SIGMA * GAUSSIAN_SIGMA)).exp()).collect();
        let total: f64 = raw.iter().sum();
        for (weight, value) in GAUSSIAN_WEIGHTS.iter().zip(&raw) {
            assert!((weight - value / total).abs() < 1e-15);
        }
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
