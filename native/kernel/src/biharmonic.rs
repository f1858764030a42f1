//! Real-time reconstruction: the smoothest surface (in second differences) through the samples.
//!
//! The algorithm of `sparsescan.reconstruct.biharmonic` (its numpy reference, same operations in
//! float32; results agree to float32 rounding, not bit for bit, since the sums are ordered
//! differently): minimise `sum_p w_p (L z)_p^2` with `z` fixed at the samples, `L` the 5-point
//! graph Laplacian with free borders and `w` 1 except at samples next to a depth jump
//! (`1 / (1 + (jump / edge)^2)`, jump = largest difference to a sampled 4-neighbour). Solved by a
//! cascade of conjugate-gradient solves on a pyramid of 2x2 block means of the samples, coarse to
//! fine, `iterations` steps per level. Every loop is bounded by the image size checked first;
//! every buffer is the caller's.

use crate::{need, pixel_count, Error, Result};

/// Coarsen until both sides are at most this many pixels (the reference's `_COARSEST`).
pub const COARSEST: usize = 8;

/// Visits (level, height, width) of each pyramid level, finest first; returns the level count.
fn levels(height: usize, width: usize, mut visit: impl FnMut(usize, usize, usize)) -> usize {
    let (mut h, mut w, mut level) = (height, width, 0usize);
    loop {
        visit(level, h, w);
        level += 1;
        if h.max(w) <= COARSEST {
            return level;
        }
        h = h.div_ceil(2);
        w = w.div_ceil(2);
    }
}

/// Pixels over every pyramid level of a `height` x `width` image.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn pyramid_len(height: usize, width: usize) -> usize {
    let mut total = 0usize;
    levels(height, width, |_, h, w| total += h * w);
    total
}

/// f32 elements of scratch [`biharmonic_fill`] needs for a `height` x `width` image.
pub fn biharmonic_scratch_len(height: usize, width: usize) -> Result<usize> {
    let n = pixel_count(height, width)?;
    // Two pyramids (sums, counts) of at most 4/3 n, and seven level-sized work arrays.
    Ok(2 * pyramid_len(height, width) + 7 * n)
}

/// What a fill reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillEnd {
    /// Pyramid levels solved.
    pub levels: usize,
    /// Norm of the energy's gradient on the free pixels of the finest level at the end.
    pub residual: f64,
}

/// `out = L u` on an `h` x `w` image (forward differences, free borders). Row by row, each term
/// a straight loop over a row, so that it vectorises.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn laplacian(u: &[f32], h: usize, w: usize, out: &mut [f32]) {
    for r in 0..h {
        let row = &u[r * w..(r + 1) * w];
        let target = &mut out[r * w..(r + 1) * w];
        let vertical = (r > 0) as u32 + (r + 1 < h) as u32;
        let inner = (vertical + 2) as f32;
        for (o, &x) in target.iter_mut().zip(row) {
            *o = inner * x;
        }
        if w > 1 {
            // The end columns have one horizontal neighbour, not two.
            target[0] -= row[0];
            target[w - 1] -= row[w - 1];
        } else {
            target[0] -= 2.0 * row[0];
        }
        if r > 0 {
            for (o, &x) in target.iter_mut().zip(&u[(r - 1) * w..r * w]) {
                *o -= x;
            }
        }
        if r + 1 < h {
            for (o, &x) in target.iter_mut().zip(&u[(r + 1) * w..(r + 2) * w]) {
                *o -= x;
            }
        }
        if w > 1 {
            for (o, &x) in target[1..].iter_mut().zip(&row[..w - 1]) {
                *o -= x;
            }
            for (o, &x) in target[..w - 1].iter_mut().zip(&row[1..]) {
                *o -= x;
            }
        }
    }
}

/// `second = L W L u`.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn energy_gradient(u: &[f32], weights: &[f32], h: usize, w: usize, first: &mut [f32], second: &mut [f32]) {
    laplacian(u, h, w, first);
    for (f, &wt) in first.iter_mut().zip(weights) {
        *f *= wt;
    }
    laplacian(first, h, w, second);
}

/// Dot product in f64 with eight partial sums (one chain of dependent adds would bound it).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn dot(a: &[f32], b: &[f32]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let (a_chunks, b_chunks) = (a.chunks_exact(8), b.chunks_exact(8));
    let (a_tail, b_tail) = (a_chunks.remainder(), b_chunks.remainder());
    for (x, y) in a_chunks.zip(b_chunks) {
        for k in 0..8 {
            lanes[k] += x[k] as f64 * y[k] as f64;
        }
    }
    let tail: f64 = a_tail.iter().zip(b_tail).map(|(&x, &y)| x as f64 * y as f64).sum();
    lanes.iter().sum::<f64>() + tail
}

struct Work<'a> {
    weights: &'a mut [f32],
    residual: &'a mut [f32],
    direction: &'a mut [f32],
    first: &'a mut [f32],
    second: &'a mut [f32],
}

/// `iterations` CG steps on the level's energy over its free pixels (`counts == 0`), in place.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn conjugate_gradient(z: &mut [f32], counts: &[f32], h: usize, w: usize, iterations: u32, work: &mut Work<'_>) -> f64 {
    let n = h * w;
    let weights = &work.weights[..n];
    let (residual, direction) = (&mut work.residual[..n], &mut work.direction[..n]);
    let (first, second) = (&mut work.first[..n], &mut work.second[..n]);
    energy_gradient(z, weights, h, w, first, second);
    for ((r, &g), &k) in residual.iter_mut().zip(second.iter()).zip(counts) {
        *r = if k > 0.0 { 0.0 } else { -g };
    }
    direction.copy_from_slice(residual);
    let mut rr = dot(residual, residual);
    for _ in 0..iterations {
        if rr == 0.0 {
            break;
        }
        energy_gradient(direction, weights, h, w, first, second);
        for (g, &k) in second.iter_mut().zip(counts) {
            *g = if k > 0.0 { 0.0 } else { *g };
        }
        let curvature = dot(direction, second);
        // The direction lies in the kernel: nothing left to minimise.
        if curvature <= 0.0 {
            break;
        }
        let step = (rr / curvature) as f32;
        for (x, &d) in z.iter_mut().zip(direction.iter()) {
            *x += step * d;
        }
        for (r, &g) in residual.iter_mut().zip(second.iter()) {
            *r -= step * g;
        }
        let rr_next = dot(residual, residual);
        let scale = (rr_next / rr) as f32;
        for (d, &r) in direction.iter_mut().zip(residual.iter()) {
            *d = *d * scale + r;
        }
        rr = rr_next;
    }
    libm::sqrt(rr)
}

/// Curvature weights of a level into `weights` (1 on free pixels).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn curvature_weights(z: &[f32], counts: &[f32], h: usize, w: usize, edge: f32, weights: &mut [f32]) {
    for r in 0..h {
        for c in 0..w {
            let i = r * w + c;
            if counts[i] <= 0.0 {
                weights[i] = 1.0;
                continue;
            }
            let mut jump = 0.0f32;
            let mut look = |j: usize| {
                if counts[j] > 0.0 {
                    jump = jump.max((z[i] - z[j]).abs());
                }
            };
            if r > 0 {
                look(i - w);
            }
            if r + 1 < h {
                look(i + w);
            }
            if c > 0 {
                look(i - 1);
            }
            if c + 1 < w {
                look(i + 1);
            }
            let ratio = jump / edge;
            weights[i] = 1.0 / (1.0 + ratio * ratio);
        }
    }
}

/// The dense `height` x `width` map through `values` at the flat `indices` into `out` (f64,
/// samples put back exactly). `edge` None (or not positive and finite: refused) weighs every
/// sample 1. `scratch` holds [`biharmonic_scratch_len`] f32 values. A repeated index is averaged
/// in the pyramid; the caller refuses repeats where that matters.
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn biharmonic_fill(
    height: usize,
    width: usize,
    indices: &[u32],
    values: &[f64],
    iterations: u32,
    edge: Option<f64>,
    scratch: &mut [f32],
    out: &mut [f64],
) -> Result<FillEnd> {
    let n = pixel_count(height, width)?;
    if indices.len() != values.len() {
        return Err(Error::SizeMismatch);
    }
    if indices.is_empty() || iterations == 0 {
        return Err(Error::InvalidArgument);
    }
    if let Some(e) = edge {
        if e.is_nan() || e <= 0.0 || e.is_infinite() {
            return Err(Error::InvalidArgument);
        }
    }
    if indices.iter().any(|&i| i as usize >= n) || values.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument);
    }
    need(out, n)?;
    let pyramid = pyramid_len(height, width);
    need(scratch, 2 * pyramid + 7 * n)?;
    let (sums, rest) = scratch.split_at_mut(pyramid);
    let (counts, rest) = rest.split_at_mut(pyramid);
    let (coarse, rest) = rest.split_at_mut(n);
    let (fine, rest) = rest.split_at_mut(n);
    let (weights, rest) = rest.split_at_mut(n);
    let (residual, rest) = rest.split_at_mut(n);
    let (direction, rest) = rest.split_at_mut(n);
    let (first, second) = rest.split_at_mut(n);
    let mut work = Work { weights, residual, direction, first, second: &mut second[..n] };

    // The pyramid of block sums, finest level first.
    let mut offsets = [0usize; 64];
    let mut shapes = [(0usize, 0usize); 64];
    let count = levels(height, width, |level, h, w| {
        shapes[level] = (h, w);
        if level + 1 < 64 {
            offsets[level + 1] = offsets[level] + h * w;
        }
    });
    sums[..n].fill(0.0);
    counts[..n].fill(0.0);
    for (&i, &v) in indices.iter().zip(values) {
        sums[i as usize] = v as f32;
        counts[i as usize] = 1.0;
    }
    for level in 1..count {
        let (fh, fw) = shapes[level - 1];
        let (h, w) = shapes[level];
        let (below, above) = sums.split_at_mut(offsets[level]);
        let (below_counts, above_counts) = counts.split_at_mut(offsets[level]);
        let (fine_sums, fine_counts) = (&below[offsets[level - 1]..], &below_counts[offsets[level - 1]..]);
        for r in 0..h {
            for c in 0..w {
                let (mut s, mut k) = (0.0f32, 0.0f32);
                for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    let (fr, fc) = (2 * r + dr, 2 * c + dc);
                    if fr < fh && fc < fw {
                        s += fine_sums[fr * fw + fc];
                        k += fine_counts[fr * fw + fc];
                    }
                }
                above[r * w + c] = s;
                above_counts[r * w + c] = k;
            }
        }
    }

    let edge = edge.map(|e| e as f32);
    let mut residual_norm = 0.0;
    let (mut previous, mut current) = (coarse, fine);
    for level in (0..count).rev() {
        let (h, w) = shapes[level];
        let m = h * w;
        let level_sums = &sums[offsets[level]..offsets[level] + m];
        let level_counts = &counts[offsets[level]..offsets[level] + m];
        if level + 1 == count {
            let (mut total, mut constrained) = (0.0f64, 0usize);
            for i in 0..m {
                if level_counts[i] > 0.0 {
                    total += (level_sums[i] / level_counts[i]) as f64;
                    constrained += 1;
                }
            }
            let mean = (total / constrained as f64) as f32;
            current[..m].fill(mean);
        } else {
            let (_, pw) = shapes[level + 1];
            for r in 0..h {
                for c in 0..w {
                    current[r * w + c] = previous[(r / 2) * pw + c / 2];
                }
            }
        }
        for i in 0..m {
            if level_counts[i] > 0.0 {
                current[i] = level_sums[i] / level_counts[i];
            }
        }
        match edge {
            Some(e) => curvature_weights(&current[..m], level_counts, h, w, e, work.weights),
            None => work.weights[..m].fill(1.0),
        }
        residual_norm = conjugate_gradient(&mut current[..m], level_counts, h, w, iterations, &mut work);
        core::mem::swap(&mut previous, &mut current);
    }
    // After the last swap the finest estimate is in `previous`.
    for (o, &z) in out[..n].iter_mut().zip(previous.iter()) {
        *o = z as f64;
    }
    for (&i, &v) in indices.iter().zip(values) {
        out[i as usize] = v;
    }
    Ok(FillEnd { levels: count, residual: residual_norm })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fill(height: usize, width: usize, indices: &[u32], values: &[f64], edge: Option<f64>) -> (Vec<f64>, FillEnd) {
        let mut scratch = vec![0.0f32; biharmonic_scratch_len(height, width).unwrap()];
        let mut out = vec![0.0; height * width];
        let end = biharmonic_fill(height, width, indices, values, 10, edge, &mut scratch, &mut out).unwrap();
        (out, end)
    }

    #[test]
    fn a_constant_is_reproduced_and_samples_are_kept() {
        let indices = [3u32, 50, 120, 200];
        let values = [0.4; 4];
        let (out, end) = fill(15, 16, &indices, &values, Some(0.01));
        assert!(out.iter().all(|&z| (z - 0.4).abs() < 1e-6));
        assert_eq!(end.levels, 2);
        let (out, _) = fill(15, 16, &indices, &[0.1, 0.2, 0.3, 0.4], None);
        for (&i, &v) in indices.iter().zip(&[0.1, 0.2, 0.3, 0.4]) {
            assert_eq!(out[i as usize], v);
        }
    }

    #[test]
    fn a_plane_is_reproduced_away_from_the_border() {
        let (h, w) = (60usize, 60usize);
        let plane = |i: usize| 0.2 + 0.003 * (i / w) as f64 + 0.002 * (i % w) as f64;
        let indices: Vec<u32> = (0..h * w).filter(|i| (i / w) % 3 == 0 && (i % w) % 3 == 0).map(|i| i as u32).collect();
        let values: Vec<f64> = indices.iter().map(|&i| plane(i as usize)).collect();
        let (out, _) = fill(h, w, &indices, &values, Some(0.01));
        for r in 10..h - 10 {
            for c in 10..w - 10 {
                assert!((out[r * w + c] - plane(r * w + c)).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn single_rows_and_pixels_are_filled() {
        let (out, _) = fill(1, 40, &[0, 39], &[0.0, 1.0], None);
        assert!(out.iter().all(|z| z.is_finite()));
        let (out, _) = fill(1, 1, &[0], &[0.5], None);
        assert_eq!(out, [0.5]);
    }

    #[test]
    fn bad_input_is_refused() {
        let mut scratch = vec![0.0f32; biharmonic_scratch_len(4, 4).unwrap()];
        let mut out = vec![0.0; 16];
        let call = |indices: &[u32], values: &[f64], iterations, edge, scratch: &mut [f32], out: &mut [f64]| {
            biharmonic_fill(4, 4, indices, values, iterations, edge, scratch, out)
        };
        assert_eq!(call(&[16], &[0.1], 10, None, &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(call(&[1], &[f64::NAN], 10, None, &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(call(&[1], &[0.1, 0.2], 10, None, &mut scratch, &mut out), Err(Error::SizeMismatch));
        assert_eq!(call(&[], &[], 10, None, &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(call(&[1], &[0.1], 0, None, &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(call(&[1], &[0.1], 10, Some(0.0), &mut scratch, &mut out), Err(Error::InvalidArgument));
        assert_eq!(call(&[1], &[0.1], 10, None, &mut scratch[..3], &mut out), Err(Error::BufferTooShort));
        assert_eq!(call(&[1], &[0.1], 10, None, &mut scratch, &mut out[..3]), Err(Error::BufferTooShort));
        assert_eq!(biharmonic_scratch_len(0, 4), Err(Error::InvalidSize));
    }
}
