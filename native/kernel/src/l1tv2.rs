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
//! thirty passes over the image per iteration, one per array operation; here there are four.
//! The two reductions the reference records per iteration (the L1 norm of K z' and the relative
//! change of z, returned here as its two sums of squares) are summed in another order than there,
//! so they agree to rounding, not bit for bit.

use crate::{Error, Result, MAX_PIXELS};

/// The parts of K z (or of the dual p): vertical (H - 2) x W, horizontal H x (W - 2) and, for the
/// "L1-diag" variant, mixed (H - 2) x (W - 2), each row-major.
pub struct Parts<'a> {
    /// The vertical second difference `z[r] - 2 z[r + 1] + z[r + 2]`.
    pub vertical: &'a mut [f32],
    /// The horizontal second difference, along each row.
    pub horizontal: &'a mut [f32],
    /// The mixed term, present for "L1-diag".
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

/// The sample constraints: flat pixel indices and the bounds each is clipped to.
pub struct Constraints<'a> {
    /// Flat indices `row * W + col`, each below H * W.
    pub indices: &'a [u32],
    /// Lower bounds, one per index.
    pub low: &'a [f32],
    /// Upper bounds, one per index (`low <= high`).
    pub high: &'a [f32],
}

/// One iteration, in place: `z` (H x W) becomes z', `ktp` (H x W, K^T p on entry) K^T p',
/// `kz` K z', `dual` p'. `sigma` and `tau` are the dual and primal steps.
#[allow(clippy::too_many_arguments)]
pub fn pdhg_step(
    height: usize,
    width: usize,
    z: &mut [f32],
    ktp: &mut [f32],
    kz: Parts<'_>,
    dual: Parts<'_>,
    constraints: &Constraints<'_>,
    sigma: f32,
    tau: f32,
) -> Result<StepRecord> {
    check_shapes(height, width, z, ktp, &kz, &dual, constraints)?;
    // z' into ktp's buffer (K^T p is not needed again until it is recomputed at the end):
    // the reference computes (K^T p * -tau) + z.
    let minus_tau = -tau;
    for (slot, &old) in ktp.iter_mut().zip(z.iter()) {
        *slot = *slot * minus_tau + old;
    }
    for ((&index, &low), &high) in constraints.indices.iter().zip(constraints.low).zip(constraints.high) {
        let slot = &mut ktp[index as usize];
        *slot = slot.max(low).min(high);
    }
    // The change, and z' moved into z. Eight running sums each: one would be a chain of
    // dependent additions, several times slower than the pass.
    let (mut change, mut norm) = (Lanes::default(), Lanes::default());
    for (olds, news) in z.chunks_mut(LANES).zip(ktp.chunks(LANES)) {
        for (lane, (old, &new)) in olds.iter_mut().zip(news).enumerate() {
            let step = f64::from(new - *old);
            change.0[lane] += step * step;
            norm.0[lane] += f64::from(new) * f64::from(new);
            *old = new;
        }
    }
    let z: &[f32] = z;
    let mut objective = Lanes::default();
    // K z' and the dual step, row by row: each row of the part is formed in ktp's buffer (free
    // until the adjoint below) as the reference's expression, then
    // t = ((-Kz + Kz') + Kz') * sigma; p = clip(p + t, -1, 1); Kz = Kz'.
    let inner = width - 2;
    for r in 0..height - 2 {
        let (top, middle, bottom) = (row(z, r, width), row(z, r + 1, width), row(z, r + 2, width));
        let news = &mut ktp[..width];
        for (((new, &t), &m), &b) in news.iter_mut().zip(top).zip(middle).zip(bottom) {
            *new = (t + b) - m - m;
        }
        let range = r * width..(r + 1) * width;
        update_row(&mut kz.vertical[range.clone()], &mut dual.vertical[range], &ktp[..width], sigma, &mut objective);
    }
    for r in 0..height {
        let line = row(z, r, width);
        let news = &mut ktp[..inner];
        for (((new, &left), &centre), &right) in news.iter_mut().zip(&line[..inner]).zip(&line[1..width - 1]).zip(&line[2..]) {
            *new = (left + right) - centre - centre;
        }
        let range = r * inner..(r + 1) * inner;
        update_row(&mut kz.horizontal[range.clone()], &mut dual.horizontal[range], &ktp[..inner], sigma, &mut objective);
    }
    let mixed = match (kz.mixed, dual.mixed) {
        (Some(kz_mixed), Some(p_mixed)) => {
            // across[r][c] = z[r][c + 2] - z[r][c]; mixed = (across[r] - across[r + 2]) * 0.5.
            for r in 0..height - 2 {
                let (top, bottom) = (row(z, r, width), row(z, r + 2, width));
                let news = &mut ktp[..inner];
                let pairs = top[2..].iter().zip(&top[..inner]).zip(bottom[2..].iter().zip(&bottom[..inner]));
                for (new, ((&tr, &tl), (&br, &bl))) in news.iter_mut().zip(pairs) {
                    *new = ((tr - tl) - (br - bl)) * 0.5;
                }
                let range = r * inner..(r + 1) * inner;
                update_row(&mut kz_mixed[range.clone()], &mut p_mixed[range], &ktp[..inner], sigma, &mut objective);
            }
            Some(&p_mixed[..])
        }
        _ => None,
    };
    adjoint(height, width, &dual.vertical[..], &dual.horizontal[..], mixed, ktp);
    Ok(StepRecord { objective: objective.sum(), change_squared: change.sum(), norm_squared: norm.sum() })
}

const LANES: usize = 8;

/// Eight running sums, added up at the end.
#[derive(Default)]
struct Lanes([f64; LANES]);

impl Lanes {
    fn sum(&self) -> f64 {
        self.0.iter().sum()
    }
}

fn row(z: &[f32], r: usize, width: usize) -> &[f32] {
    &z[r * width..][..width]
}

/// The dual step over one row of a part, `news` the row of K z'. The row's |K z'| is summed in
/// `LANES` binary32 lanes (at most W / LANES terms each) and added to the binary64 objective, so
/// that the loop vectorises.
#[inline(always)]
fn update_row(olds: &mut [f32], duals: &mut [f32], news: &[f32], sigma: f32, objective: &mut Lanes) {
    let step = |old: &mut f32, p: &mut f32, new: f32| {
        let t = ((-*old + new) + new) * sigma;
        *p = (*p + t).clamp(-1.0, 1.0);
        *old = new;
    };
    let mut sums = [0.0f32; LANES];
    let mut olds_blocks = olds.chunks_exact_mut(LANES);
    let mut duals_blocks = duals.chunks_exact_mut(LANES);
    let mut news_blocks = news.chunks_exact(LANES);
    for ((olds, duals), news) in (&mut olds_blocks).zip(&mut duals_blocks).zip(&mut news_blocks) {
        for lane in 0..LANES {
            step(&mut olds[lane], &mut duals[lane], news[lane]);
            sums[lane] += news[lane].abs();
        }
    }
    let rest = olds_blocks.into_remainder().iter_mut().zip(duals_blocks.into_remainder()).zip(news_blocks.remainder());
    for (lane, ((old, p), &new)) in rest.enumerate() {
        step(old, p, new);
        sums[lane] += new.abs();
    }
    for (total, &sum) in objective.0.iter_mut().zip(&sums) {
        *total += f64::from(sum);
    }
}

/// K^T p into `out`, row by row, each pixel's terms added in the reference's order (a vector
/// pass over the row per term): the vertical part's `+p[r], -p[r-1], -p[r-1], +p[r-2]`, then the
/// horizontal part's, then the mixed part's `+across[c-2] - across[c]`, with
/// `across[r] = 0.5 p[r] - 0.5 p[r-2]`.
fn adjoint(height: usize, width: usize, vertical: &[f32], horizontal: &[f32], mixed: Option<&[f32]>, out: &mut [f32]) {
    let inner = width - 2;
    for r in 0..height {
        let line = &mut out[r * width..][..width];
        line.fill(0.0);
        if r < height - 2 {
            add(line, row(vertical, r, width), 1.0);
        }
        if r >= 1 && r < height - 1 {
            add(line, row(vertical, r - 1, width), -1.0);
            add(line, row(vertical, r - 1, width), -1.0);
        }
        if r >= 2 {
            add(line, row(vertical, r - 2, width), 1.0);
        }
        let h = &horizontal[r * inner..][..inner];
        add(&mut line[..inner], h, 1.0);
        add(&mut line[1..width - 1], h, -1.0);
        add(&mut line[1..width - 1], h, -1.0);
        add(&mut line[2..], h, 1.0);
        if let Some(mixed) = mixed {
            // across[k] = (0 + 0.5 m[r][k]) - 0.5 m[r-2][k], the terms present; then
            // line[c] += across[c - 2] (c >= 2) and line[c] -= across[c] (c < W - 2).
            let current = (r < height - 2).then(|| &mixed[r * inner..][..inner]);
            let previous = (r >= 2).then(|| &mixed[(r - 2) * inner..][..inner]);
            for shift in [2usize, 0] {
                let slots = &mut line[shift..shift + inner];
                let sign = if shift == 2 { 1.0 } else { -1.0 };
                match (current, previous) {
                    (Some(m), Some(q)) => {
                        for ((slot, &a), &b) in slots.iter_mut().zip(m).zip(q) {
                            accumulate(slot, (0.0f32 + 0.5 * a) - 0.5 * b, sign);
                        }
                    }
                    (Some(m), None) => {
                        for (slot, &a) in slots.iter_mut().zip(m) {
                            accumulate(slot, 0.0f32 + 0.5 * a, sign);
                        }
                    }
                    (None, Some(q)) => {
                        for (slot, &b) in slots.iter_mut().zip(q) {
                            accumulate(slot, 0.0f32 - 0.5 * b, sign);
                        }
                    }
                    (None, None) => {
                        for slot in slots.iter_mut() {
                            accumulate(slot, 0.0f32, sign);
                        }
                    }
                }
            }
        }
    }
}

/// `slot += value` or `slot -= value`, as the sign says.
#[inline(always)]
fn accumulate(slot: &mut f32, value: f32, sign: f32) {
    if sign > 0.0 {
        *slot += value;
    } else {
        *slot -= value;
    }
}

/// `line += sign * part` elementwise, sign +1 or -1 (an addition or a subtraction, exactly).
#[inline(always)]
fn add(line: &mut [f32], part: &[f32], sign: f32) {
    if sign > 0.0 {
        for (slot, &v) in line.iter_mut().zip(part) {
            *slot += v;
        }
    } else {
        for (slot, &v) in line.iter_mut().zip(part) {
            *slot -= v;
        }
    }
}

fn check_shapes(
    height: usize,
    width: usize,
    z: &[f32],
    ktp: &[f32],
    kz: &Parts<'_>,
    dual: &Parts<'_>,
    constraints: &Constraints<'_>,
) -> Result<()> {
    if height < 3 || width < 3 {
        return Err(Error::InvalidSize);
    }
    let pixels = height.checked_mul(width).filter(|&n| n <= MAX_PIXELS).ok_or(Error::InvalidSize)?;
    let (vertical, horizontal, mixed) = ((height - 2) * width, height * (width - 2), (height - 2) * (width - 2));
    let parts_fit = |parts: &Parts<'_>| {
        parts.vertical.len() == vertical
            && parts.horizontal.len() == horizontal
            && parts.mixed.as_ref().map_or(true, |m| m.len() == mixed)
    };
    if z.len() != pixels || ktp.len() != pixels || !parts_fit(kz) || !parts_fit(dual) {
        return Err(Error::InvalidSize);
    }
    if kz.mixed.is_some() != dual.mixed.is_some() {
        return Err(Error::InvalidArgument);
    }
    let n = constraints.indices.len();
    if constraints.low.len() != n || constraints.high.len() != n {
        return Err(Error::InvalidSize);
    }
    if constraints.indices.iter().any(|&i| i as usize >= pixels) {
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
            let mut out = vec![0.0f32; height * width];
            adjoint(height, width, &v, &h, diag.then_some(&m[..]), &mut out);
            let dot = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(&x, &y)| f64::from(x) * f64::from(y)).sum::<f64>();
            let lhs = dot(&kv, &v) + dot(&kh, &h) + if diag { dot(&km, &m) } else { 0.0 };
            let rhs = dot(&z, &out);
            assert!((lhs - rhs).abs() <= 1e-5 * (1.0 + lhs.abs()), "{height}x{width}: {lhs} vs {rhs}");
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
        let mut ktp = vec![0.0f32; height * width];
        let (mut kv, mut kh, _) = forward(height, width, &z, false);
        let (mut pv, mut ph) = (vec![0.0f32; kv.len()], vec![0.0f32; kh.len()]);
        let constraints = Constraints { indices: &indices, low: &low, high: &high };
        let mut objectives = Vec::new();
        for _ in 0..400 {
            let record = pdhg_step(
                height,
                width,
                &mut z,
                &mut ktp,
                Parts { vertical: &mut kv, horizontal: &mut kh, mixed: None },
                Parts { vertical: &mut pv, horizontal: &mut ph, mixed: None },
                &constraints,
                10.0,
                1.0 / 320.0,
            )
            .unwrap();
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
        let (mut z, mut ktp) = (vec![0.0f32; 12], vec![0.0f32; 12]);
        let (mut kv, mut kh, mut pv, mut ph) = (vec![0.0f32; 4], vec![0.0f32; 6], vec![0.0f32; 4], vec![0.0f32; 6]);
        let constraints = Constraints { indices: &[12], low: &[0.0], high: &[0.0] };
        let step = |z: &mut [f32], ktp: &mut [f32], kv: &mut [f32], kh: &mut [f32], pv: &mut [f32], ph: &mut [f32], c: &Constraints<'_>, h: usize| {
            pdhg_step(h, 4, z, ktp, Parts { vertical: kv, horizontal: kh, mixed: None }, Parts { vertical: pv, horizontal: ph, mixed: None }, c, 1.0, 0.1)
        };
        assert_eq!(step(&mut z, &mut ktp, &mut kv, &mut kh, &mut pv, &mut ph, &constraints, 3), Err(Error::InvalidArgument));
        let fine = Constraints { indices: &[11], low: &[0.0], high: &[0.0] };
        assert!(step(&mut z, &mut ktp, &mut kv, &mut kh, &mut pv, &mut ph, &fine, 3).is_ok());
        assert_eq!(step(&mut z, &mut ktp, &mut kv, &mut kh, &mut pv, &mut ph, &fine, 2), Err(Error::InvalidSize));
        let short = Constraints { indices: &[1, 2], low: &[0.0], high: &[0.0, 0.0] };
        assert_eq!(step(&mut z, &mut ktp, &mut kv, &mut kh, &mut pv, &mut ph, &short, 3), Err(Error::InvalidSize));
    }
}
