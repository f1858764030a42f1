//! The fused samplers: the proposed k-NN expanding sampler (Alg. 1, refinement stage) and the
//! oracle \[12\] (docs/kernel.md §3).

use crate::bitmap;
use crate::draw::{select_representatives, Draw};
use crate::expand::{expand_checked, expansion_capacity, Grid, Neighbourhood};
use crate::gradient::gradient_magnitude;
use crate::tau::{Solver, Tau};
use crate::{check_iterations, need, pixel_count, Error, Result};

/// Options of the refinement stage.
#[derive(Debug, Clone, Copy)]
pub struct Refinement {
    /// K, the number of representatives to aim for.
    pub count: usize,
    /// The expansion neighbourhood.
    pub neighbourhood: Neighbourhood,
    /// Random (with its seed) or deterministic.
    pub draw: Draw,
    /// The tau solver.
    pub solver: Solver,
    /// The solver's iteration limit (bisections).
    pub iterations: u32,
}

/// Caller-provided working memory of M = nh * nw elements each.
pub struct Workspace<'a> {
    /// Holds the gradient of the pilot image.
    pub gradient: &'a mut [f64],
    /// Sort keys / Q16 gradient for the tau solver and the deterministic draw.
    pub keys: &'a mut [u64],
}

/// What [`refine_knn`] produced besides its output buffers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    /// Number of entries of S2 written.
    pub s2_len: usize,
    /// Number of representatives selected (set bits of S_eta).
    pub selected_count: usize,
    /// The solved tau.
    pub tau: Tau,
}

/// Refinement stage of Alg. 1: gradient of the pilot image `x1` (nh x nw, raster order), the
/// representatives S_eta into `selected` (M bits), and their k-NN expansion S2 into `s2`
/// (capacity `count_bound * k` where the bound is M: pass at least `M * k` to never be refused,
/// or less when a smaller bound is known; the call is refused, unwritten, if S2 would not fit).
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn refine_knn(
    x1: &[f64],
    grid: &Grid<'_>,
    options: &Refinement,
    work: Workspace<'_>,
    selected: &mut [u8],
    s2: &mut [u32],
) -> Result<Refined> {
    let (nh, nw) = (grid.rows.len(), grid.cols.len());
    let m = pixel_count(nh, nw)?;
    if x1.len() != m {
        return Err(Error::SizeMismatch);
    }
    need(work.gradient, m)?;
    need(work.keys, m)?;
    need(selected, bitmap::bitmap_bytes(m))?;
    if options.count > m {
        return Err(Error::CountOutOfRange);
    }
    check_iterations(options.iterations)?;
    let gradient = &mut work.gradient[..m];
    gradient_magnitude(x1, nh, nw, gradient)?;
    let tau = select_representatives(
        gradient,
        options.count,
        options.draw,
        options.solver,
        options.iterations,
        work.keys,
        selected,
    )?;
    let selected_count = bitmap::count_ones(selected, m);
    if s2.len() < expansion_capacity(selected_count, options.neighbourhood) {
        return Err(Error::BufferTooShort);
    }
    // selected holds M bits (checked above) and s2 the capacity for selected_count.
    let s2_len = expand_checked(selected, grid, options.neighbourhood, s2);
    Ok(Refined { s2_len, selected_count, tau })
}

/// The oracle \[12\]: the same selection on the full-resolution gradient of `depth` (H x W);
/// `selected` receives N bits, `work` holds N elements each.
// The arguments are those of `ss_oracle_select`, which a C caller passes one by one.
#[allow(clippy::too_many_arguments)]
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn oracle_select(
    depth: &[f64],
    height: usize,
    width: usize,
    count: usize,
    draw: Draw,
    solver: Solver,
    iterations: u32,
    work: Workspace<'_>,
    selected: &mut [u8],
) -> Result<Tau> {
    let n = pixel_count(height, width)?;
    if depth.len() != n {
        return Err(Error::SizeMismatch);
    }
    // Every size before the pass over the depth map.
    need(work.gradient, n)?;
    need(work.keys, n)?;
    need(selected, bitmap::bitmap_bytes(n))?;
    if count > n {
        return Err(Error::CountOutOfRange);
    }
    check_iterations(iterations)?;
    let gradient = &mut work.gradient[..n];
    gradient_magnitude(depth, height, width, gradient)?;
    select_representatives(gradient, count, draw, solver, iterations, work.keys, selected)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::pilot_axis;

    #[test]
    fn refinement_of_a_step_edge_samples_along_the_edge() {
        let (height, width) = (60usize, 80usize);
        let mut rows = [0u32; 64];
        let mut cols = [0u32; 64];
        let nh = pilot_axis(height, 0.1, &mut rows).unwrap();
        let nw = pilot_axis(width, 0.1, &mut cols).unwrap();
        let grid = Grid::new(&rows[..nh], &cols[..nw], height, width).unwrap();
        let x1: Vec<f64> = (0..nh * nw).map(|j| if j % nw < nw / 2 { 0.2 } else { 0.8 }).collect();
        let m = nh * nw;
        let (mut gradient, mut keys) = (vec![0.0; m], vec![0u64; m]);
        let mut selected = vec![0u8; m.div_ceil(8)];
        let mut s2 = vec![0u32; m * 4];
        let options = Refinement { count: nh, neighbourhood: Neighbourhood::Square, draw: Draw::Deterministic, solver: Solver::Exact, iterations: 64 };
        let out = refine_knn(&x1, &grid, &options, Workspace { gradient: &mut gradient, keys: &mut keys }, &mut selected, &mut s2).unwrap();
        assert_eq!(out.selected_count, nh);
        // The first and last pilot rows lie one pixel inside the image, so no neighbour falls out.
        assert_eq!(out.s2_len, 4 * nh);
        for &i in &s2[..out.s2_len] {
            let col = (i as usize % width) as i64;
            let edge = cols[nw / 2 - 1] as i64;
            assert!((col - edge).abs() <= 1 || (col - cols[nw / 2] as i64).abs() <= 1, "col {col}");
        }
    }
}
