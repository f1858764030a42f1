use super::*;
use crate::draw::fill_uniform;
use level::{BLACK, RED};

/// Uniforms in [0, 1) of the SplitMix64 stream of `seed`.
fn uniforms(seed: u64, n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n];
    fill_uniform(seed, &mut out);
    out
}

/// Flat indices of a random pattern sampling about `share` of the pixels (at least one).
fn pattern(h: usize, w: usize, share: f64, seed: u64) -> Vec<u32> {
    let mut indices: Vec<u32> = uniforms(seed, h * w).iter().enumerate().filter(|(_, &u)| u < share).map(|(i, _)| i as u32).collect();
    if indices.is_empty() {
        indices.push((h * w / 2) as u32);
    }
    indices
}

fn fill(h: usize, w: usize, indices: &[u32], values: &[f64], start: Option<&[f64]>, tolerance: f64) -> (Vec<f64>, HarmonicEnd) {
    // NaN everywhere: a value read before the kernel wrote it would show in the result.
    let mut scratch = vec![f64::NAN; harmonic_scratch_len(h, w).unwrap()];
    let mut out = vec![f64::NAN; h * w];
    let end = harmonic_fill(h, w, indices, values, start, tolerance, 200, &mut scratch, &mut out).unwrap();
    (out, end)
}

/// A scratch with level 0 of the pattern built and coarsened `depth` times (whatever the active
/// counts), inverse degrees set: for the operator tests below.
fn levels_of(h: usize, w: usize, indices: &[u32], depth: usize) -> (Vec<f64>, Layout) {
    let layout = layout(h, w).unwrap();
    let mut scratch = vec![f64::NAN; layout.total];
    let mut marks = vec![f64::NAN; h * w];
    for &i in indices {
        marks[i as usize] = 0.5;
    }
    fine_level(&mut single(&mut scratch, &layout, 0), &marks);
    for l in 0..depth.min(layout.levels - 1) {
        let (fine, mut coarse) = pair(&mut scratch, &layout, l);
        coarsen(&fine, &mut coarse);
    }
    for l in 0..=depth.min(layout.levels - 1) {
        set_inverse_degrees(&mut single(&mut scratch, &layout, l));
    }
    (scratch, layout)
}

fn masked(active: &[f64], seed: u64) -> Vec<f64> {
    uniforms(seed, active.len()).iter().zip(active).map(|(&u, &a)| a * (2.0 * u - 1.0)).collect()
}

fn apply_level(level: &Level<'_>, u: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; u.len()];
    apply(level.h, level.w, level.wx, level.wy, level.diagonal, u, &mut out);
    out
}

const SHAPES: [(usize, usize); 6] = [(2, 2), (7, 5), (16, 23), (1, 40), (33, 1), (23, 18)];

#[test]
fn every_level_operator_is_symmetric() {
    for (seed, &(h, w)) in SHAPES.iter().enumerate() {
        let (mut scratch, layout) = levels_of(h, w, &pattern(h, w, 0.1, seed as u64), 3);
        for l in 0..4.min(layout.levels) {
            let level = single(&mut scratch, &layout, l);
            let (u, v) = (masked(level.active, 10 + seed as u64), masked(level.active, 20 + seed as u64));
            let (uv, vu) = (dot(&apply_level(&level, &u), &v), dot(&u, &apply_level(&level, &v)));
            assert!((uv - vu).abs() <= 1e-12 * (1.0 + uv.abs()), "{h}x{w} level {l}: {uv} vs {vu}");
        }
    }
}

#[test]
fn the_coarse_operator_is_the_galerkin_product_of_the_aggregation() {
    for (seed, &(h, w)) in SHAPES.iter().enumerate() {
        let (mut scratch, layout) = levels_of(h, w, &pattern(h, w, 0.2, 30 + seed as u64), 1);
        if layout.levels < 2 {
            continue;
        }
        let (fine, coarse) = pair(&mut scratch, &layout, 0);
        let u = masked(coarse.active, seed as u64);
        let prolonged: Vec<f64> = (0..h * w).map(|i| fine.active[i] * u[(i / w / 2) * coarse.w + (i % w) / 2]).collect();
        let product = apply_level(&fine, &prolonged);
        let mut galerkin = vec![0.0; coarse.h * coarse.w];
        for (i, &p) in product.iter().enumerate() {
            galerkin[(i / w / 2) * coarse.w + (i % w) / 2] += p;
        }
        let direct = apply_level(&coarse, &u);
        for i in 0..galerkin.len() {
            assert!((coarse.active[i] * galerkin[i] - direct[i]).abs() < 1e-12, "{h}x{w} pixel {i}");
        }
    }
}

/// Gauss-Seidel on one colour of the whole level, pixel by pixel, in the reference's form
/// `e += (rhs - K e) / degree`.
fn plain_sweep(level: &mut Level<'_>, colour: usize) {
    let product = apply_level(level, level.error);
    for i in (0..level.h * level.w).filter(|i| (i / level.w + i % level.w) % 2 == colour) {
        level.error[i] += (level.rhs[i] - product[i]) * level.inverse_degree[i];
    }
}

#[test]
fn the_fused_row_passes_are_the_sweeps_one_after_another() {
    for (seed, &(h, w)) in SHAPES.iter().enumerate() {
        let (mut scratch, layout) = levels_of(h, w, &pattern(h, w, 0.15, 60 + seed as u64), 1);
        if layout.levels < 2 {
            continue;
        }
        let (mut fine, mut coarse) = pair(&mut scratch, &layout, 0);
        let rhs = masked(fine.active, 70 + seed as u64);
        fine.rhs.copy_from_slice(&rhs);
        smooth_and_restrict(&mut fine, &mut coarse);
        let (fused_error, fused_rhs) = (fine.error.to_vec(), coarse.rhs.to_vec());
        fine.error.fill(0.0);
        plain_sweep(&mut fine, RED);
        plain_sweep(&mut fine, BLACK);
        let rest: Vec<f64> = apply_level(&fine, fine.error).iter().zip(&rhs).map(|(k, b)| b - k).collect();
        let mut restricted = vec![0.0; coarse.h * coarse.w];
        for (i, &v) in rest.iter().enumerate() {
            restricted[(i / w / 2) * coarse.w + (i % w) / 2] += v;
        }
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-14);
        assert!(close(&fused_error, fine.error) && close(&fused_rhs, &restricted), "{h}x{w} pre-smoothing");

        coarse.error.copy_from_slice(&masked(coarse.active, 80 + seed as u64));
        let before = fine.error.to_vec();
        correct_and_smooth(&coarse, &mut fine, OVER_CORRECTION);
        let fused = fine.error.to_vec();
        for (i, (e, &b)) in fine.error.iter_mut().zip(&before).enumerate() {
            *e = b + OVER_CORRECTION * fine.active[i] * coarse.error[(i / w / 2) * coarse.w + (i % w) / 2];
        }
        plain_sweep(&mut fine, BLACK);
        plain_sweep(&mut fine, RED);
        assert!(close(&fused, fine.error), "{h}x{w} post-smoothing");
    }
}

#[test]
fn the_v_cycle_is_symmetric_and_positive_definite() {
    let (h, w) = (40, 37);
    let layout = layout(h, w).unwrap();
    let mut scratch = vec![f64::NAN; layout.total];
    let mut marks = vec![f64::NAN; h * w];
    for i in pattern(h, w, 0.05, 7) {
        marks[i as usize] = 0.3;
    }
    let (levels, rest) = scratch.split_at_mut(layout.offsets[layout.levels]);
    let (dense, vector) = rest[h * w..].split_at_mut(DENSE_LEN);
    let (used, count) = build_hierarchy(levels, &layout, &marks, dense).unwrap();
    assert!(used >= 3, "{used} levels");
    let mut precondition = |seed| {
        let r = masked(single(levels, &layout, 0).active, seed);
        single(levels, &layout, 0).rhs.copy_from_slice(&r);
        v_cycle(levels, &layout, used, dense, vector, count);
        (r, single(levels, &layout, 0).error.to_vec())
    };
    let ((r1, m1), (r2, m2)) = (precondition(1), precondition(2));
    let (a, b) = (dot(&m1, &r2), dot(&r1, &m2));
    assert!((a - b).abs() <= 1e-10 * a.abs().max(b.abs()), "{a} vs {b}");
    assert!(dot(&m1, &r1) > 0.0);
}

#[test]
fn constraints_of_one_value_give_that_value_everywhere() {
    let (h, w) = (20, 30);
    let indices = pattern(h, w, 0.05, 9);
    let (out, end) = fill(h, w, &indices, &vec![0.25; indices.len()], None, 1e-10);
    assert!(out.iter().all(|&z| (z - 0.25).abs() < 1e-9));
    // The mean of the samples is already the solution: no step needed.
    assert_eq!(end.iterations, 0);
}

#[test]
fn a_linear_ramp_between_two_sampled_rows_is_reproduced() {
    let (h, w) = (64, 50);
    let indices: Vec<u32> = (0..w).chain((h - 1) * w..h * w).map(|i| i as u32).collect();
    let values: Vec<f64> = indices.iter().map(|&i| if (i as usize) < w { 0.0 } else { 1.0 }).collect();
    let (out, end) = fill(h, w, &indices, &values, None, 1e-12);
    for (i, &z) in out.iter().enumerate() {
        assert!((z - (i / w) as f64 / (h - 1) as f64).abs() < 1e-9, "pixel {i}: {z}");
    }
    assert!(end.levels >= 3 && end.iterations <= 20, "{end:?}");
    assert!(end.relative_residual <= 1e-12);
}

#[test]
fn a_thin_image_is_coarsened_along_its_long_side() {
    let w = 3000;
    let (out, end) = fill(1, w, &[0, (w - 1) as u32], &[0.0, 1.0], None, 1e-12);
    for (c, &z) in out.iter().enumerate() {
        assert!((z - c as f64 / (w - 1) as f64).abs() < 1e-8, "column {c}: {z}");
    }
    assert!(end.levels >= 4, "{end:?}");
}

/// The free pixels' system K z = b assembled densely and solved by banded Gaussian elimination.
fn dense_solution(h: usize, w: usize, indices: &[u32], values: &[f64]) -> Vec<f64> {
    let mut known = vec![None; h * w];
    for (&i, &v) in indices.iter().zip(values) {
        known[i as usize] = Some(v);
    }
    let free: Vec<usize> = (0..h * w).filter(|&i| known[i].is_none()).collect();
    let mut row_of = vec![usize::MAX; h * w];
    for (k, &i) in free.iter().enumerate() {
        row_of[i] = k;
    }
    let m = free.len();
    let mut a = vec![vec![0.0; m + 1]; m];
    for (k, &i) in free.iter().enumerate() {
        let (r, c) = (i / w, i % w);
        let neighbours = [(c > 0, i.wrapping_sub(1)), (c + 1 < w, i + 1), (r > 0, i.wrapping_sub(w)), (r + 1 < h, i + w)];
        for &(_, j) in neighbours.iter().filter(|(inside, _)| *inside) {
            a[k][k] += 1.0;
            match known[j] {
                Some(v) => a[k][m] += v,
                None => a[k][row_of[j]] -= 1.0,
            }
        }
    }
    // In raster order a free pixel's neighbours lie within w rows of it, and elimination keeps
    // that band.
    let band = |p: usize| p + 1..(p + w + 1).min(m);
    for p in 0..m {
        for q in band(p) {
            let f = a[q][p] / a[p][p];
            for c in band(p).chain([p, m]) {
                a[q][c] -= f * a[p][c];
            }
        }
    }
    let mut z = vec![0.0; m];
    for p in (0..m).rev() {
        z[p] = (a[p][m] - band(p).map(|c| a[p][c] * z[c]).sum::<f64>()) / a[p][p];
    }
    (0..h * w).map(|i| known[i].unwrap_or_else(|| z[row_of[i]])).collect()
}

#[test]
fn the_fill_converges_to_the_exact_harmonic_interpolant() {
    for (seed, &(h, w, share)) in [(9usize, 11usize, 0.2), (24, 21, 0.02), (30, 30, 0.005), (1, 50, 0.1)].iter().enumerate() {
        let indices = pattern(h, w, share, 40 + seed as u64);
        let values = uniforms(50 + seed as u64, indices.len());
        let exact = dense_solution(h, w, &indices, &values);
        let (out, end) = fill(h, w, &indices, &values, None, 1e-12);
        let error = out.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(error < 1e-9, "{h}x{w}: {error} ({end:?})");
        for (&i, &v) in indices.iter().zip(&values) {
            assert_eq!(out[i as usize].to_bits(), v.to_bits());
        }
        // Started from the solution, no step is needed.
        let (_, again) = fill(h, w, &indices, &values, Some(&exact), 1e-9);
        assert_eq!(again.iterations, 0, "{h}x{w}");
    }
}

#[test]
fn every_pixel_sampled_needs_no_step() {
    let (out, end) = fill(3, 3, &[0, 1, 2, 3, 4, 5, 6, 7, 8], &[0.1, 0.2, 0.3, 0.4, -0.0, 0.6, 0.7, 0.8, 0.9], None, 1e-6);
    assert_eq!((end.iterations, end.levels), (0, 1));
    assert_eq!(out[4].to_bits(), (-0.0f64).to_bits());
}

#[test]
fn bad_input_is_refused() {
    let len = harmonic_scratch_len(4, 4).unwrap();
    let (mut scratch, mut out) = (vec![0.0; len], vec![0.0; 16]);
    let start = [0.5; 16];
    let mut call = |indices: &[u32], values: &[f64], start: Option<&[f64]>, tolerance, steps, scratch_len: usize, out_len: usize| {
        harmonic_fill(4, 4, indices, values, start, tolerance, steps, &mut scratch[..scratch_len], &mut out[..out_len])
    };
    assert!(call(&[1], &[0.1], Some(&start), 1e-6, 10, len, 16).is_ok());
    assert_eq!(call(&[16], &[0.1], None, 1e-6, 10, len, 16), Err(Error::InvalidArgument));
    assert_eq!(call(&[3, 3], &[0.1, 0.2], None, 1e-6, 10, len, 16), Err(Error::InvalidArgument));
    assert_eq!(call(&[1], &[f64::INFINITY], None, 1e-6, 10, len, 16), Err(Error::InvalidArgument));
    assert_eq!(call(&[], &[], None, 1e-6, 10, len, 16), Err(Error::InvalidArgument));
    assert_eq!(call(&[1], &[0.1, 0.2], None, 1e-6, 10, len, 16), Err(Error::SizeMismatch));
    assert_eq!(call(&[1], &[0.1], Some(&start[..15]), 1e-6, 10, len, 16), Err(Error::SizeMismatch));
    assert_eq!(call(&[1], &[0.1], Some(&[f64::NAN; 16]), 1e-6, 10, len, 16), Err(Error::InvalidArgument));
    for tolerance in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(call(&[1], &[0.1], None, tolerance, 10, len, 16), Err(Error::InvalidArgument));
    }
    assert_eq!(call(&[1], &[0.1], None, 1e-6, 0, len, 16), Err(Error::InvalidIterations));
    assert_eq!(call(&[1], &[0.1], None, 1e-6, crate::MAX_ITERATIONS + 1, len, 16), Err(Error::InvalidIterations));
    assert_eq!(call(&[1], &[0.1], None, 1e-6, 10, len - 1, 16), Err(Error::BufferTooShort));
    assert_eq!(call(&[1], &[0.1], None, 1e-6, 10, len, 15), Err(Error::BufferTooShort));
}

#[test]
fn scratch_sizes_are_checked() {
    assert_eq!(harmonic_scratch_len(0, 4), Err(Error::InvalidSize));
    assert_eq!(harmonic_scratch_len(4, 0), Err(Error::InvalidSize));
    assert_eq!(harmonic_scratch_len(65_536, 65_536), Err(Error::InvalidSize));
    assert_eq!(harmonic_scratch_len(usize::MAX, 2), Err(Error::InvalidSize));
    // 1 x 1: one level of eight values, the direction, the dense matrix and its vector.
    assert_eq!(harmonic_scratch_len(1, 1), Ok(8 + 1 + DENSE_LEN + COARSEST_UNKNOWNS));
    // About 8 * 4/3 + 1 values a pixel, plus the dense part.
    let len = harmonic_scratch_len(370, 463).unwrap();
    assert!(len < 12 * 370 * 463 + DENSE_LEN + COARSEST_UNKNOWNS + 8 * 64, "{len}");
    // The largest image fits (a 64-bit usize holds every length).
    assert!(harmonic_scratch_len(1, crate::MAX_PIXELS).is_ok());
}
