//! The coarsest level, solved directly: its matrix on the active pixels (at most
//! [`COARSEST_UNKNOWNS`](super::COARSEST_UNKNOWNS), so `dense` holds it) and its Cholesky factor,
//! computed once a fill; each V-cycle then costs two triangular solves.

use super::level::{degree, Level};
use crate::{Error, Result};

/// The coarsest level's matrix on its `count` active pixels (raster order; at most
/// `COARSEST_UNKNOWNS`, which the coarsening ensures), factored in place into its lower Cholesky
/// factor (the level's work vector maps a pixel to its row). Returns `count`.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn factor_coarsest(level: &mut Level<'_>, dense: &mut [f64]) -> Result<usize> {
    let (h, w) = (level.h, level.w);
    let mut count = 0usize;
    for (slot, &a) in level.work.iter_mut().zip(level.active.iter()) {
        *slot = count as f64;
        count += (a > 0.0) as usize;
    }
    let a = &mut dense[..count * count];
    a.fill(0.0);
    for i in (0..h * w).filter(|&i| level.active[i] > 0.0) {
        let (r, c, row) = (i / w, i % w, level.work[i] as usize);
        a[row * count + row] = degree(level, r, c);
        let right = (c + 1 < w).then_some((i + 1, level.wx[i]));
        let below = (r + 1 < h).then_some((i + w, level.wy[i]));
        for (j, weight) in [right, below].into_iter().flatten() {
            if level.active[j] > 0.0 && weight != 0.0 {
                let col = level.work[j] as usize;
                a[row * count + col] = -weight;
                a[col * count + row] = -weight;
            }
        }
    }
    for j in 0..count {
        let (head, below) = a.split_at_mut((j + 1) * count);
        let row_j = &mut head[j * count..];
        let pivot = row_j[j] - row_j[..j].iter().map(|x| x * x).sum::<f64>();
        // K is symmetric positive definite, so this cannot fail for valid input; reported
        // rather than assumed.
        if !(pivot > 0.0 && pivot.is_finite()) {
            return Err(Error::InvalidArgument);
        }
        let diagonal = libm::sqrt(pivot);
        row_j[j] = diagonal;
        // Column j of the factor, in the rows below: L[i][j] for i > j.
        let factor_j = &row_j[..j];
        for row_i in below.chunks_exact_mut(count) {
            let dot: f64 = row_i[..j].iter().zip(factor_j).map(|(x, y)| x * y).sum();
            row_i[j] = (row_i[j] - dot) / diagonal;
        }
    }
    Ok(count)
}

/// `error = K^-1 rhs` on the coarsest level's active pixels (0 elsewhere), by the factor.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn solve_coarsest(level: &mut Level<'_>, factor: &[f64], vector: &mut [f64], count: usize) {
    let y = &mut vector[..count];
    let mut k = 0;
    for (&a, &b) in level.active.iter().zip(level.rhs.iter()) {
        if a > 0.0 {
            y[k] = b;
            k += 1;
        }
    }
    for i in 0..count {
        let row = &factor[i * count..i * count + i];
        let dot: f64 = row.iter().zip(&y[..i]).map(|(x, z)| x * z).sum();
        y[i] = (y[i] - dot) / factor[i * count + i];
    }
    for i in (0..count).rev() {
        let dot: f64 = (i + 1..count).map(|j| factor[j * count + i] * y[j]).sum();
        y[i] = (y[i] - dot) / factor[i * count + i];
    }
    let mut k = 0;
    for (e, &a) in level.error.iter_mut().zip(level.active.iter()) {
        *e = if a > 0.0 {
            k += 1;
            y[k - 1]
        } else {
            0.0
        };
    }
}
