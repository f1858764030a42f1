//! `l1_tv2_step`: one iteration of the L1-TV2 primal-dual solver of
//! `sparsescan.reconstruct.l1_tv2` in the kernel (`sparsescan_kernel::l1tv2`), in place on the
//! solver's float32 depth and dual, with the GIL released while it runs.

use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use sparsescan_kernel::l1tv2::{pdhg_step, Constraints, Parts, SCRATCH_ROWS};

use crate::kernel_error;

fn contiguous(name: &str) -> PyErr {
    PyValueError::new_err(format!("{name} must be a C-contiguous, writeable float32 array"))
}

/// One iteration of `L1TV2Solver.step` (bit for bit the same iterates): `z` ((H, W), becomes
/// z'), `dual` (a list of the vertical (H-2, W), horizontal (H, W-2) and, for "L1-diag", mixed
/// (H-2, W-2) parts, becomes p'), the sample constraints (`indices` flat uint32 in increasing
/// order, `low`, `high` float32) and the steps. Returns (||K z'||_1, ||z' - z|| / ||z'||), summed
/// in float64.
#[pyfunction]
#[pyo3(signature = (z, dual, indices, low, high, *, sigma, tau))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn l1_tv2_step<'py>(
    py: Python<'py>,
    z: Bound<'py, PyArray2<f32>>,
    dual: Vec<Bound<'py, PyArray2<f32>>>,
    indices: PyReadonlyArray1<'py, u32>,
    low: PyReadonlyArray1<'py, f32>,
    high: PyReadonlyArray1<'py, f32>,
    sigma: f64,
    tau: f64,
) -> PyResult<(f64, f64)> {
    if !(2..=3).contains(&dual.len()) {
        return Err(PyValueError::new_err(format!(
            "dual must be a list of 2 parts (L1) or 3 (L1-diag); got {}",
            dual.len()
        )));
    }
    for (name, value) in [("sigma", sigma), ("tau", tau)] {
        if !(value > 0.0 && value.is_finite()) {
            return Err(PyValueError::new_err(format!("{name} must be a finite number > 0; got {value}")));
        }
    }
    let (height, width) = (z.shape()[0], z.shape()[1]);
    let busy = |name: &str| PyValueError::new_err(format!("{name} must be writeable and not alias another argument"));
    let mut z = z.try_readwrite().map_err(|_| busy("z"))?;
    let mut dual = dual.iter().map(|a| a.try_readwrite().map_err(|_| busy("dual"))).collect::<PyResult<Vec<_>>>()?;
    let z = z.as_slice_mut().map_err(|_| contiguous("z"))?;
    let dual_parts = dual.iter_mut().map(|a| a.as_slice_mut().map_err(|_| contiguous("dual"))).collect::<PyResult<Vec<_>>>()?;
    let indices = indices.as_slice().map_err(|_| contiguous("indices"))?;
    let low = low.as_slice().map_err(|_| contiguous("low"))?;
    let high = high.as_slice().map_err(|_| contiguous("high"))?;
    if low.len() != indices.len() || high.len() != indices.len() {
        return Err(PyValueError::new_err(format!(
            "low and high must have one bound per index ({}); got {} and {}",
            indices.len(),
            low.len(),
            high.len()
        )));
    }
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= height * width) {
        return Err(PyValueError::new_err(format!("indices must lie in [0, {}); got {bad}", height * width)));
    }
    if let Some(at) = indices.windows(2).position(|pair| pair[0] > pair[1]) {
        return Err(PyValueError::new_err(format!(
            "indices must be in increasing order; index {} ({}) is above the next ({})",
            at,
            indices[at],
            indices[at + 1]
        )));
    }
    let dual = split(dual_parts);
    let constraints = Constraints { indices, low, high };
    let mut scratch = vec![0.0f32; SCRATCH_ROWS * width];
    let record = py
        .allow_threads(|| {
            crate::isa::run(#[inline(always)] || pdhg_step(height, width, z, dual, &constraints, &mut scratch, sigma as f32, tau as f32))
        })
        .map_err(|e| kernel_error("l1_tv2_step (the shapes of z and dual)", e))?;
    let relative_change = record.change_squared.sqrt() / record.norm_squared.sqrt().max(1e-30);
    Ok((record.objective, relative_change))
}

/// The parts in the kernel's order: vertical, horizontal, then mixed when there are three (the
/// caller has checked there are two or three).
fn split(mut parts: Vec<&mut [f32]>) -> Parts<'_> {
    let mixed = if parts.len() == 3 { parts.pop() } else { None };
    let horizontal = parts.pop().expect("two parts at least");
    let vertical = parts.pop().expect("two parts at least");
    Parts { vertical, horizontal, mixed }
}
