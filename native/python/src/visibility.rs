//! `hidden_returns`: the visibility step of `sparsescan.visibility` in the kernel
//! (`sparsescan_kernel::visibility`), bound like `morphological_fill`: arguments checked here with
//! errors naming the parameter, the mask allocated here and filled by the kernel, the GIL released
//! while it runs.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use sparsescan_kernel::visibility::{hidden_returns as kernel_hidden, MAX_REACH};

use crate::{flat, kernel_error, zeroed};

/// The returns of the (H, W) sparse depth map `depth` (> 0 and finite at returns) hidden behind a
/// nearer surface: bool (H, W), the same mask as the numpy reference
/// `sparsescan.visibility.hidden_returns(depth, reach=..., tolerance=..., tolerance_m=...,
/// engine="numpy")`.
#[pyfunction]
#[pyo3(signature = (depth, *, reach, tolerance, tolerance_m))]
pub(crate) fn hidden_returns<'py>(
    py: Python<'py>,
    depth: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    reach: i64,
    tolerance: f64,
    tolerance_m: f64,
) -> PyResult<Bound<'py, PyArray2<bool>>> {
    if depth.ndim() != 2 || depth.len() == 0 {
        return Err(PyValueError::new_err(format!("depth must be a non-empty 2-D array (H, W); got shape {:?}", depth.shape())));
    }
    if !(1..=MAX_REACH as i64).contains(&reach) {
        return Err(PyValueError::new_err(format!("reach must be an integer in [1, {MAX_REACH}]; got {reach}")));
    }
    if !(0.0..1.0).contains(&tolerance) {
        return Err(PyValueError::new_err(format!("tolerance must be a number in [0, 1); got {tolerance}")));
    }
    if !(tolerance_m.is_finite() && tolerance_m > 0.0) {
        return Err(PyValueError::new_err(format!("tolerance_m must be a finite number > 0; got {tolerance_m}")));
    }
    let (height, width) = (depth.shape()[0], depth.shape()[1]);
    let values = flat(&depth);
    let mut hidden: Vec<bool> = zeroed("hidden_returns", height * width)?;
    py.allow_threads(|| {
        crate::isa::run(#[inline(always)] || kernel_hidden(height, width, &values, reach as usize, tolerance, tolerance_m, &mut hidden))
    })
    .map_err(|e| kernel_error("hidden_returns", e))?;
    let array = Array2::from_shape_vec((height, width), hidden).expect("shape matches length");
    Ok(array.into_pyarray(py))
}
