//! C ABI of the sparsescan sampling kernel.
//!
//! Every function returns a status (`SS_OK` or an `SS_ERROR_*` code; `ss_status_message` gives
//! its text) and writes only inside the buffers it is given, each passed as a pointer and its
//! length in elements. A null pointer is accepted only with length 0. Nothing is allocated: the
//! caller owns every buffer, as on a LiDAR controller. Output arguments are written only on
//! success. The size contract is on `SS_MAX_PIXELS`, the first item of the header.
#![warn(missing_docs)]

use core::ffi::c_char;
use core::slice;
use std::panic::{catch_unwind, AssertUnwindSafe};

use sparsescan_kernel::expand::{expand_representatives, Grid};
use sparsescan_kernel::pipeline::{oracle_select, refine_knn, Refinement, Workspace};
use sparsescan_kernel::{bitmap, draw, gradient, grid, pixel_count, tau, Draw, Error, Neighbourhood, Solver};

/// The size contract of every function in this header. The largest image accepted has
/// `SS_MAX_PIXELS` = 2^32 - 1 pixels (height * width), so that every flat index fits in
/// `uint32_t`; the same bound holds for a pilot grid (nh * nw), a gradient (m) and an axis
/// (length). Every size argument is checked before any buffer is formed from a pointer, read or
/// written, and before any loop runs; a refusal returns at once, writing nothing:
/// - `SS_ERROR_SIZE`: an image side, axis length, nh, nw or m of 0, or height * width,
///   nh * nw (overflow included), m or length above `SS_MAX_PIXELS`;
/// - `SS_ERROR_BUFFER_TOO_LONG`: a buffer length above `SS_MAX_BUFFER_LEN` elements (or
///   above `PTRDIFF_MAX` bytes): no buffer the library could use is that long;
/// - `SS_ERROR_ITERATIONS`: iterations 0 or above `SS_MAX_ITERATIONS`;
/// - `SS_ERROR_COUNT`: count above the number of values it is drawn from (m, nh * nw, or
///   height * width);
/// - `SS_ERROR_BUFFER_TOO_SHORT`: a buffer shorter than the call needs (a longer one is fine:
///   only its prefix is used);
/// - `SS_ERROR_NULL`, `SS_ERROR_ALIGNMENT`: a null pointer with a non-zero length, a null output
///   argument, or a pointer misaligned for its element type.
///
/// Only then are the values read (`SS_ERROR_GRADIENT`, `SS_ERROR_PILOT`, `SS_ERROR_ARGUMENT`
/// for positions), in one pass over sizes already checked. Every loop runs over a size checked
/// first; the longest is linear in the buffers, except the exact solver's sort (M log M, only
/// where its selection's bracket misses) and the bisection's at most `SS_MAX_ITERATIONS` passes.
pub const SS_MAX_PIXELS: usize = 4294967295;
/// The most elements a buffer may be said to hold: 8 * `SS_MAX_PIXELS`, the longest S2 (the
/// 8-NN expansion of a whole grid). Longer lengths are refused with `SS_ERROR_BUFFER_TOO_LONG`.
pub const SS_MAX_BUFFER_LEN: u64 = 34359738360;
/// The most iterations a bisection may be asked for (the default is 64). No larger limit could
/// change tau: a binary64 bisection stops moving within 2200 iterations, the fixed-point one
/// within 33.
pub const SS_MAX_ITERATIONS: u32 = 4096;

/// Success.
pub const SS_OK: i32 = 0;
/// A ratio is not a finite number strictly inside (0, 1).
pub const SS_ERROR_RATIO: i32 = 1;
/// Fewer than 2 grid positions on an axis.
pub const SS_ERROR_IMAGE_TOO_SMALL: i32 = 2;
/// A buffer is shorter than the call needs.
pub const SS_ERROR_BUFFER_TOO_SHORT: i32 = 3;
/// Buffer lengths disagree with the stated sizes.
pub const SS_ERROR_SIZE_MISMATCH: i32 = 4;
/// count is larger than the number of values it is drawn from.
pub const SS_ERROR_COUNT: i32 = 5;
/// A gradient value is negative or not finite.
pub const SS_ERROR_GRADIENT: i32 = 6;
/// A pilot value is infinite.
pub const SS_ERROR_PILOT: i32 = 7;
/// iterations is 0 or above `SS_MAX_ITERATIONS`.
pub const SS_ERROR_ITERATIONS: i32 = 8;
/// The exact solver found no root.
pub const SS_ERROR_NO_ROOT: i32 = 9;
/// Unknown enumeration code, or positions not increasing inside the image.
pub const SS_ERROR_ARGUMENT: i32 = 10;
/// A size is zero, or a number of pixels or values is above `SS_MAX_PIXELS` (or overflows).
pub const SS_ERROR_SIZE: i32 = 11;
/// A null pointer with a non-zero length, or a null output argument.
pub const SS_ERROR_NULL: i32 = 12;
/// A pointer not aligned for its element type.
pub const SS_ERROR_ALIGNMENT: i32 = 13;
/// An internal failure (a bug): the call was abandoned without finishing its writes.
pub const SS_ERROR_INTERNAL: i32 = 14;
/// A buffer length is above `SS_MAX_BUFFER_LEN` elements or `PTRDIFF_MAX` bytes.
pub const SS_ERROR_BUFFER_TOO_LONG: i32 = 15;

/// Neighbourhood codes (Fig. 3): 4-NN diagonal neighbours, the corners of a square.
pub const SS_NEIGHBOURHOOD_SQUARE: u32 = 0;
/// 4-NN axial neighbours.
pub const SS_NEIGHBOURHOOD_DIAMOND: u32 = 1;
/// 8-NN.
pub const SS_NEIGHBOURHOOD_8NN: u32 = 2;
/// Deprecated (removed in the next release): `SS_NEIGHBOURHOOD_SQUARE`.
pub const SS_SHAPE_SQUARE: u32 = 0;
/// Deprecated (removed in the next release): `SS_NEIGHBOURHOOD_DIAMOND`.
pub const SS_SHAPE_DIAMOND: u32 = 1;
/// Deprecated (removed in the next release): `SS_NEIGHBOURHOOD_8NN`.
pub const SS_SHAPE_8NN: u32 = 2;
/// Bernoulli draw with SplitMix64.
pub const SS_DRAW_RANDOM: u32 = 0;
/// The K largest gradients, ties by lower index.
pub const SS_DRAW_DETERMINISTIC: u32 = 1;
/// Exact tau: integer tail sums, found by a selection (docs/kernel.md §4).
pub const SS_SOLVER_EXACT: u32 = 0;
/// Binary64 bisection.
pub const SS_SOLVER_BISECTION: u32 = 1;
/// Fixed-point (Q16/Q32) multiplication-free bisection.
pub const SS_SOLVER_FIXED: u32 = 2;

/// A solved tau.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct SsTau {
    /// tau; +inf when count is at least the number of positive gradients.
    pub tau: f64,
    /// Iterations used by the solver.
    pub iterations: u32,
    /// Fixed-point multiplier m (tau = m * 2^-16); 0 for the binary64 solvers.
    pub multiplier: u64,
}

impl From<tau::Tau> for SsTau {
    fn from(t: tau::Tau) -> Self {
        SsTau { tau: t.tau, iterations: t.iterations, multiplier: t.multiplier }
    }
}

/// Options of `ss_refine_knn`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct SsRefineOptions {
    /// K, the number of representatives aimed for (at most nh * nw).
    pub count: usize,
    /// SS_NEIGHBOURHOOD_*.
    pub neighbourhood: u32,
    /// SS_DRAW_*.
    pub draw: u32,
    /// SplitMix64 seed (ignored by the deterministic draw).
    pub seed: u64,
    /// SS_SOLVER_*.
    pub solver: u32,
    /// Iteration limit of the bisection solvers (1 to `SS_MAX_ITERATIONS`, whatever the solver).
    pub iterations: u32,
}

/// What `ss_refine_knn` produced besides its buffers.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct SsRefined {
    /// Entries of S2 written.
    pub s2_len: usize,
    /// Representatives selected.
    pub selected_count: usize,
    /// The solved tau.
    pub tau: SsTau,
}

enum Failure {
    Kernel(Error),
    Null,
    Alignment,
    TooLong,
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure::Kernel(e)
    }
}

type Outcome = Result<(), Failure>;

/// Runs `body`, turning its failure or a panic into a status code.
fn guarded(body: impl FnOnce() -> Outcome) -> i32 {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => SS_OK,
        Ok(Err(Failure::Kernel(e))) => e as i32,
        Ok(Err(Failure::Null)) => SS_ERROR_NULL,
        Ok(Err(Failure::Alignment)) => SS_ERROR_ALIGNMENT,
        Ok(Err(Failure::TooLong)) => SS_ERROR_BUFFER_TOO_LONG,
        Err(_) => SS_ERROR_INTERNAL,
    }
}

/// The most elements a buffer of `T` may be said to hold: `SS_MAX_BUFFER_LEN`, and no more than
/// `isize::MAX` bytes (a longer slice is undefined behaviour, whatever the memory behind it).
const fn max_len<T>() -> usize {
    let by_bytes = isize::MAX as usize / core::mem::size_of::<T>();
    if (SS_MAX_BUFFER_LEN as u128) < by_bytes as u128 {
        SS_MAX_BUFFER_LEN as usize
    } else {
        by_bytes
    }
}

/// Checks a buffer's pointer and length before it is formed: the length first (so that no slice
/// longer than any real buffer is ever made), then null and alignment.
fn check_buffer<T>(ptr: *const T, len: usize) -> Outcome {
    if len > max_len::<T>() {
        return Err(Failure::TooLong);
    }
    if ptr.is_null() {
        return if len == 0 { Ok(()) } else { Err(Failure::Null) };
    }
    if (ptr as usize) % core::mem::align_of::<T>() != 0 {
        return Err(Failure::Alignment);
    }
    Ok(())
}

/// # Safety
/// `ptr` must be null (then `len` must be 0) or point to `len` readable elements.
unsafe fn input<'a, T>(ptr: *const T, len: usize) -> Result<&'a [T], Failure> {
    check_buffer(ptr, len)?;
    Ok(if ptr.is_null() { &[] } else { slice::from_raw_parts(ptr, len) })
}

/// # Safety
/// `ptr` must be null (then `len` must be 0) or point to `len` writable elements.
unsafe fn output<'a, T>(ptr: *mut T, len: usize) -> Result<&'a mut [T], Failure> {
    check_buffer(ptr.cast_const(), len)?;
    Ok(if ptr.is_null() { &mut [] } else { slice::from_raw_parts_mut(ptr, len) })
}

/// The number of values of a gradient: 1 to `SS_MAX_PIXELS`, checked before its buffer is formed.
fn value_count(m: usize) -> Result<usize, Failure> {
    if m == 0 || m > SS_MAX_PIXELS {
        Err(Failure::Kernel(Error::InvalidSize))
    } else {
        Ok(m)
    }
}

/// # Safety
/// `ptr` must be null or point to one writable `T`.
unsafe fn out_arg<'a, T>(ptr: *mut T) -> Result<&'a mut T, Failure> {
    if ptr.is_null() {
        return Err(Failure::Null);
    }
    if (ptr as usize) % core::mem::align_of::<T>() != 0 {
        return Err(Failure::Alignment);
    }
    Ok(&mut *ptr)
}

/// The text of a status code (a static NUL-terminated string; never null).
#[no_mangle]
pub extern "C" fn ss_status_message(status: i32) -> *const c_char {
    let text: &'static [u8] = match status {
        SS_OK => b"ok\0",
        SS_ERROR_RATIO => b"ratio must be a finite number in (0, 1)\0",
        SS_ERROR_IMAGE_TOO_SMALL => b"image too small: fewer than 2 grid positions on an axis\0",
        SS_ERROR_BUFFER_TOO_SHORT => b"a buffer is shorter than the call needs\0",
        SS_ERROR_SIZE_MISMATCH => b"buffer lengths disagree with the stated sizes\0",
        SS_ERROR_COUNT => b"count must be at most the number of pixels\0",
        SS_ERROR_GRADIENT => b"gradient values must be finite and non-negative\0",
        SS_ERROR_PILOT => b"pilot values must be finite or NaN (a no-return)\0",
        SS_ERROR_ITERATIONS => b"iterations must be between 1 and 4096\0",
        SS_ERROR_NO_ROOT => b"the exact tau solver found no root\0",
        SS_ERROR_ARGUMENT => b"unknown neighbourhood/draw/solver code, or positions not increasing inside the image\0",
        SS_ERROR_SIZE => b"sizes must be positive and at most 2^32 - 1 pixels or values\0",
        SS_ERROR_NULL => b"null pointer with a non-zero length, or a null output argument\0",
        SS_ERROR_ALIGNMENT => b"pointer not aligned for its element type\0",
        SS_ERROR_INTERNAL => b"internal error (a bug in sparsescan)\0",
        SS_ERROR_BUFFER_TOO_LONG => b"a buffer length is above SS_MAX_BUFFER_LEN elements or PTRDIFF_MAX bytes\0",
        _ => b"unknown status code\0",
    };
    text.as_ptr().cast()
}

/// Number of grid positions on an axis of `length` pixels at `ratio` (docs/kernel.md §1), found
/// in at most 33 steps whatever the length.
///
/// Refused: `count` null (`SS_ERROR_NULL`); `length` 0 or above `SS_MAX_PIXELS`
/// (`SS_ERROR_SIZE`); `ratio` not inside (0, 1) (`SS_ERROR_RATIO`).
///
/// # Safety
/// `count` must be null or point to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn ss_grid_len(length: usize, ratio: f64, count: *mut usize) -> i32 {
    guarded(|| {
        let count = out_arg(count)?;
        *count = grid::grid_len(length, ratio)?;
        Ok(())
    })
}

/// Grid positions `floor(0.5*step + i*step)` on an axis of `length` pixels into `out`
/// (`out_len` elements); their number goes to `written`.
///
/// Refused: `written` null (`SS_ERROR_NULL`); `out_len` above `SS_MAX_BUFFER_LEN`
/// (`SS_ERROR_BUFFER_TOO_LONG`); `out` null with `out_len` > 0 or misaligned; `length` 0 or above
/// `SS_MAX_PIXELS` (`SS_ERROR_SIZE`); `ratio` not inside (0, 1) (`SS_ERROR_RATIO`); `out_len`
/// below `ss_grid_len` (`SS_ERROR_BUFFER_TOO_SHORT`).
///
/// # Safety
/// `out` must point to `out_len` writable `uint32_t` (or be null with 0); `written` to a `size_t`.
#[no_mangle]
pub unsafe extern "C" fn ss_grid_positions(
    length: usize,
    ratio: f64,
    out: *mut u32,
    out_len: usize,
    written: *mut usize,
) -> i32 {
    guarded(|| {
        let written = out_arg(written)?;
        let out = output(out, out_len)?;
        *written = grid::grid_positions(length, ratio, out)?;
        Ok(())
    })
}

/// Gradient magnitude of the `height` x `width` image `x` (row-major, NaN = no return: unknown,
/// treated like the outside of the image, docs/kernel.md §2) into `out`.
///
/// Refused: `height` or `width` 0, or `height * width` above `SS_MAX_PIXELS` or overflowing
/// (`SS_ERROR_SIZE`, before `x` is read); `out_len` above `SS_MAX_BUFFER_LEN`
/// (`SS_ERROR_BUFFER_TOO_LONG`); a null or misaligned buffer; `out_len` below `height * width`
/// (`SS_ERROR_BUFFER_TOO_SHORT`); an infinite value in `x` (`SS_ERROR_PILOT`).
///
/// # Safety
/// `x` must point to `height*width` doubles; `out` to `out_len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn ss_gradient_magnitude(
    x: *const f64,
    height: usize,
    width: usize,
    out: *mut f64,
    out_len: usize,
) -> i32 {
    guarded(|| {
        let n = pixel_count(height, width)?;
        let x = input(x, n)?;
        let out = output(out, out_len)?;
        gradient::gradient_magnitude(x, height, width, out)?;
        Ok(())
    })
}

/// tau for `count` representatives among the `m` gradients `a` (docs/kernel.md §4, §4b).
/// `scratch` holds `scratch_len` >= m words.
///
/// Refused: `result` null; `m` 0 or above `SS_MAX_PIXELS` (`SS_ERROR_SIZE`, before `a` is read);
/// `scratch_len` above `SS_MAX_BUFFER_LEN` (`SS_ERROR_BUFFER_TOO_LONG`); a null or misaligned
/// buffer; an unknown `solver` (`SS_ERROR_ARGUMENT`); `count` above `m` (`SS_ERROR_COUNT`);
/// `iterations` 0 or above `SS_MAX_ITERATIONS` (`SS_ERROR_ITERATIONS`); `scratch_len` below `m`
/// (`SS_ERROR_BUFFER_TOO_SHORT`); then a negative or non-finite gradient (`SS_ERROR_GRADIENT`).
///
/// # Safety
/// Pointers must be valid for the stated lengths; `result` must point to an `SsTau`.
#[no_mangle]
pub unsafe extern "C" fn ss_solve_tau(
    a: *const f64,
    m: usize,
    count: usize,
    solver: u32,
    iterations: u32,
    scratch: *mut u64,
    scratch_len: usize,
    result: *mut SsTau,
) -> i32 {
    guarded(|| {
        let result = out_arg(result)?;
        let a = input(a, value_count(m)?)?;
        let scratch = output(scratch, scratch_len)?;
        let solver = Solver::from_code(solver)?;
        *result = tau::solve_tau(a, count, solver, iterations, scratch)?.into();
        Ok(())
    })
}

/// The representatives among the `m` gradients `a` into the bitmap `selected` (bit j = byte j/8,
/// bit j%8, least significant first; `selected_len` >= ceil(m/8) bytes).
///
/// Refused as `ss_solve_tau`, and also: `selected_len` above `SS_MAX_BUFFER_LEN`
/// (`SS_ERROR_BUFFER_TOO_LONG`) or below `ss_bitmap_bytes(m)` (`SS_ERROR_BUFFER_TOO_SHORT`); an
/// unknown `draw_code` (`SS_ERROR_ARGUMENT`).
///
/// # Safety
/// Pointers must be valid for the stated lengths; `result` must point to an `SsTau`.
#[no_mangle]
#[allow(clippy::too_many_arguments)] // a C function takes its buffers as (pointer, length) pairs
pub unsafe extern "C" fn ss_select_representatives(
    a: *const f64,
    m: usize,
    count: usize,
    draw_code: u32,
    seed: u64,
    solver: u32,
    iterations: u32,
    scratch: *mut u64,
    scratch_len: usize,
    selected: *mut u8,
    selected_len: usize,
    result: *mut SsTau,
) -> i32 {
    guarded(|| {
        let result = out_arg(result)?;
        let a = input(a, value_count(m)?)?;
        let scratch = output(scratch, scratch_len)?;
        let selected = output(selected, selected_len)?;
        let draw = Draw::from_code(draw_code, seed)?;
        let solver = Solver::from_code(solver)?;
        *result = draw::select_representatives(a, count, draw, solver, iterations, scratch, selected)?.into();
        Ok(())
    })
}

/// The k-NN expansion S2 of the representatives in `selected` (nh*nw bits) on the grid
/// `rows` x `cols` of a `height` x `width` image, as flat indices into `out`; their number goes
/// to `written`. `out_len` must be at least k times the number of representatives.
///
/// Refused: `written` null; `height * width` or `nh * nw` with a zero side, above
/// `SS_MAX_PIXELS` or overflowing (`SS_ERROR_SIZE`, before any buffer is formed);
/// `selected_len` or `out_len` above `SS_MAX_BUFFER_LEN` (`SS_ERROR_BUFFER_TOO_LONG`); a null or
/// misaligned buffer; positions not strictly increasing inside the image, or an unknown
/// `neighbourhood` (`SS_ERROR_ARGUMENT`); `selected_len` below `ss_bitmap_bytes(nh * nw)` or
/// `out_len` below k times the representatives (`SS_ERROR_BUFFER_TOO_SHORT`).
///
/// # Safety
/// Pointers must be valid for the stated lengths; `written` must point to a `size_t`.
#[no_mangle]
#[allow(clippy::too_many_arguments)] // a C function takes its buffers as (pointer, length) pairs
pub unsafe extern "C" fn ss_expand_representatives(
    selected: *const u8,
    selected_len: usize,
    rows: *const u32,
    nh: usize,
    cols: *const u32,
    nw: usize,
    height: usize,
    width: usize,
    neighbourhood: u32,
    out: *mut u32,
    out_len: usize,
    written: *mut usize,
) -> i32 {
    guarded(|| {
        let written = out_arg(written)?;
        pixel_count(height, width)?;
        pixel_count(nh, nw)?;
        let (selected, rows, cols) = (input(selected, selected_len)?, input(rows, nh)?, input(cols, nw)?);
        let out = output(out, out_len)?;
        let grid = Grid::new(rows, cols, height, width)?;
        *written = expand_representatives(selected, &grid, Neighbourhood::from_code(neighbourhood)?, out)?;
        Ok(())
    })
}

/// The refinement stage of the proposed sampler (Alg. 1): gradient of the pilot image `x1`
/// (nh*nw values in raster order), representatives into `selected`, k-NN expansion into `s2`.
/// `gradient_scratch` and `key_scratch` hold at least nh*nw elements; `s2_len` at least k times
/// the number of representatives drawn (nh*nw*k always suffices).
///
/// Refused: `result` or `options` null; `height * width` or `nh * nw` with a zero side, above
/// `SS_MAX_PIXELS` or overflowing (`SS_ERROR_SIZE`, before any buffer is formed); a buffer
/// length above `SS_MAX_BUFFER_LEN` (`SS_ERROR_BUFFER_TOO_LONG`); a null or misaligned buffer;
/// an unknown neighbourhood, draw or solver code, or positions not strictly increasing inside
/// the image (`SS_ERROR_ARGUMENT`); a scratch buffer below nh*nw or `selected_len` below
/// `ss_bitmap_bytes(nh * nw)` (`SS_ERROR_BUFFER_TOO_SHORT`); `options.count` above nh*nw
/// (`SS_ERROR_COUNT`); `options.iterations` 0 or above `SS_MAX_ITERATIONS`
/// (`SS_ERROR_ITERATIONS`); then an infinite pilot value (`SS_ERROR_PILOT`), and, once the
/// representatives are drawn, `s2_len` below k times their number (`SS_ERROR_BUFFER_TOO_SHORT`).
///
/// # Safety
/// Pointers must be valid for the stated lengths; `options` and `result` must be valid.
#[no_mangle]
#[allow(clippy::too_many_arguments)] // a C function takes its buffers as (pointer, length) pairs
pub unsafe extern "C" fn ss_refine_knn(
    x1: *const f64,
    rows: *const u32,
    nh: usize,
    cols: *const u32,
    nw: usize,
    height: usize,
    width: usize,
    options: *const SsRefineOptions,
    gradient_scratch: *mut f64,
    gradient_len: usize,
    key_scratch: *mut u64,
    key_len: usize,
    selected: *mut u8,
    selected_len: usize,
    s2: *mut u32,
    s2_len: usize,
    result: *mut SsRefined,
) -> i32 {
    guarded(|| {
        let result = out_arg(result)?;
        if options.is_null() {
            return Err(Failure::Null);
        }
        if (options as usize) % core::mem::align_of::<SsRefineOptions>() != 0 {
            return Err(Failure::Alignment);
        }
        let options = *options;
        pixel_count(height, width)?;
        let m = pixel_count(nh, nw)?;
        let (x1, rows, cols) = (input(x1, m)?, input(rows, nh)?, input(cols, nw)?);
        let work = Workspace { gradient: output(gradient_scratch, gradient_len)?, keys: output(key_scratch, key_len)? };
        let selected = output(selected, selected_len)?;
        let s2 = output(s2, s2_len)?;
        let grid = Grid::new(rows, cols, height, width)?;
        let refinement = Refinement {
            count: options.count,
            neighbourhood: Neighbourhood::from_code(options.neighbourhood)?,
            draw: Draw::from_code(options.draw, options.seed)?,
            solver: Solver::from_code(options.solver)?,
            iterations: options.iterations,
        };
        let refined = refine_knn(x1, &grid, &refinement, work, selected, s2)?;
        *result = SsRefined { s2_len: refined.s2_len, selected_count: refined.selected_count, tau: refined.tau.into() };
        Ok(())
    })
}

/// The oracle (ref. 12 of the paper): `count` representatives drawn on the gradient of the full
/// `height` x `width` depth map into `selected` (N bits). Scratch buffers hold at least N
/// elements.
///
/// Refused: `result` null; `height` or `width` 0, or `height * width` above `SS_MAX_PIXELS` or
/// overflowing (`SS_ERROR_SIZE`, before `depth` is read); a buffer length above
/// `SS_MAX_BUFFER_LEN` (`SS_ERROR_BUFFER_TOO_LONG`); a null or misaligned buffer; an unknown draw
/// or solver code (`SS_ERROR_ARGUMENT`); a scratch buffer below N or `selected_len` below
/// `ss_bitmap_bytes(N)` (`SS_ERROR_BUFFER_TOO_SHORT`); `count` above N (`SS_ERROR_COUNT`);
/// `iterations` 0 or above `SS_MAX_ITERATIONS` (`SS_ERROR_ITERATIONS`); then an infinite depth
/// value (`SS_ERROR_PILOT`).
///
/// # Safety
/// Pointers must be valid for the stated lengths; `result` must point to an `SsTau`.
#[no_mangle]
#[allow(clippy::too_many_arguments)] // a C function takes its buffers as (pointer, length) pairs
pub unsafe extern "C" fn ss_oracle_select(
    depth: *const f64,
    height: usize,
    width: usize,
    count: usize,
    draw_code: u32,
    seed: u64,
    solver: u32,
    iterations: u32,
    gradient_scratch: *mut f64,
    gradient_len: usize,
    key_scratch: *mut u64,
    key_len: usize,
    selected: *mut u8,
    selected_len: usize,
    result: *mut SsTau,
) -> i32 {
    guarded(|| {
        let result = out_arg(result)?;
        let n = pixel_count(height, width)?;
        let depth = input(depth, n)?;
        let work = Workspace { gradient: output(gradient_scratch, gradient_len)?, keys: output(key_scratch, key_len)? };
        let selected = output(selected, selected_len)?;
        let draw = Draw::from_code(draw_code, seed)?;
        let solver = Solver::from_code(solver)?;
        *result = oracle_select(depth, height, width, count, draw, solver, iterations, work, selected)?.into();
        Ok(())
    })
}

/// Bytes of a bitmap of `bits` bits (the S_eta storage of eq. 31: ceil(bits / 8)). Defined for
/// every `bits` (no overflow); a call refuses bitmaps of more than `SS_MAX_PIXELS` bits anyway.
#[no_mangle]
pub extern "C" fn ss_bitmap_bytes(bits: usize) -> usize {
    bitmap::bitmap_bytes(bits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn generated_header() -> String {
        let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
        let mut bytes = Vec::new();
        cbindgen::Builder::new()
            .with_crate(&crate_dir)
            .with_config(config)
            .generate()
            .expect("cbindgen failed")
            .write(&mut bytes);
        String::from_utf8(bytes).expect("header is UTF-8")
    }

    fn header_path() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../include/sparsescan.h")
    }

    #[test]
    fn committed_header_is_up_to_date() {
        let committed = std::fs::read_to_string(header_path()).unwrap_or_default();
        assert!(
            committed == generated_header(),
            "native/include/sparsescan.h is stale: run `cargo test -p sparsescan-ffi -- --ignored regenerate_header`"
        );
    }

    #[test]
    #[ignore = "writes native/include/sparsescan.h"]
    fn regenerate_header() {
        std::fs::write(header_path(), generated_header()).unwrap();
    }

    #[test]
    fn codes_agree_with_the_kernel() {
        let errors = [
            (SS_ERROR_RATIO, Error::RatioOutOfRange),
            (SS_ERROR_IMAGE_TOO_SMALL, Error::ImageTooSmall),
            (SS_ERROR_BUFFER_TOO_SHORT, Error::BufferTooShort),
            (SS_ERROR_SIZE_MISMATCH, Error::SizeMismatch),
            (SS_ERROR_COUNT, Error::CountOutOfRange),
            (SS_ERROR_GRADIENT, Error::InvalidGradient),
            (SS_ERROR_PILOT, Error::InvalidPilot),
            (SS_ERROR_ITERATIONS, Error::InvalidIterations),
            (SS_ERROR_NO_ROOT, Error::NoRoot),
            (SS_ERROR_ARGUMENT, Error::InvalidArgument),
            (SS_ERROR_SIZE, Error::InvalidSize),
        ];
        for (code, error) in errors {
            assert_eq!(code, error as i32);
            let text = unsafe { std::ffi::CStr::from_ptr(ss_status_message(code)) };
            assert_eq!(text.to_str().unwrap(), error.message());
        }
        assert_eq!(Neighbourhood::from_code(SS_NEIGHBOURHOOD_SQUARE), Ok(Neighbourhood::Square));
        assert_eq!(Neighbourhood::from_code(SS_NEIGHBOURHOOD_DIAMOND), Ok(Neighbourhood::Diamond));
        assert_eq!(Neighbourhood::from_code(SS_NEIGHBOURHOOD_8NN), Ok(Neighbourhood::EightNn));
        assert_eq!(
            [SS_SHAPE_SQUARE, SS_SHAPE_DIAMOND, SS_SHAPE_8NN],
            [SS_NEIGHBOURHOOD_SQUARE, SS_NEIGHBOURHOOD_DIAMOND, SS_NEIGHBOURHOOD_8NN]
        );
        assert_eq!(Solver::from_code(SS_SOLVER_EXACT), Ok(Solver::Exact));
        assert_eq!(Solver::from_code(SS_SOLVER_BISECTION), Ok(Solver::Bisection));
        assert_eq!(Solver::from_code(SS_SOLVER_FIXED), Ok(Solver::Fixed));
        assert_eq!(Draw::from_code(SS_DRAW_RANDOM, 5), Ok(Draw::Random { seed: 5 }));
        assert_eq!(Draw::from_code(SS_DRAW_DETERMINISTIC, 5), Ok(Draw::Deterministic));
    }

    #[test]
    fn limits_agree_with_the_kernel() {
        assert_eq!(SS_MAX_PIXELS, sparsescan_kernel::MAX_PIXELS);
        assert_eq!(SS_MAX_ITERATIONS, sparsescan_kernel::MAX_ITERATIONS);
        // The longest buffer any call uses: the 8-NN S2 of a whole grid of SS_MAX_PIXELS.
        assert_eq!(SS_MAX_BUFFER_LEN, 8 * SS_MAX_PIXELS as u64);
        let text = unsafe { std::ffi::CStr::from_ptr(ss_status_message(SS_ERROR_BUFFER_TOO_LONG)) };
        assert!(text.to_str().unwrap().contains("SS_MAX_BUFFER_LEN"));
        // The codes of the C ABI's own refusals follow the kernel's (1 to 11).
        assert!([SS_ERROR_NULL, SS_ERROR_ALIGNMENT, SS_ERROR_INTERNAL, SS_ERROR_BUFFER_TOO_LONG].iter().all(|&c| c > Error::InvalidSize as i32));
    }

    #[test]
    fn buffer_lengths_are_checked_before_the_buffer_is_formed() {
        let limit = if cfg!(target_pointer_width = "64") { SS_MAX_BUFFER_LEN as usize } else { isize::MAX as usize };
        let p = core::ptr::NonNull::<u8>::dangling().as_ptr().cast_const();
        assert!(check_buffer(p, limit.min(isize::MAX as usize)).is_ok());
        assert!(matches!(check_buffer(p, limit + 1), Err(Failure::TooLong)));
        assert!(matches!(check_buffer(p, usize::MAX), Err(Failure::TooLong)));
        // Bytes bound the length too: no slice may span more than isize::MAX bytes.
        assert!(max_len::<f64>() <= isize::MAX as usize / 8);
        assert!(matches!(check_buffer(core::ptr::NonNull::<f64>::dangling().as_ptr().cast_const(), usize::MAX / 8), Err(Failure::TooLong)));
        assert!(matches!(check_buffer(core::ptr::null::<u32>(), usize::MAX), Err(Failure::TooLong)));
        assert!(matches!(check_buffer(core::ptr::null::<u32>(), 3), Err(Failure::Null)));
        assert!(check_buffer(core::ptr::null::<u32>(), 0).is_ok());
    }

    /// A pointer that may not be read (it points at nothing): each call below must refuse
    /// before it forms a buffer from it, or the sanitizers and Miri would see it.
    fn nowhere<T>() -> *mut T {
        core::ptr::NonNull::dangling().as_ptr()
    }

    const HUGE_SIDES: [(usize, usize); 6] =
        [(0, 5), (5, 0), (65_536, 65_536), (1, SS_MAX_PIXELS + 1), (usize::MAX, 2), (usize::MAX, usize::MAX)];

    #[test]
    fn grid_sizes_are_refused_at_once() {
        let mut n = 7usize;
        let mut out = [0u32; 4];
        unsafe {
            // The case: was one iteration per grid position.
            assert_eq!(ss_grid_len(usize::MAX, 0.5, &mut n), SS_ERROR_SIZE);
            assert_eq!(ss_grid_len(SS_MAX_PIXELS + 1, 0.5, &mut n), SS_ERROR_SIZE);
            assert_eq!(ss_grid_len(0, 0.5, &mut n), SS_ERROR_SIZE);
            assert_eq!(n, 7, "written on a refusal");
            assert_eq!(ss_grid_len(SS_MAX_PIXELS, 0.5, &mut n), SS_OK);
            assert_eq!(n, 3_037_000_499);
            assert_eq!(ss_grid_positions(usize::MAX, 0.5, out.as_mut_ptr(), 4, &mut n), SS_ERROR_SIZE);
            assert_eq!(ss_grid_positions(0, 0.5, out.as_mut_ptr(), 4, &mut n), SS_ERROR_SIZE);
            // The case: a slice of SIZE_MAX elements was formed (UB).
            assert_eq!(ss_grid_positions(25, 0.1, out.as_mut_ptr(), usize::MAX, &mut n), SS_ERROR_BUFFER_TOO_LONG);
            assert_eq!(ss_grid_positions(25, 0.1, nowhere(), SS_MAX_BUFFER_LEN as usize + 1, &mut n), SS_ERROR_BUFFER_TOO_LONG);
            assert_eq!(ss_grid_positions(SS_MAX_PIXELS, 0.5, out.as_mut_ptr(), 4, &mut n), SS_ERROR_BUFFER_TOO_SHORT);
        }
    }

    #[test]
    fn gradient_sizes_are_refused_before_the_image_is_read() {
        let x = [0.0f64; 4];
        let mut out = [9.0f64; 4];
        unsafe {
            for (height, width) in HUGE_SIDES {
                assert_eq!(ss_gradient_magnitude(nowhere(), height, width, out.as_mut_ptr(), 4), SS_ERROR_SIZE, "{height}x{width}");
            }
            // The case.
            assert_eq!(ss_gradient_magnitude(x.as_ptr(), 2, 2, out.as_mut_ptr(), usize::MAX), SS_ERROR_BUFFER_TOO_LONG);
            assert_eq!(ss_gradient_magnitude(x.as_ptr(), 2, 2, out.as_mut_ptr(), usize::MAX / 8), SS_ERROR_BUFFER_TOO_LONG);
            assert_eq!(ss_gradient_magnitude(x.as_ptr(), 2, 2, out.as_mut_ptr(), 3), SS_ERROR_BUFFER_TOO_SHORT);
            assert_eq!(out, [9.0; 4]);
            assert_eq!(ss_gradient_magnitude(x.as_ptr(), 2, 2, out.as_mut_ptr(), 4), SS_OK);
        }
    }

    #[test]
    fn gradient_counts_lengths_and_iterations_are_refused_before_a_value_is_read() {
        let a = [0.5f64, 0.25, 0.125, 1.0];
        let mut scratch = [0u64; 4];
        let mut selected = [0xAAu8; 1];
        let mut t = SsTau { tau: -1.0, iterations: 7, multiplier: 7 };
        unsafe {
            for m in [0, SS_MAX_PIXELS + 1, usize::MAX] {
                assert_eq!(ss_solve_tau(nowhere(), m, 1, 0, 64, scratch.as_mut_ptr(), 4, &mut t), SS_ERROR_SIZE, "{m}");
                assert_eq!(
                    ss_select_representatives(nowhere(), m, 1, 0, 1, 0, 64, scratch.as_mut_ptr(), 4, selected.as_mut_ptr(), 1, &mut t),
                    SS_ERROR_SIZE
                );
            }
            for count in [5, usize::MAX] {
                assert_eq!(ss_solve_tau(a.as_ptr(), 4, count, 0, 64, scratch.as_mut_ptr(), 4, &mut t), SS_ERROR_COUNT);
            }
            for iterations in [0, SS_MAX_ITERATIONS + 1, u32::MAX] {
                for solver in [SS_SOLVER_EXACT, SS_SOLVER_BISECTION, SS_SOLVER_FIXED] {
                    assert_eq!(ss_solve_tau(a.as_ptr(), 4, 1, solver, iterations, scratch.as_mut_ptr(), 4, &mut t), SS_ERROR_ITERATIONS);
                    assert_eq!(
                        ss_select_representatives(a.as_ptr(), 4, 1, 0, 1, solver, iterations, scratch.as_mut_ptr(), 4, selected.as_mut_ptr(), 1, &mut t),
                        SS_ERROR_ITERATIONS
                    );
                }
            }
            assert_eq!(ss_solve_tau(a.as_ptr(), 4, 1, 0, 64, scratch.as_mut_ptr(), usize::MAX, &mut t), SS_ERROR_BUFFER_TOO_LONG);
            assert_eq!(
                ss_select_representatives(a.as_ptr(), 4, 1, 0, 1, 0, 64, scratch.as_mut_ptr(), 4, selected.as_mut_ptr(), usize::MAX, &mut t),
                SS_ERROR_BUFFER_TOO_LONG
            );
            assert_eq!(
                ss_select_representatives(a.as_ptr(), 4, 1, 0, 1, 0, 64, scratch.as_mut_ptr(), 3, selected.as_mut_ptr(), 1, &mut t),
                SS_ERROR_BUFFER_TOO_SHORT
            );
            // Sizes first: a bad count is reported before the gradient's bad value is read.
            let bad = [0.5, f64::NAN, 0.5, 0.5];
            assert_eq!(ss_solve_tau(bad.as_ptr(), 4, 9, 0, 64, scratch.as_mut_ptr(), 4, &mut t), SS_ERROR_COUNT);
            assert_eq!(ss_solve_tau(bad.as_ptr(), 4, 1, 0, 64, scratch.as_mut_ptr(), 4, &mut t), SS_ERROR_GRADIENT);
            assert_eq!((t.tau, t.iterations, t.multiplier), (-1.0, 7, 7), "written on a refusal");
            assert_eq!(selected, [0xAA], "written on a refusal");
            assert_eq!(ss_solve_tau(a.as_ptr(), 4, 1, 1, SS_MAX_ITERATIONS, scratch.as_mut_ptr(), 4, &mut t), SS_OK);
        }
    }

    #[test]
    fn grid_and_image_sizes_of_the_expansion_and_refinement_are_refused_first() {
        let (rows, cols) = ([1u32, 4], [1u32, 4]);
        let selected = [0b0001u8];
        let mut out = [99u32; 16];
        let mut n = 5usize;
        let options = SsRefineOptions { count: 1, neighbourhood: 0, draw: 1, seed: 0, solver: 0, iterations: 64 };
        let x1 = [0.0, 1.0, 0.0, 1.0];
        let (mut gradient, mut keys, mut bits) = ([0.0f64; 4], [0u64; 4], [0u8; 1]);
        let mut refined = SsRefined::default();
        // Raw pointers, so that the closures below hold no borrow of the buffers.
        let (out_ptr, gradient_ptr, keys_ptr, bits_ptr) = (out.as_mut_ptr(), gradient.as_mut_ptr(), keys.as_mut_ptr(), bits.as_mut_ptr());
        unsafe {
            let expand = |selected_len: usize, nh: usize, nw: usize, height: usize, width: usize, out_ptr: *mut u32, out_len: usize, n: &mut usize| {
                let (r, c) = if nh == 2 && nw == 2 { (rows.as_ptr(), cols.as_ptr()) } else { (nowhere::<u32>().cast_const(), nowhere::<u32>().cast_const()) };
                ss_expand_representatives(selected.as_ptr(), selected_len, r, nh, c, nw, height, width, 0, out_ptr, out_len, n)
            };
            let refine = |nh: usize, nw: usize, height: usize, width: usize, options: &SsRefineOptions, lens: [usize; 4], refined: &mut SsRefined| {
                let (r, c, x) = if nh == 2 && nw == 2 {
                    (rows.as_ptr(), cols.as_ptr(), x1.as_ptr())
                } else {
                    (nowhere::<u32>().cast_const(), nowhere::<u32>().cast_const(), nowhere::<f64>().cast_const())
                };
                ss_refine_knn(
                    x, r, nh, c, nw, height, width, options,
                    gradient_ptr, lens[0], keys_ptr, lens[1], bits_ptr, lens[2], out_ptr, lens[3], refined,
                )
            };
            let fine = [4, 4, 1, 16];
            for (a, b) in HUGE_SIDES {
                assert_eq!(expand(1, a, b, 7, 7, out_ptr, 16, &mut n), SS_ERROR_SIZE, "grid {a}x{b}");
                assert_eq!(expand(1, 2, 2, a, b, out_ptr, 16, &mut n), SS_ERROR_SIZE, "image {a}x{b}");
                assert_eq!(refine(a, b, 7, 7, &options, fine, &mut refined), SS_ERROR_SIZE, "grid {a}x{b}");
                assert_eq!(refine(2, 2, a, b, &options, fine, &mut refined), SS_ERROR_SIZE, "image {a}x{b}");
            }
            assert_eq!(expand(usize::MAX, 2, 2, 7, 7, out_ptr, 16, &mut n), SS_ERROR_BUFFER_TOO_LONG);
            assert_eq!(expand(1, 2, 2, 7, 7, out_ptr, usize::MAX, &mut n), SS_ERROR_BUFFER_TOO_LONG);
            for (i, too_long) in [usize::MAX / 8, usize::MAX / 8, usize::MAX, usize::MAX / 4].into_iter().enumerate() {
                let mut lens = fine;
                lens[i] = too_long;
                assert_eq!(refine(2, 2, 7, 7, &options, lens, &mut refined), SS_ERROR_BUFFER_TOO_LONG, "buffer {i}");
            }
            let mut bad = options;
            bad.iterations = SS_MAX_ITERATIONS + 1;
            assert_eq!(refine(2, 2, 7, 7, &bad, fine, &mut refined), SS_ERROR_ITERATIONS);
            bad = options;
            bad.count = usize::MAX;
            assert_eq!(refine(2, 2, 7, 7, &bad, fine, &mut refined), SS_ERROR_COUNT);
            assert_eq!(out, [99; 16], "written on a refusal");
            assert_eq!(n, 5, "written on a refusal");
            assert_eq!(expand(1, 2, 2, 7, 7, out_ptr, 16, &mut n), SS_OK);
            assert_eq!(&out[..n], &[0, 2, 14, 16]);
            assert_eq!(refine(2, 2, 7, 7, &options, fine, &mut refined), SS_OK);
            assert_eq!(refined.selected_count, 1);
        }
    }

    #[test]
    fn oracle_sizes_are_refused_before_the_depth_map_is_read() {
        let depth = [0.0, 1.0, 0.0, 1.0];
        let (mut gradient, mut keys, mut bits) = ([0.0f64; 4], [0u64; 4], [0u8; 1]);
        let mut t = SsTau::default();
        let (gradient_ptr, keys_ptr, bits_ptr) = (gradient.as_mut_ptr(), keys.as_mut_ptr(), bits.as_mut_ptr());
        unsafe {
            let oracle = |depth: *const f64, height: usize, width: usize, count: usize, iterations: u32, lens: [usize; 3], t: &mut SsTau| {
                ss_oracle_select(
                    depth, height, width, count, 0, 1, 0, iterations,
                    gradient_ptr, lens[0], keys_ptr, lens[1], bits_ptr, lens[2], t,
                )
            };
            for (height, width) in HUGE_SIDES {
                assert_eq!(oracle(nowhere(), height, width, 1, 64, [4, 4, 1], &mut t), SS_ERROR_SIZE, "{height}x{width}");
            }
            for (i, too_long) in [usize::MAX / 8, usize::MAX / 8, usize::MAX].into_iter().enumerate() {
                let mut lens = [4, 4, 1];
                lens[i] = too_long;
                assert_eq!(oracle(depth.as_ptr(), 2, 2, 1, 64, lens, &mut t), SS_ERROR_BUFFER_TOO_LONG, "buffer {i}");
            }
            assert_eq!(oracle(depth.as_ptr(), 2, 2, 5, 64, [4, 4, 1], &mut t), SS_ERROR_COUNT);
            assert_eq!(oracle(depth.as_ptr(), 2, 2, 1, SS_MAX_ITERATIONS + 1, [4, 4, 1], &mut t), SS_ERROR_ITERATIONS);
            assert_eq!(oracle(depth.as_ptr(), 2, 2, 1, 0, [4, 4, 1], &mut t), SS_ERROR_ITERATIONS);
            assert_eq!(oracle(depth.as_ptr(), 2, 2, 1, 64, [4, 3, 1], &mut t), SS_ERROR_BUFFER_TOO_SHORT);
            assert_eq!(bits, [0], "written on a refusal");
            assert_eq!(oracle(depth.as_ptr(), 2, 2, 1, 64, [4, 4, 1], &mut t), SS_OK);
        }
        assert_eq!(ss_bitmap_bytes(usize::MAX), usize::MAX / 8 + 1);
    }

    #[test]
    fn null_and_short_buffers_are_refused() {
        let mut written = 0usize;
        unsafe {
            assert_eq!(ss_grid_positions(25, 0.1, core::ptr::null_mut(), 8, &mut written), SS_ERROR_NULL);
            let mut out = [0u32; 2];
            assert_eq!(ss_grid_positions(25, 0.1, out.as_mut_ptr(), 2, &mut written), SS_ERROR_BUFFER_TOO_SHORT);
            assert_eq!(ss_grid_positions(25, 1.5, out.as_mut_ptr(), 2, &mut written), SS_ERROR_RATIO);
            assert_eq!(ss_grid_positions(25, 0.1, out.as_mut_ptr(), 2, core::ptr::null_mut()), SS_ERROR_NULL);
            let a = [0.5f64; 4];
            let mut scratch = [0u64; 4];
            let mut t = SsTau::default();
            let misaligned = (scratch.as_mut_ptr() as *mut u8).add(1) as *mut u64;
            assert_eq!(ss_solve_tau(a.as_ptr(), 4, 1, 0, 64, misaligned, 3, &mut t), SS_ERROR_ALIGNMENT);
            assert_eq!(ss_solve_tau(a.as_ptr(), 4, 1, 7, 64, scratch.as_mut_ptr(), 4, &mut t), SS_ERROR_ARGUMENT);
        }
    }
}
