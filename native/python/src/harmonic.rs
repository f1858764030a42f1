//! `harmonic_fill`: the harmonic hole fill of `sparsescan.reconstruct.multigrid` in the kernel
//! (`sparsescan_kernel::multigrid`), bound like `biharmonic_fill` in lib.rs: arguments checked
//! here with errors naming the parameter, working memory zeroed per call, the GIL released
//! while the kernel runs.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike1, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use sparsescan_kernel::multigrid::{harmonic_fill as kernel_harmonic, harmonic_scratch_len};

use crate::{check_samples, flat, image_size, kernel_error, zeroed};

/// The flat sample indices as u32, each in [0, `marks.len()`) and none repeated (the kernel
/// refuses both, but only this side can say which index). `marks` (zeros, the output map before
/// the kernel overwrites it) records the pixels seen, so no other image-sized buffer is needed.
fn distinct_indices(indices: &PyArrayLike1<'_, i64, AllowTypeChange>, marks: &mut [f64]) -> PyResult<Vec<u32>> {
    let n = marks.len();
    indices
        .as_array()
        .iter()
        .map(|&i| {
            if !(0..n as i64).contains(&i) {
                return Err(PyValueError::new_err(format!("indices must lie in [0, {n}); got {i}")));
            }
            if std::mem::replace(&mut marks[i as usize], 1.0) != 0.0 {
                return Err(PyValueError::new_err(format!("indices must not repeat a pixel; {i} appears twice")));
            }
            Ok(i as u32)
        })
        .collect()
}

/// The harmonic interpolant of `sparsescan.reconstruct.multigrid` (its numpy reference): the
/// (H, W) float64 map through `values` at the distinct flat `indices` of an image of `size` =
/// (H, W), by conjugate gradient preconditioned by an aggregation-multigrid V-cycle, from
/// `start` ((H, W), used on the unsampled pixels; None: the mean of the values) until the
/// residual norm is `tolerance` times that of the right-hand side or after `max_iterations`
/// steps. Returns (map, steps taken, final relative residual).
#[pyfunction]
#[pyo3(signature = (indices, values, size, *, start = None, tolerance = 1e-5, max_iterations = 100))]
pub(crate) fn harmonic_fill<'py>(
    py: Python<'py>,
    indices: PyArrayLike1<'py, i64, AllowTypeChange>,
    values: PyArrayLike1<'py, f64, AllowTypeChange>,
    size: (i64, i64),
    start: Option<PyArrayLikeDyn<'py, f64, AllowTypeChange>>,
    tolerance: f64,
    max_iterations: i64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, u32, f64)> {
    let (height, width) = image_size(size)?;
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        return Err(PyValueError::new_err(format!("tolerance must be a finite number > 0; got {tolerance}")));
    }
    let limit = sparsescan_kernel::MAX_ITERATIONS;
    if !(1..=limit as i64).contains(&max_iterations) {
        return Err(PyValueError::new_err(format!("max_iterations must be an integer between 1 and {limit}; got {max_iterations}")));
    }
    let n = height * width;
    let values = check_samples(&indices, &values)?;
    let start = match &start {
        Some(array) if array.shape() != [height, width] => {
            return Err(PyValueError::new_err(format!("start must have shape (H, W) = ({height}, {width}); got {:?}", array.shape())));
        }
        Some(array) => {
            let guess = flat(array);
            if guess.iter().any(|v| !v.is_finite()) {
                return Err(PyValueError::new_err("start must be finite"));
            }
            Some(guess)
        }
        None => None,
    };
    // The buffers first: an image too large for memory is a MemoryError before any other work.
    let scratch_len = harmonic_scratch_len(height, width).map_err(|e| kernel_error("harmonic_fill(size)", e))?;
    let mut scratch: Vec<f64> = zeroed("harmonic_fill", scratch_len)?;
    let mut out: Vec<f64> = zeroed("harmonic_fill", n)?;
    let flat_indices = distinct_indices(&indices, &mut out)?;
    let guess = start.as_deref();
    let end = py
        .allow_threads(|| {
            crate::isa::run(#[inline(always)] || {
                kernel_harmonic(height, width, &flat_indices, &values, guess, tolerance, max_iterations as u32, &mut scratch, &mut out)
            })
        })
        .map_err(|e| kernel_error("harmonic_fill", e))?;
    let array = Array2::from_shape_vec((height, width), out).expect("shape matches length");
    Ok((array.into_pyarray(py), end.iterations, end.relative_residual))
}
