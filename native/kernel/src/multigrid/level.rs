//! One level of the hierarchy: its operator K (edge weights, diagonal, active pixels), its
//! V-cycle vectors, and the row kernels that run over them.
//!
//! Every kernel runs row by row. For K u, a row's neighbours above and below come from [`rows`],
//! which stands the row itself in for a missing one (above the first, below the last) with the
//! last row's weights, which are 0: it adds nothing, and the inner loop needs no branch; its
//! interior columns run over equal-length subslices, so that they compile without bounds checks
//! and vectorise, and the two end columns are computed apart. Gauss-Seidel updates one colour of
//! a row in place (a strided loop), with the presence of the rows above and below a constant.
//!
//! The V-cycle runs each level in two passes over its rows ([`smooth_and_restrict`] on the way
//! down, [`correct_and_smooth`] on the way up) that interleave the sweeps a few rows apart: the
//! same values as whole-level sweeps one after another (tests.rs checks it), with each row read
//! from memory once per pass instead of once per sweep. The level-0 arrays do not fit in cache,
//! so this is what the time goes on.

/// One level's operator and V-cycle vectors, borrowed from the scratch (see the module layout
/// in `multigrid.rs`).
pub(super) struct Level<'a> {
    pub h: usize,
    pub w: usize,
    /// Weight of the edge to the right neighbour (0 in the last column).
    pub wx: &'a mut [f64],
    /// Weight of the edge to the pixel below (0 in the last row).
    pub wy: &'a mut [f64],
    /// d: the sampled neighbours (level 0), summed over each block (coarser levels).
    pub diagonal: &'a mut [f64],
    /// 1 / K's diagonal on active pixels, 0 elsewhere (smoothing leaves those at 0).
    pub inverse_degree: &'a mut [f64],
    /// 1.0 on active pixels (unknowns), 0.0 elsewhere: summed over blocks into the coarse level's,
    /// and marking the coarsest level's unknowns.
    pub active: &'a mut [f64],
    pub rhs: &'a mut [f64],
    pub error: &'a mut [f64],
    /// Its first row: the V-cycle's residual row; at level 0 all of it is also CG's product K p,
    /// and at the coarsest level the map from a pixel to its row of the dense matrix.
    pub work: &'a mut [f64],
}

/// The arrays of a level's block of 8 x `h * w` values.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn level_view(block: &mut [f64], (h, w): (usize, usize)) -> Level<'_> {
    let m = h * w;
    let (wx, rest) = block.split_at_mut(m);
    let (wy, rest) = rest.split_at_mut(m);
    let (diagonal, rest) = rest.split_at_mut(m);
    let (inverse_degree, rest) = rest.split_at_mut(m);
    let (active, rest) = rest.split_at_mut(m);
    let (rhs, rest) = rest.split_at_mut(m);
    let (error, rest) = rest.split_at_mut(m);
    Level { h, w, wx, wy, diagonal, inverse_degree, active, rhs, error, work: &mut rest[..m] }
}

/// Row `r` of `u`, its neighbour rows, and the weights of their edges to it.
struct Rows<'a> {
    x: &'a [f64],
    up: &'a [f64],
    down: &'a [f64],
    w_right: &'a [f64],
    w_up: &'a [f64],
    w_down: &'a [f64],
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn rows<'a>(u: &'a [f64], wx: &'a [f64], wy: &'a [f64], (h, w): (usize, usize), r: usize) -> Rows<'a> {
    let row = |k: usize| k * w..(k + 1) * w;
    let x = &u[row(r)];
    Rows {
        x,
        up: if r > 0 { &u[row(r - 1)] } else { x },
        down: if r + 1 < h { &u[row(r + 1)] } else { x },
        w_right: &wx[row(r)],
        w_up: &wy[row(if r > 0 { r - 1 } else { h - 1 })],
        w_down: &wy[row(r)],
    }
}

/// `out = (K u)` on one row.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn apply_row(n: &Rows<'_>, diagonal: &[f64], out: &mut [f64]) {
    let w = n.x.len();
    let at = |c: usize| {
        let x = n.x[c];
        let mut value = diagonal[c] * x + n.w_up[c] * (x - n.up[c]) + n.w_down[c] * (x - n.down[c]);
        if c + 1 < w {
            value += n.w_right[c] * (x - n.x[c + 1]);
        }
        if c > 0 {
            value += n.w_right[c - 1] * (x - n.x[c - 1]);
        }
        value
    };
    out[0] = at(0);
    out[w - 1] = at(w - 1);
    if w <= 2 {
        return;
    }
    let m = w - 2;
    let (left, x, right) = (&n.x[..m], &n.x[1..m + 1], &n.x[2..m + 2]);
    let (w_left, w_right) = (&n.w_right[..m], &n.w_right[1..m + 1]);
    let (up, down, w_up, w_down) = (&n.up[1..m + 1], &n.down[1..m + 1], &n.w_up[1..m + 1], &n.w_down[1..m + 1]);
    let (d, o) = (&diagonal[1..m + 1], &mut out[1..m + 1]);
    for k in 0..m {
        let v = x[k];
        o[k] = d[k] * v + w_right[k] * (v - right[k]) + w_left[k] * (v - left[k]) + w_up[k] * (v - up[k]) + w_down[k] * (v - down[k]);
    }
}

/// `out = K u` on an `h` x `w` level. Inactive pixels have no weight and no diagonal, so their
/// `out` is 0 whatever (finite) `u` holds there.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn apply(h: usize, w: usize, wx: &[f64], wy: &[f64], diagonal: &[f64], u: &[f64], out: &mut [f64]) {
    for r in 0..h {
        let row = r * w..(r + 1) * w;
        apply_row(&rows(u, wx, wy, (h, w), r), &diagonal[row.clone()], &mut out[row]);
    }
}

/// `out = K u` and returns `u . K u`, each row's dot taken while it is in cache.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn apply_dot(h: usize, w: usize, wx: &[f64], wy: &[f64], diagonal: &[f64], u: &[f64], out: &mut [f64]) -> f64 {
    let mut total = 0.0;
    for r in 0..h {
        let row = r * w..(r + 1) * w;
        apply_row(&rows(u, wx, wy, (h, w), r), &diagonal[row.clone()], &mut out[row.clone()]);
        total += super::dot(&u[row.clone()], &out[row]);
    }
    total
}

/// Gauss-Seidel on row `r`'s pixels of one colour (`(row + col) % 2 == colour`), in place:
/// `e = (rhs + sum_j w_ij e_j) / degree`. A pixel has no neighbour of its own colour, so the
/// order of the pixels of a colour does not matter. `UP` / `DOWN`: whether the row has a
/// neighbour row there (a constant, so the strided loop has no branch for it).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn relax_row<const UP: bool, const DOWN: bool>(level: &mut Level<'_>, r: usize, colour: usize) {
    let w = level.w;
    let row = r * w..(r + 1) * w;
    let (above, rest) = level.error.split_at_mut(r * w);
    let (x, below) = rest.split_at_mut(w);
    let up = if UP { &above[(r - 1) * w..] } else { &[][..] };
    let w_up = if UP { &level.wy[(r - 1) * w..r * w] } else { &[][..] };
    let (down, w_down) = (&below[..if DOWN { w } else { 0 }], &level.wy[row.clone()]);
    let (rhs, inverse, w_right) = (&level.rhs[row.clone()], &level.inverse_degree[row.clone()], &level.wx[row]);
    let at = |x: &[f64], c: usize| {
        let mut sum = rhs[c];
        if UP {
            sum += w_up[c] * up[c];
        }
        if DOWN {
            sum += w_down[c] * down[c];
        }
        if c > 0 {
            sum += w_right[c - 1] * x[c - 1];
        }
        if c + 1 < w {
            sum += w_right[c] * x[c + 1];
        }
        sum * inverse[c]
    };
    let first = (r + colour) % 2;
    if first < w {
        x[first] = at(x, first);
    }
    // The interior pixels of the colour (1 <= c <= w - 2), with no test for the row's ends.
    let mut c = first + 2;
    while c + 1 < w {
        let vertical = if UP { w_up[c] * up[c] } else { 0.0 } + if DOWN { w_down[c] * down[c] } else { 0.0 };
        let horizontal = w_right[c - 1] * x[c - 1] + w_right[c] * x[c + 1];
        x[c] = (rhs[c] + vertical + horizontal) * inverse[c];
        c += 2;
    }
    if c < w {
        x[c] = at(x, c);
    }
}

#[cfg_attr(feature = "inline-stages", inline(always))]
fn relax(level: &mut Level<'_>, r: usize, colour: usize) {
    match (r > 0, r + 1 < level.h) {
        (true, true) => relax_row::<true, true>(level, r, colour),
        (true, false) => relax_row::<true, false>(level, r, colour),
        (false, true) => relax_row::<false, true>(level, r, colour),
        (false, false) => relax_row::<false, false>(level, r, colour),
    }
}

/// The first red sweep of a row from a zero error: `rhs / degree` on red pixels, 0 on black.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn red_from_zero(level: &mut Level<'_>, r: usize) {
    let row = r * level.w..(r + 1) * level.w;
    let target = &mut level.error[row.clone()];
    target.fill(0.0);
    let (rhs, inverse) = (&level.rhs[row.clone()], &level.inverse_degree[row]);
    for c in (r % 2..target.len()).step_by(2) {
        target[c] = rhs[c] * inverse[c];
    }
}

/// Row `r` of the residual `rhs - K error`, computed into the first row of `work` (it stays in
/// cache) and summed over the row's 2 x 1 blocks into the coarse right-hand side (P^T).
#[cfg_attr(feature = "inline-stages", inline(always))]
fn restrict_residual(fine: &mut Level<'_>, r: usize, coarse: &mut Level<'_>) {
    let (h, w) = (fine.h, fine.w);
    let row = r * w..(r + 1) * w;
    let buffer = &mut fine.work[..w];
    apply_row(&rows(fine.error, fine.wx, fine.wy, (h, w), r), &fine.diagonal[row.clone()], buffer);
    for (t, &b) in buffer.iter_mut().zip(&fine.rhs[row]) {
        *t = b - *t;
    }
    // The block's top row assigns, its bottom row (if any) adds.
    pair_sums(buffer, &mut coarse.rhs[(r / 2) * coarse.w..(r / 2 + 1) * coarse.w], r % 2 == 1);
}

/// `error += scale * P coarse.error` on row `r`: each coarse value repeated over its block. The
/// inactive pixels get a value too, but no weight joins them to an active one and the two sweeps
/// that follow reset them to 0 (their degree's inverse is 0), as the reference's masking would.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn prolong_row(coarse: &Level<'_>, fine: &mut Level<'_>, r: usize, scale: f64) {
    let w = fine.w;
    let source = &coarse.error[(r / 2) * coarse.w..(r / 2 + 1) * coarse.w];
    let target = &mut fine.error[r * w..(r + 1) * w];
    let pairs = target.chunks_exact_mut(2);
    for (pair, &s) in pairs.zip(source) {
        pair[0] += scale * s;
        pair[1] += scale * s;
    }
    if w % 2 == 1 {
        target[w - 1] += scale * source[coarse.w - 1];
    }
}

/// Pre-smoothing (red from a zero error, then black), the residual and its restriction into
/// `coarse.rhs`, in one pass over the rows: red of row t, black of row t - 1 (its red neighbours
/// are final), the residual of row t - 2 (its rows t - 3 to t - 1 are final). The same values
/// as the three passes one after another, with each row read from memory once.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn smooth_and_restrict(fine: &mut Level<'_>, coarse: &mut Level<'_>) {
    let h = fine.h;
    for t in 0..h + 2 {
        if t < h {
            red_from_zero(fine, t);
        }
        if (1..=h).contains(&t) {
            relax(fine, t - 1, BLACK);
        }
        if t >= 2 {
            restrict_residual(fine, t - 2, coarse);
        }
    }
}

/// The coarse correction (`scale` times the prolonged coarse error) and post-smoothing (black,
/// then red), in one pass over the rows: prolong row t, black of row t - 1, red of row t - 2.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn correct_and_smooth(coarse: &Level<'_>, fine: &mut Level<'_>, scale: f64) {
    let h = fine.h;
    for t in 0..h + 2 {
        if t < h {
            prolong_row(coarse, fine, t, scale);
        }
        if (1..=h).contains(&t) {
            relax(fine, t - 1, BLACK);
        }
        if t >= 2 {
            relax(fine, t - 2, RED);
        }
    }
}

/// Red pixels: `(row + col) % 2 == 0`.
pub(super) const RED: usize = 0;
pub(super) const BLACK: usize = 1;

/// `out[c] (+)= row[2c] + row[2c + 1]` (a lone last value alone): a fine row summed over the
/// 2 x 1 blocks of a coarse one, assigned (`add` false) or added.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn pair_sums(row: &[f64], out: &mut [f64], add: bool) {
    let pairs = row.chunks_exact(2);
    let lone = pairs.remainder().first().copied();
    for (o, pair) in out.iter_mut().zip(pairs) {
        *o = if add { *o } else { 0.0 } + (pair[0] + pair[1]);
    }
    if let Some(value) = lone {
        let o = &mut out[row.len() / 2];
        *o = if add { *o } else { 0.0 } + value;
    }
}

/// The coarse level's operator, `P^T K P` of the fine one; returns its active pixel count.
/// Edges inside a block cancel; the fine edges leaving a block on the right (column 2c + 1 to
/// 2c + 2) and at the bottom (row 2r + 1 to 2r + 2) add up, and so do the diagonals.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn coarsen(fine: &Level<'_>, coarse: &mut Level<'_>) -> usize {
    let (fh, fw, h, w) = (fine.h, fine.w, coarse.h, coarse.w);
    let mut active = 0;
    for r in 0..h {
        let row = r * w..(r + 1) * w;
        let fine_rows = [2 * r, 2 * r + 1];
        for (k, &fr) in fine_rows.iter().enumerate().filter(|&(_, &fr)| fr < fh) {
            let fine_row = fr * fw..(fr + 1) * fw;
            pair_sums(&fine.diagonal[fine_row.clone()], &mut coarse.diagonal[row.clone()], k == 1);
            pair_sums(&fine.active[fine_row.clone()], &mut coarse.active[row.clone()], k == 1);
            let right = &mut coarse.wx[row.clone()];
            right[w - 1] = 0.0;
            for (o, &e) in right[..w - 1].iter_mut().zip(fine.wx[fine_row][1..].iter().step_by(2)) {
                *o = if k == 1 { *o } else { 0.0 } + e;
            }
        }
        // A block is active when one of its pixels is: the summed 0 / 1 flags made 0 / 1 again.
        for a in &mut coarse.active[row.clone()] {
            *a = (*a > 0.0) as u8 as f64;
            active += *a as usize;
        }
        if r + 1 < h {
            pair_sums(&fine.wy[(2 * r + 1) * fw..(2 * r + 2) * fw], &mut coarse.wy[row], false);
        } else {
            coarse.wy[row].fill(0.0);
        }
    }
    active
}

/// K's diagonal at row `r`, column `c`: `d` plus the weights of the pixel's edges.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn degree(level: &Level<'_>, r: usize, c: usize) -> f64 {
    let i = r * level.w + c;
    let mut total = level.diagonal[i] + level.wx[i] + level.wy[i];
    if c > 0 {
        total += level.wx[i - 1];
    }
    if r > 0 {
        total += level.wy[i - level.w];
    }
    total
}

/// The reciprocal of K's diagonal on active pixels, else 0.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn set_inverse_degrees(level: &mut Level<'_>) {
    let w = level.w;
    for r in 0..level.h {
        let row = r * w..(r + 1) * w;
        let (wx, wy) = (&level.wx[row.clone()], &level.wy[row.clone()]);
        let above = &level.wy[r.saturating_sub(1) * w..r.max(1) * w];
        let target = &mut level.inverse_degree[row.clone()];
        // Straight loops, so that the divisions vectorise: d, the edges right and below, then
        // left and above.
        for (((t, &d), &x), &y) in target.iter_mut().zip(&level.diagonal[row.clone()]).zip(wx).zip(wy) {
            *t = d + x + y;
        }
        for (t, &x) in target[1..].iter_mut().zip(wx) {
            *t += x;
        }
        if r > 0 {
            for (t, &y) in target.iter_mut().zip(above) {
                *t += y;
            }
        }
        // a / (degree + 1 - a): 1 / degree on an active pixel, 0 / 1 on an inactive one.
        for (t, &a) in target.iter_mut().zip(&level.active[row]) {
            *t = a / (*t + (1.0 - a));
        }
    }
}

/// Level 0 from the samples marked in `marks` (NaN on free pixels, the value on sampled ones):
/// unit edges between free pixels, each free pixel's sampled neighbours in its diagonal and their
/// values in `rhs` (b). Returns the free pixel count.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(super) fn fine_level(level: &mut Level<'_>, marks: &[f64]) -> usize {
    let (h, w) = (level.h, level.w);
    // Straight loops over rows (a random pattern would mispredict per-pixel branches). First the
    // free flags, and the sampled values (0 on free pixels) in `error`, free until the V-cycle.
    for ((a, v), &mark) in level.active.iter_mut().zip(level.error.iter_mut()).zip(marks) {
        *a = mark.is_nan() as u8 as f64;
        *v = if mark.is_nan() { 0.0 } else { mark };
    }
    let (active, values) = (&*level.active, &*level.error);
    for r in 0..h {
        let row = r * w..(r + 1) * w;
        let free = &active[row.clone()];
        let (d, b) = (&mut level.diagonal[row.clone()], &mut level.rhs[row.clone()]);
        d.fill(0.0);
        b.fill(0.0);
        // Each neighbour (left, right, above, below) inside the image: its sampled flag into d,
        // its value into b.
        let add = |targets: (&mut [f64], &mut [f64]), neighbour: core::ops::Range<usize>| {
            for ((d, b), j) in targets.0.iter_mut().zip(targets.1.iter_mut()).zip(neighbour) {
                *d += 1.0 - active[j];
                *b += values[j];
            }
        };
        if w > 1 {
            add((&mut d[1..], &mut b[1..]), row.start..row.end - 1);
            add((&mut d[..w - 1], &mut b[..w - 1]), row.start + 1..row.end);
        }
        if r > 0 {
            add((&mut d[..], &mut b[..]), row.start - w..row.end - w);
        }
        if r + 1 < h {
            add((&mut d[..], &mut b[..]), row.start + w..row.end + w);
        }
        for ((d, b), &f) in d.iter_mut().zip(b.iter_mut()).zip(free) {
            *d *= f;
            *b *= f;
        }
        // Unit edges between free pixels: to the right (0 in the last column) and below (0 in
        // the last row).
        let wx = &mut level.wx[row.clone()];
        wx[w - 1] = 0.0;
        for ((e, &x), &y) in wx[..w - 1].iter_mut().zip(free).zip(&free[1..]) {
            *e = x * y;
        }
        let wy = &mut level.wy[row.clone()];
        if r + 1 < h {
            for ((e, &x), &y) in wy.iter_mut().zip(free).zip(&active[row.start + w..row.end + w]) {
                *e = x * y;
            }
        } else {
            wy.fill(0.0);
        }
    }
    active.iter().map(|&a| a as usize).sum()
}
