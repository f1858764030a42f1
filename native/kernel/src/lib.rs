//! The k-NN expanding sampling kernel of Nguyen, Kim and Lee (IEEE TCSVT 2020), as it would run on
//! a LiDAR controller: `no_std`, no allocation, every buffer supplied by the caller, linear time
//! except for the selections of the exact tau solver ([`exact`]) and of the deterministic draw
//! (quickselects: linear in expectation, a heapsort bounding the worst case by M log M).
//!
//! The arithmetic follows `docs/kernel.md` operation for operation, so that the numpy reference
//! (`engine="numpy"`) and this crate give bit-identical patterns for the same seed.
//!
//! Pipeline (Alg. 1 of the paper):
//! 1. [`grid::grid_positions`] on each axis: the pilot grid (eq. 25-26).
//! 2. [`gradient::gradient_magnitude`] of the pilot image x1 (eq. 5).
//! 3. [`tau`]: the root of g(tau) = sum_j min(tau a_j, 1) - K (eq. 8): exact ([`exact`]), bisection in
//!    binary64, or the multiplication-free fixed-point bisection of Appendix B / Fig. 13.
//! 4. [`draw`]: the representatives S_eta, by SplitMix64 Bernoulli draws or deterministically.
//! 5. [`expand`]: the k-NN expansion S2 in a [`Neighbourhood`] (square, diamond, 8-NN).
//!
//! [`pipeline`] fuses them for the proposed sampler and the oracle \[12\]; [`streaming`] is a
//! single-pass variant beyond the paper.
//!
//! Beside the sampling kernel, the reconstructors' cores: [`biharmonic`] (the real-time
//! cascade), [`multigrid`] (the harmonic hole fill), [`l1tv2`] (one L1-TV2 primal-dual
//! iteration, bit for bit the numpy reference's) and [`morphological`] (Ku et al.'s depth
//! completion with one Gaussian blur), with [`visibility`], the camera plane's test for returns hidden
//! behind a nearer surface.
//!
//! Limits: an image (and a pilot grid, and a gradient) holds at most [`MAX_PIXELS`] values, so
//! that every flat index fits in `u32` and every product of sizes the kernel forms fits in
//! `usize` and `u64`; a bisection runs at most [`MAX_ITERATIONS`] iterations. Every size is
//! checked against them before a loop runs over it, so every loop is bounded by a checked size.
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod biharmonic;
pub mod bitmap;
pub mod draw;
pub mod exact;
pub mod expand;
pub mod gradient;
pub mod grid;
pub mod l1tv2;
pub mod morphological;
pub mod multigrid;
pub mod order;
pub mod pipeline;
pub mod streaming;
pub mod visibility;
pub mod tau;

pub use draw::Draw;
pub use expand::Neighbourhood;
/// Deprecated: the old name of [`Neighbourhood`] (the word `shape` now means (H, W) only); kept
/// for one release so that existing callers still compile, removed in the next.
pub use expand::Neighbourhood as Shape;
pub use tau::{Solver, Tau};

/// The most pixels an image may have, and the most values a pilot grid or a gradient may hold:
/// 2^32 - 1, so that every flat index `row * W + col` fits in `u32` (the type of S2), a Q32 sum
/// over all pixels fits in `u64` (M * 2^32 < 2^64) and S2's capacity k * M fits in `usize` on a
/// 64-bit target. Larger sizes are refused with [`Error::InvalidSize`].
pub const MAX_PIXELS: usize = u32::MAX as usize;

/// The most bisection iterations a call may ask for (the default is 64). A binary64 bisection
/// from `[0, hi]`, `hi <= 2^1024`, halves hi at most 2098 times before mid reaches 0 or tau's
/// binade, then needs at most 53 more halvings to a bracket of adjacent doubles, after which mid
/// no longer moves; the fixed-point one ends after at most 33 (`hi - lo <= 1`). So no larger
/// limit could change tau (only the reported count); the cap bounds the loop. A larger limit is
/// refused with [`Error::InvalidIterations`].
pub const MAX_ITERATIONS: u32 = 4096;

/// Why a kernel call refused its input. The discriminants are the C ABI's status codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Error {
    /// A ratio is not a finite number strictly inside (0, 1).
    RatioOutOfRange = 1,
    /// The image has fewer than 2 grid positions on an axis for this ratio.
    ImageTooSmall = 2,
    /// An output or scratch buffer is shorter than the call needs.
    BufferTooShort = 3,
    /// Buffer lengths disagree with the stated sizes (e.g. x1 is not nh*nw long).
    SizeMismatch = 4,
    /// The representative count is larger than the number of pixels.
    CountOutOfRange = 5,
    /// A gradient value is negative, infinite or NaN.
    InvalidGradient = 6,
    /// A pilot value is infinite (NaN is allowed: it is a no-return, an unknown sample).
    InvalidPilot = 7,
    /// The iteration limit is zero or above [`MAX_ITERATIONS`].
    InvalidIterations = 8,
    /// The exact solver found no root; cannot happen for valid input, reported rather than assumed.
    NoRoot = 9,
    /// An enumeration code (neighbourhood, draw, solver) is unknown, or positions are not
    /// increasing or not inside the image; in the reconstructions ([`biharmonic`],
    /// [`multigrid`], [`l1tv2`]), no sample, a sample index outside the image (or repeated, in
    /// [`multigrid`]), a value that is not finite, an edge or tolerance out of range, or (in
    /// [`l1tv2`]) a mixed part given for K z but not for the dual, or the other way round.
    InvalidArgument = 10,
    /// A dimension (an image side, an axis length, a grid's or a gradient's number of values)
    /// is zero, or a number of pixels or values is above [`MAX_PIXELS`] (or overflows).
    InvalidSize = 11,
}

impl Error {
    /// A short English description, the same text the C ABI and the Python binding report.
    pub const fn message(self) -> &'static str {
        match self {
            Error::RatioOutOfRange => "ratio must be a finite number in (0, 1)",
            Error::ImageTooSmall => "image too small: fewer than 2 grid positions on an axis",
            Error::BufferTooShort => "a buffer is shorter than the call needs",
            Error::SizeMismatch => "buffer lengths disagree with the stated sizes",
            Error::CountOutOfRange => "count must be at most the number of pixels",
            Error::InvalidGradient => "gradient values must be finite and non-negative",
            Error::InvalidPilot => "pilot values must be finite or NaN (a no-return)",
            Error::InvalidIterations => "iterations must be between 1 and 4096",
            Error::NoRoot => "the exact tau solver found no root",
            Error::InvalidArgument => "unknown neighbourhood/draw/solver code, or positions not increasing inside the image",
            Error::InvalidSize => "sizes must be positive and at most 2^32 - 1 pixels or values",
        }
    }
}

/// Result of every fallible kernel call.
pub type Result<T> = core::result::Result<T, Error>;

/// Checks that `buffer` holds at least `needed` elements.
#[inline]
pub(crate) fn need<T>(buffer: &[T], needed: usize) -> Result<()> {
    if buffer.len() < needed {
        Err(Error::BufferTooShort)
    } else {
        Ok(())
    }
}

/// The number of pixels of a `height` x `width` image (or values of an `nh` x `nw` grid), after
/// checking that neither side is zero and the product is at most [`MAX_PIXELS`] (overflow
/// included): [`Error::InvalidSize`] otherwise.
#[inline]
pub fn pixel_count(height: usize, width: usize) -> Result<usize> {
    if height == 0 || width == 0 {
        return Err(Error::InvalidSize);
    }
    match height.checked_mul(width) {
        Some(n) if n <= MAX_PIXELS => Ok(n),
        _ => Err(Error::InvalidSize),
    }
}

/// Checks a bisection's iteration limit: 1 to [`MAX_ITERATIONS`].
#[inline]
pub(crate) fn check_iterations(iterations: u32) -> Result<()> {
    if iterations == 0 || iterations > MAX_ITERATIONS {
        Err(Error::InvalidIterations)
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_counts_above_the_maximum_or_overflowing_are_refused() {
        assert_eq!(pixel_count(65_535, 65_537), Ok(MAX_PIXELS));
        assert_eq!(pixel_count(65_536, 65_536), Err(Error::InvalidSize));
        assert_eq!(pixel_count(1, MAX_PIXELS + 1), Err(Error::InvalidSize));
        assert_eq!(pixel_count(usize::MAX, 2), Err(Error::InvalidSize));
        assert_eq!(pixel_count(usize::MAX, usize::MAX), Err(Error::InvalidSize));
        assert_eq!(pixel_count(0, 5), Err(Error::InvalidSize));
        assert_eq!(pixel_count(5, 0), Err(Error::InvalidSize));
    }

    #[test]
    fn the_old_neighbourhood_name_still_names_the_same_type() {
        let old: Shape = Shape::EightNn;
        assert_eq!(old, Neighbourhood::EightNn);
        assert_eq!(Shape::from_code(1), Ok(Neighbourhood::Diamond));
    }

    #[test]
    fn iteration_limits_outside_one_to_the_maximum_are_refused() {
        assert_eq!(check_iterations(1), Ok(()));
        assert_eq!(check_iterations(MAX_ITERATIONS), Ok(()));
        assert_eq!(check_iterations(0), Err(Error::InvalidIterations));
        assert_eq!(check_iterations(MAX_ITERATIONS + 1), Err(Error::InvalidIterations));
        assert_eq!(check_iterations(u32::MAX), Err(Error::InvalidIterations));
    }
}
