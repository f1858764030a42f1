//! `morphological_fill`: Ku et al.'s completion of `sparsescan.reconstruct.morphological` in the
//! kernel (`sparsescan_kernel::morphological`), bound like `biharmonic_fill` in lib.rs: arguments
//! checked here with errors naming the parameter, working memory zeroed per call, the GIL
//! released while the kernel runs.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike1};
use pyo3::prelude::*;

use sparsescan_kernel::morphological::{
    morphological_fill as kernel_fill, morphological_near_far, morphological_near_far_scratch_len,
    morphological_scratch_len,
};

use crate::{check_samples, image_size, kernel_error, pixel_indices, zeroed};

/// Ku et al.'s pipeline (its numpy reference: `sparsescan.reconstruct.morphological`, for
/// `blur="gaussian"` when `blur`, else `"none"`): the (H, W) float64 map from `values` at the
/// flat `indices` of an image of `size` = (H, W), with the extension to the top when
/// `extrapolate`; with `near_far`, its `surfaces="near-far"` (the nearer-wins and farther-wins
/// fills chosen between or averaged, then its own Gaussian).
#[pyfunction]
#[pyo3(signature = (indices, values, size, *, extrapolate = true, blur = true, near_far = false))]
pub(crate) fn morphological_fill<'py>(
    py: Python<'py>,
    indices: PyArrayLike1<'py, i64, AllowTypeChange>,
    values: PyArrayLike1<'py, f64, AllowTypeChange>,
    size: (i64, i64),
    extrapolate: bool,
    blur: bool,
    near_far: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (height, width) = image_size(size)?;
    let n = height * width;
    let values = check_samples(&indices, &values)?;
    let flat_indices = pixel_indices(&indices, n)?;
    let scratch_len = if near_far { morphological_near_far_scratch_len(height, width) } else { morphological_scratch_len(height, width) }
        .map_err(|e| kernel_error("morphological_fill(size)", e))?;
    let mut scratch: Vec<f32> = zeroed("morphological_fill", scratch_len)?;
    let mut out: Vec<f64> = zeroed("morphological_fill", n)?;
    py.allow_threads(|| {
        crate::isa::run(#[inline(always)] || {
            if near_far {
                morphological_near_far(height, width, &flat_indices, &values, extrapolate, blur, &mut scratch, &mut out)
            } else {
                kernel_fill(height, width, &flat_indices, &values, extrapolate, blur, &mut scratch, &mut out)
            }
        })
    })
    .map_err(|e| kernel_error("morphological_fill", e))?;
    let array = Array2::from_shape_vec((height, width), out).expect("shape matches length");
    Ok(array.into_pyarray(py))
}
