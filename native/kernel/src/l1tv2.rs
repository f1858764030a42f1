//! One iteration of the L1-TV2 primal-dual solver (`sparsescan.reconstruct.l1_tv2`, Chambolle and
//! Pock with the primal step first), in binary32, operation for operation as the numpy reference
//! `L1TV2Solver.step`, so that both give the same iterates bit for bit:
//!
//! ```text
//! z'  = P_C(z - tau K^T p)            P_C clips each sample pixel to [low, high]
//! p'  = clip(p + sigma (2 K z' - K z), -1, 1)   per part of K (vertical, horizontal, mixed)
//! ```
//!
//! K stacks the vertical and horizontal `[1 -2 1]` differences of the (H, W) image, shapes
//! (H - 2, W) and (H, W - 2), and for the "L1-diag" variant the mixed term
//! `-1/2 Bv Bh z` with `B = [-1 0 1]`, shape (H - 2, W - 2). The numpy reference makes about
//! thirty passes over the image per iteration, one per array operation, and keeps K z and K^T p
//! between iterations; here the iteration is one pass down the rows that keeps neither: row r of
//! K^T p is formed from the dual's rows r - 2 .. r before any of them is updated, row r of z'
//! from it, and the dual's rows r - 2 (vertical, mixed) and r (horizontal) are updated once the
//! rows of z and z' they span are at hand, K z recomputed from z (the same expression on the same
//! numbers as the K z' the reference kept from the previous iteration, so the same bits). Only z
//! and the dual cross memory, once each way, and each row's terms are summed in one loop: at
//! 1216 x 352, 1.45-1.64x faster than the four passes over eight arrays that ran before
//! (`python benchmarks/bench_completion.py --iteration`). The two reductions the reference records per
//! iteration (the L1 norm of K z' and the relative change of z, returned here as its two sums of
//! squares) are summed in another order than there, so they agree to rounding, not bit for bit.

use crate::{Error, Result, MAX_PIXELS};

/// The dual p: vertical (H - 2) x W, horizontal H x (W - 2) and, for the "L1-diag" variant,
/// mixed (H - 2) x (W - 2), each row-major.
pub struct Parts<'a> {
    /// Paired with the vertical second difference `z[r] - 2 z[r + 1] + z[r + 2]`.
    pub vertical: &'a mut [f32],
    /// Paired with the horizontal second difference, along each row.
    pub horizontal: &'a mut [f32],
    /// Paired with the mixed term, present for "L1-diag".
    pub mixed: Option<&'a mut [f32]>,
}

/// What one iteration reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// `||K z'||_1`: each row's part summed in binary32 lanes, the rows in binary64.
    pub objective: f64,
    /// `||z' - z||^2`, summed in binary64 (the relative change is `sqrt(this / norm_squared)`;
    /// the crate has no square root without `std`).
    pub change_squared: f64,
    /// `||z'||^2`, summed in binary64.
    pub norm_squared: f64,
}

/// The sample constraints: flat pixel indices, in increasing order (a repeated index is clipped
/// by each of its bounds in turn), and the bounds each is clipped to.
pub struct Constraints<'a> {
    /// Flat indices `row * W + col`, each below H * W, non-decreasing.
    pub indices: &'a [u32],
    /// Lower bounds, one per index.
    pub low: &'a [f32],
    /// Upper bounds, one per index (`low <= high`).
    pub high: &'a [f32],
}

/// Rows of W values [`pdhg_step`] needs as scratch: three rows of z' (the window the vertical
/// and mixed parts span), one row each of K z' and K z, one for the adjoint's mixed term and
/// one of zeros.
pub const SCRATCH_ROWS: usize = 7;

/// One iteration, in place: `z` (H x W) becomes z', `dual` p'. `scratch` holds at least
/// [`SCRATCH_ROWS`] x W values (its contents on entry do not matter). `sigma` and `tau` are the
/// dual and primal steps.
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn pdhg_step(
    height: usize,
    width: usize,
    z: &mut [f32],
    dual: Parts<'_>,
    constraints: &Constraints<'_>,
    scratch: &mut [f32],
    sigma: f32,
    tau: f32,
) -> Result<StepRecord> {
    check_shapes(height, width, z, &dual, constraints, scratch)?;
    let inner = width - 2;
    let (window, rest) = scratch.split_at_mut(3 * width);
    let (news, rest) = rest.split_at_mut(width);
    let (olds, rest) = rest.split_at_mut(width);
    let (across, zeros) = rest.split_at_mut(width);
    let across = &mut across[..inner];
    let zeros = &mut zeros[..width];
    zeros.fill(0.0);
    let zeros: &[f32] = zeros;
    let Parts { vertical: p_vertical, horizontal: p_horizontal, mut mixed } = dual;
    let (mut change, mut norm, mut objective) = (Lanes::default(), Lanes::default(), Lanes::default());
    let mut next_constraint = 0;
    for r in 0..height {
        let slot = r % 3;
        {
            // Row r of z' = P_C(K^T p * -tau + z), the dual's rows r - 2 .. r not yet updated.
            let line = &mut window[slot * width..][..width];
            adjoint_row(r, height, width, p_vertical, p_horizontal, mixed.as_deref(), line, across, zeros);
            let old = row(z, r, width);
            primal_row(line, old, -tau);
            let row_end = (r + 1) * width;
            while next_constraint < constraints.indices.len() && (constraints.indices[next_constraint] as usize) < row_end {
                let at = constraints.indices[next_constraint] as usize - r * width;
                line[at] = line[at].max(constraints.low[next_constraint]).min(constraints.high[next_constraint]);
                next_constraint += 1;
            }
            change.add(sum_squared_differences(line, old));
            norm.add(sum_squares(line));
        }
        let line = &window[slot * width..][..width];
        // The horizontal part's row r: K z from z's row r, K z' from z''s, then the dual step.
        horizontal_row(row(z, r, width), &mut olds[..inner]);
        horizontal_row(line, &mut news[..inner]);
        objective.add(dual_row(&olds[..inner], &mut p_horizontal[r * inner..][..inner], &news[..inner], sigma));
        if r < 2 {
            continue;
        }
        // The vertical and mixed parts' row r - 2, spanning rows r - 2 .. r of z and of z'.
        let top = r - 2;
        let new_rows = [(top % 3) * width, ((top + 1) % 3) * width, slot * width].map(|at| &window[at..][..width]);
        let old_rows = [row(z, top, width), row(z, top + 1, width), row(z, r, width)];
        vertical_row(old_rows, olds);
        vertical_row(new_rows, news);
        objective.add(dual_row(olds, &mut p_vertical[top * width..][..width], news, sigma));
        if let Some(p_mixed) = mixed.as_deref_mut() {
            mixed_row(old_rows, &mut olds[..inner]);
            mixed_row(new_rows, &mut news[..inner]);
            objective.add(dual_row(&olds[..inner], &mut p_mixed[top * inner..][..inner], &news[..inner], sigma));
        }
        // z's row r - 2 is spanned by no part's row still to come: z' replaces it.
        z[top * width..][..width].copy_from_slice(new_rows[0]);
    }
    for r in height - 2..height {
        z[r * width..][..width].copy_from_slice(&window[(r % 3) * width..][..width]);
    }
    Ok(StepRecord { objective: objective.sum(), change_squared: change.sum(), norm_squared: norm.sum() })
}

// The row loops below are kept out of line (`inline(never)`): inlined into the iteration's one
// loop they were left scalar (the slices' distinctness lost), out of line they vectorise; a row
// is long enough (W values) that the call costs nothing.

/// The primal step before the clip, as the reference computes it: `(K^T p * -tau) + z`.
#[inline(never)]
fn primal_row(line: &mut [f32], old: &[f32], minus_tau: f32) {
    for (new, &old) in line.iter_mut().zip(old) {
        *new = *new * minus_tau + old;
    }
}

/// The vertical second difference of three rows, as the reference writes it: `(top + bottom) - middle - middle`.
#[inline(never)]
fn vertical_row([top, middle, bottom]: [&[f32]; 3], out: &mut [f32]) {
    for (((out, &t), &m), &b) in out.iter_mut().zip(top).zip(middle).zip(bottom) {
        *out = (t + b) - m - m;
    }
}

/// The horizontal second difference along a row: `(left + right) - centre - centre`.
#[inline(never)]
fn horizontal_row(line: &[f32], out: &mut [f32]) {
    let inner = line.len() - 2;
    for (((out, &left), &centre), &right) in out.iter_mut().zip(&line[..inner]).zip(&line[1..inner + 1]).zip(&line[2..]) {
        *out = (left + right) - centre - centre;
    }
}

/// The mixed term of rows r .. r + 2: with `across[c] = z[c + 2] - z[c]`,
/// `(across[r] - across[r + 2]) * 0.5`.
#[inline(never)]
fn mixed_row([top, _, bottom]: [&[f32]; 3], out: &mut [f32]) {
    let inner = top.len() - 2;
    let pairs = top[2..].iter().zip(&top[..inner]).zip(bottom[2..].iter().zip(&bottom[..inner]));
    for (out, ((&tr, &tl), (&br, &bl))) in out.iter_mut().zip(pairs) {
        *out = ((tr - tl) - (br - bl)) * 0.5;
    }
}

/// The dual step over one row of a part, `olds` the row of K z, `news` of K z', as the reference
/// computes it: `t = ((-Kz + Kz') + Kz') * sigma; p = clip(p + t, -1, 1)` (for finite numbers
/// `clamp` is numpy's clip); returns the row's |K z'| summed in lanes (as [`lane_sums`]).
#[inline(never)]
fn dual_row(olds: &[f32], duals: &mut [f32], news: &[f32], sigma: f32) -> [f32; LANES] {
    let step = |p: &mut f32, old: f32, new: f32| *p = (*p + ((-old + new) + new) * sigma).clamp(-1.0, 1.0);
    let mut sums = [0.0f32; LANES];
    let (mut old_blocks, mut dual_blocks, mut new_blocks) =
        (olds.chunks_exact(LANES), duals.chunks_exact_mut(LANES), news.chunks_exact(LANES));
    for ((olds, duals), news) in (&mut old_blocks).zip(&mut dual_blocks).zip(&mut new_blocks) {
        for lane in 0..LANES {
            step(&mut duals[lane], olds[lane], news[lane]);
            sums[lane] += news[lane].abs();
        }
    }
    let rest = dual_blocks.into_remainder().iter_mut().zip(old_blocks.remainder()).zip(new_blocks.remainder());
    for (sum, ((p, &old), &new)) in sums.iter_mut().zip(rest) {
        step(p, old, new);
        *sum += new.abs();
    }
    sums
}

/// A row's sum of `term(a, b)` over its values, in `LANES` binary32 lanes (at most W / LANES
/// terms each, about 1e-6 relative): one running sum would be a chain of dependent additions,
/// and binary64 ones would halve the vector width.
#[inline(always)]
fn lane_sums(a: &[f32], b: &[f32], term: impl Fn(f32, f32) -> f32) -> [f32; LANES] {
    let mut sums = [0.0f32; LANES];
    let (mut a_blocks, mut b_blocks) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    for (a, b) in (&mut a_blocks).zip(&mut b_blocks) {
        for lane in 0..LANES {
            sums[lane] += term(a[lane], b[lane]);
        }
    }
    for ((sum, &a), &b) in sums.iter_mut().zip(a_blocks.remainder()).zip(b_blocks.remainder()) {
        *sum += term(a, b);
    }
    sums
}

#[inline(never)]
fn sum_squares(values: &[f32]) -> [f32; LANES] {
    lane_sums(values, values, |v, _| v * v)
}

#[inline(never)]
fn sum_squared_differences(news: &[f32], olds: &[f32]) -> [f32; LANES] {
    lane_sums(news, olds, |new, old| (new - old) * (new - old))
}

const LANES: usize = 8;

/// Eight running binary64 sums of the rows' binary32 lane sums, added up at the end.
#[derive(Default)]
struct Lanes([f64; LANES]);

impl Lanes {
    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn add(&mut self, sums: [f32; LANES]) {
        for (total, sum) in self.0.iter_mut().zip(sums) {
            *total += f64::from(sum);
        }
    }

    #[cfg_attr(feature = "inline-stages", inline(always))]
    fn sum(&self) -> f64 {
        self.0.iter().sum()
    }
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn row(z: &[f32], r: usize, width: usize) -> &[f32] {
    &z[r * width..][..width]
}

/// Row r of K^T p into `line`, each pixel's terms added in the reference's order: the vertical
/// part's `+p[r], -p[r-1], -p[r-1], +p[r-2]`, then the horizontal part's
/// `+p[c], -p[c-1], -p[c-1], +p[c-2]`, then the mixed part's `+across[c-2] - across[c]`, with
/// `across[r] = 0.5 p[r] - 0.5 p[r-2]` (formed in `across`, W - 2 values), each where present.
/// It reads the parts' rows r - 2 .. r only. A vertical row that is not there is read as
/// `zeros` (W zeros): the sum starts at +0, so it is never -0 (a rounded sum is -0 only from
/// -0), and x + 0 = x - 0 = x for every other x, the same bits as leaving the term out.
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
fn adjoint_row(r: usize, height: usize, width: usize, vertical: &[f32], horizontal: &[f32], mixed: Option<&[f32]>,
               line: &mut [f32], across: &mut [f32], zeros: &[f32]) {
    let inner = width - 2;
    let vertical_rows = [
        if r < height - 2 { row(vertical, r, width) } else { zeros },
        if r >= 1 && r < height - 1 { row(vertical, r - 1, width) } else { zeros },
        if r >= 2 { row(vertical, r - 2, width) } else { zeros },
    ];
    let h = &horizontal[r * inner..][..inner];
    let across = mixed.map(|mixed| {
        let current = (r < height - 2).then(|| &mixed[r * inner..][..inner]);
        let previous = (r >= 2).then(|| &mixed[(r - 2) * inner..][..inner]);
        across_row(current, previous, across);
        &*across
    });
    // The columns where a horizontal or mixed term is missing, one by one; the rest in one loop.
    for c in [0, 1, width - 2, width - 1] {
        let [v0, v1, v2] = vertical_rows.map(|v| v[c]);
        let mut sum = ((0.0f32 + v0) - v1 - v1) + v2;
        if c < inner {
            sum += h[c];
        }
        if c >= 1 && c < width - 1 {
            sum -= h[c - 1];
            sum -= h[c - 1];
        }
        if c >= 2 {
            sum += h[c - 2];
        }
        if let Some(across) = across {
            if c >= 2 {
                sum += across[c - 2];
            }
            if c < inner {
                sum -= across[c];
            }
        }
        line[c] = sum;
    }
    if width > 4 {
        let vertical_inner = vertical_rows.map(|v| &v[2..width - 2]);
        adjoint_interior(&mut line[2..width - 2], vertical_inner, [&h[2..], &h[1..], h], across);
    }
}

/// Columns 2 .. W - 2 of a row of K^T p, where every term is present: `vertical` its rows r,
/// r - 1, r - 2, `horizontal` the row shifted so that `[0][i]`, `[1][i]`, `[2][i]` are columns
/// c, c - 1, c - 2 of column c = i + 2.
#[inline(never)]
fn adjoint_interior(line: &mut [f32], vertical: [&[f32]; 3], horizontal: [&[f32]; 3], across: Option<&[f32]>) {
    let n = line.len();
    let [v0, v1, v2] = vertical.map(|v| &v[..n]);
    let [h0, h1, h2] = horizontal.map(|h| &h[..n]);
    match across {
        Some(across) => {
            let (before, after) = (&across[..n], &across[2..][..n]);
            for i in 0..n {
                let sum = ((((0.0f32 + v0[i]) - v1[i] - v1[i]) + v2[i] + h0[i]) - h1[i] - h1[i]) + h2[i];
                line[i] = (sum + before[i]) - after[i];
            }
        }
        None => {
            for i in 0..n {
                line[i] = ((((0.0f32 + v0[i]) - v1[i] - v1[i]) + v2[i] + h0[i]) - h1[i] - h1[i]) + h2[i];
            }
        }
    }
}

#[inline(never)]
fn across_row(current: Option<&[f32]>, previous: Option<&[f32]>, across: &mut [f32]) {
    match (current, previous) {
        (Some(m), Some(q)) => {
            for ((out, &a), &b) in across.iter_mut().zip(m).zip(q) {
                *out = (0.0f32 + 0.5 * a) - 0.5 * b;
            }
        }
        (Some(m), None) => {
            for (out, &a) in across.iter_mut().zip(m) {
                *out = 0.0f32 + 0.5 * a;
            }
        }
        (None, Some(q)) => {
            for (out, &b) in across.iter_mut().zip(q) {
                *out = 0.0f32 - 0.5 * b;
            }
        }
        (None, None) => across.fill(0.0),
    }
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn check_shapes(
    height: usize,
    width: usize,
    z: &[f32],
    dual: &Parts<'_>,
    constraints: &Constraints<'_>,
    scratch: &[f32],
) -> Result<()> {
    if height < 3 || width < 3 {
        return Err(Error::InvalidSize);
    }
    let pixels = height.checked_mul(width).filter(|&n| n <= MAX_PIXELS).ok_or(Error::InvalidSize)?;
    let (vertical, horizontal, mixed) = ((height - 2) * width, height * (width - 2), (height - 2) * (width - 2));
    let parts_fit = dual.vertical.len() == vertical
        && dual.horizontal.len() == horizontal
        && dual.mixed.as_ref().map_or(true, |m| m.len() == mixed);
    if z.len() != pixels || !parts_fit || scratch.len() < SCRATCH_ROWS * width {
        return Err(Error::InvalidSize);
    }
    let n = constraints.indices.len();
    if constraints.low.len() != n || constraints.high.len() != n {
        return Err(Error::InvalidSize);
    }
    let increasing = constraints.indices.windows(2).all(|pair| pair[0] <= pair[1]);
    if !increasing || constraints.indices.last().is_some_and(|&i| i as usize >= pixels) {
        return Err(Error::InvalidArgument);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// K z by the definition, for the adjoint test.
    fn forward(height: usize, width: usize, z: &[f32], diag: bool) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let at = |r: usize, c: usize| z[r * width + c];
        let mut v = Vec::new();
        for r in 0..height - 2 {
            for c in 0..width {
                v.push(at(r, c) - 2.0 * at(r + 1, c) + at(r + 2, c));
            }
        }
        let mut h = Vec::new();
        for r in 0..height {
            for c in 0..width - 2 {
                h.push(at(r, c) - 2.0 * at(r, c + 1) + at(r, c + 2));
            }
        }
        let mut m = Vec::new();
        if diag {
            for r in 0..height - 2 {
                for c in 0..width - 2 {
                    m.push(-0.5 * ((at(r + 2, c + 2) - at(r + 2, c)) - (at(r, c + 2) - at(r, c))));
                }
            }
        }
        (v, h, m)
    }

    fn adjoint(height: usize, width: usize, v: &[f32], h: &[f32], m: Option<&[f32]>) -> Vec<f32> {
        let (mut out, mut across, zeros) = (vec![0.0f32; height * width], vec![0.0f32; width - 2], vec![0.0f32; width]);
        for (r, line) in out.chunks_mut(width).enumerate() {
            adjoint_row(r, height, width, v, h, m, line, &mut across, &zeros);
        }
        out
    }

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32) / ((1u64 << 24) as f32) - 0.5
    }

    #[test]
    fn the_adjoint_is_the_transpose_of_the_forward_operator() {
        for &(height, width, diag) in &[(3, 3, false), (5, 7, true), (9, 4, true), (6, 6, false)] {
            let mut seed = (height * 31 + width) as u64;
            let z: Vec<f32> = (0..height * width).map(|_| lcg(&mut seed)).collect();
            let v: Vec<f32> = (0..(height - 2) * width).map(|_| lcg(&mut seed)).collect();
            let h: Vec<f32> = (0..height * (width - 2)).map(|_| lcg(&mut seed)).collect();
            let m: Vec<f32> = (0..(height - 2) * (width - 2)).map(|_| lcg(&mut seed)).collect();
            let (kv, kh, km) = forward(height, width, &z, diag);
            let out = adjoint(height, width, &v, &h, diag.then_some(&m[..]));
            let dot = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(&x, &y)| f64::from(x) * f64::from(y)).sum::<f64>();
            let lhs = dot(&kv, &v) + dot(&kh, &h) + if diag { dot(&km, &m) } else { 0.0 };
            let rhs = dot(&z, &out);
            assert!((lhs - rhs).abs() <= 1e-5 * (1.0 + lhs.abs()), "{height}x{width}: {lhs} vs {rhs}");
        }
    }

    /// The iteration as whole-image passes, in the reference's order of operations (K z and
    /// K^T p formed over the whole image, as numpy forms them).
    fn whole_image_step(height: usize, width: usize, z: &mut Vec<f32>, dual: &mut [Vec<f32>], constraints: &Constraints<'_>,
                        sigma: f32, tau: f32) {
        let diag = dual.len() == 3;
        let parts = |z: &[f32]| {
            let (inner, mut v, mut h, mut m) = (width - 2, Vec::new(), Vec::new(), Vec::new());
            let mut out = vec![0.0f32; width];
            for r in 0..height - 2 {
                vertical_row([row(z, r, width), row(z, r + 1, width), row(z, r + 2, width)], &mut out);
                v.extend_from_slice(&out);
                if diag {
                    mixed_row([row(z, r, width), row(z, r + 1, width), row(z, r + 2, width)], &mut out[..inner]);
                    m.extend_from_slice(&out[..inner]);
                }
            }
            for r in 0..height {
                horizontal_row(row(z, r, width), &mut out[..inner]);
                h.extend_from_slice(&out[..inner]);
            }
            if diag { vec![v, h, m] } else { vec![v, h] }
        };
        let old = parts(z);
        let ktp = adjoint(height, width, &dual[0], &dual[1], dual.get(2).map(|m| &m[..]));
        let mut next: Vec<f32> = ktp.iter().zip(z.iter()).map(|(&k, &z)| k * -tau + z).collect();
        for ((&i, &low), &high) in constraints.indices.iter().zip(constraints.low).zip(constraints.high) {
            next[i as usize] = next[i as usize].max(low).min(high);
        }
        let new = parts(&next);
        for ((p, old), new) in dual.iter_mut().zip(&old).zip(&new) {
            for ((p, &old), &new) in p.iter_mut().zip(old).zip(new) {
                *p = (*p + ((-old + new) + new) * sigma).clamp(-1.0, 1.0);
            }
        }
        *z = next;
    }

    #[test]
    fn the_one_pass_iteration_is_the_whole_image_one_bit_for_bit() {
        for &(height, width, diag) in &[(3, 3, true), (4, 9, false), (7, 5, true), (12, 19, true), (5, 33, false)] {
            let mut seed = (height * 97 + width) as u64;
            let indices: Vec<u32> = (0..(height * width) as u32).step_by(3).collect();
            let low: Vec<f32> = indices.iter().map(|_| lcg(&mut seed)).collect();
            let high: Vec<f32> = low.iter().map(|&l| l + 0.05 * (lcg(&mut seed) + 0.5)).collect();
            let constraints = Constraints { indices: &indices, low: &low, high: &high };
            let mut z: Vec<f32> = (0..height * width).map(|_| lcg(&mut seed)).collect();
            let sizes = [(height - 2) * width, height * (width - 2), (height - 2) * (width - 2)];
            let mut dual: Vec<Vec<f32>> = sizes[..2 + usize::from(diag)].iter().map(|&n| vec![0.0f32; n]).collect();
            let (mut z_ref, mut dual_ref) = (z.clone(), dual.clone());
            let mut scratch = vec![f32::NAN; SCRATCH_ROWS * width];
            for _ in 0..25 {
                whole_image_step(height, width, &mut z_ref, &mut dual_ref, &constraints, 10.0, 1.0 / 320.0);
                let (v, rest) = dual.split_at_mut(1);
                let (h, m) = rest.split_at_mut(1);
                let parts = Parts { vertical: &mut v[0], horizontal: &mut h[0], mixed: m.first_mut().map(|m| &mut m[..]) };
                pdhg_step(height, width, &mut z, parts, &constraints, &mut scratch, 10.0, 1.0 / 320.0).unwrap();
                assert!(z.iter().zip(&z_ref).all(|(a, b)| a.to_bits() == b.to_bits()), "{height}x{width} z");
                for (a, b) in dual.iter().zip(&dual_ref) {
                    assert!(a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits()), "{height}x{width} dual");
                }
            }
        }
    }

    #[test]
    fn iterations_keep_the_samples_feasible_and_lower_the_objective() {
        let (height, width) = (12, 10);
        let mut seed = 7u64;
        let indices: Vec<u32> = (0..(height * width) as u32).step_by(7).collect();
        let low: Vec<f32> = indices.iter().map(|&i| 0.3 + 0.01 * (i % 10) as f32).collect();
        let high = low.clone();
        let mut z: Vec<f32> = (0..height * width).map(|_| 0.5 + lcg(&mut seed)).collect();
        let (kv, kh, _) = forward(height, width, &z, false);
        let (mut pv, mut ph) = (vec![0.0f32; kv.len()], vec![0.0f32; kh.len()]);
        let mut scratch = vec![0.0f32; SCRATCH_ROWS * width];
        let constraints = Constraints { indices: &indices, low: &low, high: &high };
        let mut objectives = Vec::new();
        for _ in 0..400 {
            let parts = Parts { vertical: &mut pv, horizontal: &mut ph, mixed: None };
            let record = pdhg_step(height, width, &mut z, parts, &constraints, &mut scratch, 10.0, 1.0 / 320.0).unwrap();
            objectives.push(record.objective);
            for (&i, &l) in indices.iter().zip(&low) {
                assert_eq!(z[i as usize], l);
            }
            assert!(pv.iter().chain(&ph).all(|p| p.abs() <= 1.0));
        }
        assert!(objectives[399] < 0.5 * objectives[0], "{} -> {}", objectives[0], objectives[399]);
    }

    #[test]
    fn wrong_sizes_and_indices_are_refused() {
        let mut z = vec![0.0f32; 12];
        let (mut pv, mut ph, mut scratch) = (vec![0.0f32; 4], vec![0.0f32; 6], vec![0.0f32; SCRATCH_ROWS * 4]);
        let mut step = |z: &mut [f32], c: &Constraints<'_>, h: usize, scratch: &mut [f32]| {
            pdhg_step(h, 4, z, Parts { vertical: &mut pv, horizontal: &mut ph, mixed: None }, c, scratch, 1.0, 0.1)
        };
        let outside = Constraints { indices: &[12], low: &[0.0], high: &[0.0] };
        assert_eq!(step(&mut z, &outside, 3, &mut scratch), Err(Error::InvalidArgument));
        let decreasing = Constraints { indices: &[5, 2], low: &[0.0, 0.0], high: &[0.0, 0.0] };
        assert_eq!(step(&mut z, &decreasing, 3, &mut scratch), Err(Error::InvalidArgument));
        let fine = Constraints { indices: &[2, 2, 11], low: &[0.0; 3], high: &[0.0; 3] };
        assert!(step(&mut z, &fine, 3, &mut scratch).is_ok());
        assert_eq!(step(&mut z, &fine, 2, &mut scratch), Err(Error::InvalidSize));
        assert_eq!(step(&mut z, &fine, 3, &mut scratch[..SCRATCH_ROWS * 4 - 1]), Err(Error::InvalidSize));
        let short = Constraints { indices: &[1, 2], low: &[0.0], high: &[0.0, 0.0] };
        assert_eq!(step(&mut z, &short, 3, &mut scratch), Err(Error::InvalidSize));
    }
}
