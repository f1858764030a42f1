//! The harmonic fill solved to convergence: conjugate gradient preconditioned by an aggregation
//! multigrid V-cycle.
//!
//! The algorithm of `sparsescan.reconstruct.multigrid` (its numpy reference; results agree to
//! about 1e-9 at convergence, not bit for bit: sums run in another order, the coarsest level is
//! solved by a Cholesky factor instead of an explicit inverse, Gauss-Seidel writes the new value
//! `(rhs + sum w e_j) / degree` instead of adding `(rhs - K e) / degree`, and the prolongation
//! is not masked, since the sweeps after it set the inactive pixels to 0 anyway). The harmonic
//! interpolant through the samples minimises `sum over 4-neighbour edges (z_i - z_j)^2` with `z`
//! fixed at the samples; on the free pixels that is `K z = b`, `(K u)_i = d_i u_i + sum_{j ~ i,
//! free} (u_i - u_j)`, `b_i = sum_{j ~ i, sampled} y_j`, `d_i` the count of sampled neighbours.
//! CG on it is preconditioned by one V-cycle of a hierarchy of operators of the same form (edge
//! weights along x and y, a diagonal, active pixels), each the Galerkin product `P^T K P` of the
//! finer one under the 2 x 2 aggregation `P`; red-black Gauss-Seidel (red then black before the
//! coarse correction, black then red after it, so that the V-cycle is symmetric); the coarse
//! correction scaled by [`OVER_CORRECTION`]; coarsening stops at [`COARSEST_UNKNOWNS`] active
//! pixels, which are solved directly by a Cholesky factor (K is symmetric positive definite).
//!
//! Scratch (all f64, [`harmonic_scratch_len`]): for every level down to 1 x 1 (the levels a
//! pattern uses are a prefix; which depends on the pattern, so all are reserved), eight
//! level-sized arrays: `wx` (the edge to the right neighbour, 0 in the last column), `wy` (the
//! edge to the pixel below, 0 in the last row), the diagonal `d`, the reciprocal of K's diagonal
//! (0 on inactive pixels, so that smoothing sets them to 0 without a branch), the active flags as
//! 0.0 / 1.0, and the V-cycle's right-hand side, error and work vector (see `level.rs`); then the CG search direction (image-sized) and the coarsest level's dense matrix
//! and solve vector (`COARSEST_UNKNOWNS`^2 and `COARSEST_UNKNOWNS` values). The kernel writes
//! every value before it reads it, so the scratch need not be zeroed.

mod coarsest;
mod level;

use crate::{check_iterations, need, pixel_count, Error, Result};
use coarsest::{factor_coarsest, solve_coarsest};
use level::{
    apply, apply_dot, coarsen, correct_and_smooth, fine_level, level_view, set_inverse_degrees, smooth_and_restrict, Level,
};

/// Coarsen while a level has more active pixels than this; the coarsest is solved directly.
/// Coarsening goes on when a side has reached 1 (the reference does too), so that the dense
/// matrix of a thin image stays this small.
pub const COARSEST_UNKNOWNS: usize = 256;
/// Gauss-Seidel sweeps (red and black each) before and after each coarse correction, as in the
/// reference; fixed: the V-cycle's fused row passes (`level.rs`) do one of each.
pub const SMOOTHING_SWEEPS: usize = 1;
/// The coarse correction's scale: a piecewise-constant prolongation underestimates smooth errors
/// (the reference's `OVER_CORRECTION`, whose comment has the step counts).
pub const OVER_CORRECTION: f64 = 1.8;

const ARRAYS_PER_LEVEL: usize = 8;
/// Levels reserved at most: a side of at most 2^32 - 1 pixels halves to 1 in 32 steps.
const MAX_LEVELS: usize = 40;
const DENSE_LEN: usize = COARSEST_UNKNOWNS * COARSEST_UNKNOWNS;

/// Where each level's arrays lie in the scratch, finest first, down to 1 x 1.
struct Layout {
    levels: usize,
    dims: [(usize, usize); MAX_LEVELS],
    /// Start of each level's block (8 arrays); `offsets[levels]` is the end of the last.
    offsets: [usize; MAX_LEVELS + 1],
    /// Scratch length: the level blocks, the CG direction, the dense matrix and its vector.
    total: usize,
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn layout(height: usize, width: usize) -> Result<Layout> {
    let n = pixel_count(height, width)?;
    let mut layout = Layout { levels: 0, dims: [(0, 0); MAX_LEVELS], offsets: [0; MAX_LEVELS + 1], total: 0 };
    let (mut h, mut w, mut offset) = (height, width, 0usize);
    loop {
        if layout.levels == MAX_LEVELS {
            return Err(Error::InvalidSize);
        }
        layout.dims[layout.levels] = (h, w);
        layout.offsets[layout.levels] = offset;
        // h * w <= n, which pixel_count bounded; the running sum is checked.
        offset = (h * w).checked_mul(ARRAYS_PER_LEVEL).and_then(|len| offset.checked_add(len)).ok_or(Error::InvalidSize)?;
        layout.levels += 1;
        if h == 1 && w == 1 {
            break;
        }
        h = h.div_ceil(2);
        w = w.div_ceil(2);
    }
    layout.offsets[layout.levels] = offset;
    layout.total = offset
        .checked_add(n)
        .and_then(|len| len.checked_add(DENSE_LEN + COARSEST_UNKNOWNS))
        .ok_or(Error::InvalidSize)?;
    Ok(layout)
}

/// f64 elements of scratch [`harmonic_fill`] needs for a `height` x `width` image (about 11 per
/// pixel); [`Error::InvalidSize`] for a zero side, too many pixels, or a length that overflows.
pub fn harmonic_scratch_len(height: usize, width: usize) -> Result<usize> {
    Ok(layout(height, width)?.total)
}

/// What a fill reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicEnd {
    /// Conjugate-gradient steps taken (0 when the start already met the tolerance).
    pub iterations: u32,
    /// The final residual norm over that of `b` (the sampled neighbours' sums).
    pub relative_residual: f64,
    /// Multigrid levels built (1: the image itself was solved directly).
    pub levels: usize,
}

/// Level `l` of the level blocks `levels` (the scratch's first `layout.offsets[layout.levels]`).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn single<'a>(levels: &'a mut [f64], layout: &Layout, l: usize) -> Level<'a> {
    level_view(&mut levels[layout.offsets[l]..layout.offsets[l + 1]], layout.dims[l])
}

/// Levels `l` and `l + 1`, both mutable.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn pair<'a>(levels: &'a mut [f64], layout: &Layout, l: usize) -> (Level<'a>, Level<'a>) {
    let region = &mut levels[layout.offsets[l]..layout.offsets[l + 2]];
    let (fine, coarse) = region.split_at_mut(layout.offsets[l + 1] - layout.offsets[l]);
    (level_view(fine, layout.dims[l]), level_view(coarse, layout.dims[l + 1]))
}

/// One V-cycle over the first `used` levels: level 0's `error` = M^-1 (level 0's `rhs`).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn v_cycle(levels: &mut [f64], layout: &Layout, used: usize, factor: &[f64], vector: &mut [f64], count: usize) {
    for l in 0..used - 1 {
        let (mut fine, mut coarse) = pair(levels, layout, l);
        smooth_and_restrict(&mut fine, &mut coarse);
    }
    solve_coarsest(&mut single(levels, layout, used - 1), factor, vector, count);
    for l in (0..used - 1).rev() {
        let (mut fine, coarse) = pair(levels, layout, l);
        correct_and_smooth(&coarse, &mut fine, OVER_CORRECTION);
    }
}

/// Dot product with four partial sums (one chain of dependent adds would bound it).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 4];
    let (a_chunks, b_chunks) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a_chunks.remainder().iter().zip(b_chunks.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in a_chunks.zip(b_chunks) {
        for k in 0..4 {
            lanes[k] += x[k] * y[k];
        }
    }
    lanes.iter().sum::<f64>() + tail
}

/// `z += step * p` and `r -= step * K p` in one pass; returns the new `r . r`.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn step_along(z: &mut [f64], p: &[f64], r: &mut [f64], product: &[f64], step: f64) -> f64 {
    let mut lanes = [0.0f64; 4];
    let mut tail = 0.0;
    let (z_chunks, r_chunks) = (z.chunks_exact_mut(4), r.chunks_exact_mut(4));
    let (p_chunks, k_chunks) = (p.chunks_exact(4), product.chunks_exact(4));
    let (p_tail, k_tail) = (p_chunks.remainder(), k_chunks.remainder());
    for (((z4, r4), p4), k4) in z_chunks.zip(r_chunks).zip(p_chunks).zip(k_chunks) {
        for k in 0..4 {
            z4[k] += step * p4[k];
            r4[k] -= step * k4[k];
            lanes[k] += r4[k] * r4[k];
        }
    }
    let done = z.len() - p_tail.len();
    for (((z1, r1), &p1), &k1) in z[done..].iter_mut().zip(&mut r[done..]).zip(p_tail).zip(k_tail) {
        *z1 += step * p1;
        *r1 -= step * k1;
        tail += *r1 * *r1;
    }
    lanes.iter().sum::<f64>() + tail
}

/// Level 0 from the samples marked in `out`, coarsened until at most [`COARSEST_UNKNOWNS`]
/// pixels are active, and the coarsest level's factor in `dense`: returns (levels used, the
/// coarsest level's active pixel count).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn build_hierarchy(levels: &mut [f64], layout: &Layout, out: &[f64], dense: &mut [f64]) -> Result<(usize, usize)> {
    let mut active = fine_level(&mut single(levels, layout, 0), out);
    let mut used = 1;
    // The 1 x 1 level has at most one active pixel, so this stops within the reserved levels.
    while active > COARSEST_UNKNOWNS {
        let (fine, mut coarse) = pair(levels, layout, used - 1);
        active = coarsen(&fine, &mut coarse);
        used += 1;
    }
    for l in 0..used {
        set_inverse_degrees(&mut single(levels, layout, l));
    }
    let count = factor_coarsest(&mut single(levels, layout, used - 1), dense)?;
    Ok((used, count))
}

/// The harmonic interpolant through `values` at the distinct flat `indices` of a `height` x
/// `width` image into `out` (f64, samples exact), by CG preconditioned by one V-cycle, from
/// `start` (an image-sized guess, used on the free pixels; None: the mean of the values) until
/// the residual norm falls to `tolerance` times that of b, or after `max_iterations` steps
/// (1 to [`crate::MAX_ITERATIONS`]). `scratch` holds [`harmonic_scratch_len`] values.
///
/// Refused: a bad size ([`Error::InvalidSize`]); `indices` and `values` of different lengths or
/// a `start` not `height * width` long ([`Error::SizeMismatch`]); no sample, an index out of
/// the image or repeated, a value or start value not finite, a tolerance not finite and > 0
/// ([`Error::InvalidArgument`]); `max_iterations` 0 or too large ([`Error::InvalidIterations`]);
/// short buffers ([`Error::BufferTooShort`]). On an error `out` may be partly written.
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn harmonic_fill(
    height: usize,
    width: usize,
    indices: &[u32],
    values: &[f64],
    start: Option<&[f64]>,
    tolerance: f64,
    max_iterations: u32,
    scratch: &mut [f64],
    out: &mut [f64],
) -> Result<HarmonicEnd> {
    let layout = layout(height, width)?;
    let n = height * width;
    if indices.len() != values.len() || start.is_some_and(|s| s.len() != n) {
        return Err(Error::SizeMismatch);
    }
    check_iterations(max_iterations)?;
    let bad_start = start.is_some_and(|s| s.iter().any(|v| !v.is_finite()));
    if indices.is_empty() || !(tolerance > 0.0 && tolerance.is_finite()) || bad_start {
        return Err(Error::InvalidArgument);
    }
    if indices.iter().any(|&i| i as usize >= n) || values.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument);
    }
    need(out, n)?;
    need(scratch, layout.total)?;
    let out = &mut out[..n];
    // NaN marks a free pixel; a finite value found where a sample goes is a repeated index.
    out.fill(f64::NAN);
    for (&i, &v) in indices.iter().zip(values) {
        if !out[i as usize].is_nan() {
            return Err(Error::InvalidArgument);
        }
        out[i as usize] = v;
    }
    let (levels, rest) = scratch.split_at_mut(layout.offsets[layout.levels]);
    let (direction, rest) = rest.split_at_mut(n);
    let (dense, rest) = rest.split_at_mut(DENSE_LEN);
    let vector = &mut rest[..COARSEST_UNKNOWNS];

    let (used, count) = build_hierarchy(levels, &layout, out, dense)?;

    let mean = values.iter().sum::<f64>() / values.len() as f64;
    for (i, z) in out.iter_mut().enumerate() {
        if z.is_nan() {
            *z = start.map_or(mean, |s| s[i]);
        }
    }
    // K ignores the sampled pixels (no edge, no diagonal there), so K out = K (free part).
    let mut level = single(levels, &layout, 0);
    let scale = match libm::sqrt(dot(level.rhs, level.rhs)) {
        norm if norm > 0.0 => norm,
        _ => 1.0,
    };
    apply(height, width, level.wx, level.wy, level.diagonal, out, level.work);
    for (r, &k) in level.rhs.iter_mut().zip(level.work.iter()) {
        *r -= k;
    }
    let mut relative = libm::sqrt(dot(level.rhs, level.rhs)) / scale;
    let mut iterations = 0;
    if relative > tolerance {
        v_cycle(levels, &layout, used, dense, vector, count);
        level = single(levels, &layout, 0);
        direction.copy_from_slice(level.error);
        let mut rz = dot(level.rhs, level.error);
        while iterations < max_iterations {
            iterations += 1;
            let curvature = apply_dot(height, width, level.wx, level.wy, level.diagonal, direction, level.work);
            // K is positive definite: only a zero direction (an exact solve) has no curvature.
            if !(curvature > 0.0 && curvature.is_finite()) {
                break;
            }
            let step = rz / curvature;
            relative = libm::sqrt(step_along(out, direction, level.rhs, level.work, step)) / scale;
            if relative <= tolerance {
                break;
            }
            v_cycle(levels, &layout, used, dense, vector, count);
            level = single(levels, &layout, 0);
            let rz_next = dot(level.rhs, level.error);
            let ratio = rz_next / rz;
            for (d, &e) in direction.iter_mut().zip(level.error.iter()) {
                *d = *d * ratio + e;
            }
            rz = rz_next;
        }
    }
    // The samples are exact measurements: bit for bit (adding 0 would turn -0.0 into 0.0).
    for (&i, &v) in indices.iter().zip(values) {
        out[i as usize] = v;
    }
    Ok(HarmonicEnd { iterations, relative_residual: relative, levels: used })
}

#[cfg(test)]
mod tests;
