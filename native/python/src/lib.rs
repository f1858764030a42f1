//! `sparsescan._native`: the Rust sampling kernel for the Python samplers (`engine="native"`).
//!
//! The functions mirror the numpy reference in `sparsescan.sampling.{grid,gradient,knn}` name for
//! name and return the same types, bit for bit: numpy arrays in (anything `numpy.asarray` would
//! convert), numpy arrays out. Bad arguments raise `ValueError`/`TypeError` naming the parameter;
//! the kernel is never handed a buffer it could overrun.

use std::borrow::Cow;

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBool;

use sparsescan_kernel::biharmonic::{biharmonic_fill as kernel_biharmonic, biharmonic_scratch_len};
use sparsescan_kernel::expand::{expand_representatives as kernel_expand, Grid};
use sparsescan_kernel::pipeline::{refine_knn as kernel_refine, Refinement, Workspace};
use sparsescan_kernel::streaming::{
    stream_refine as kernel_stream, stream_scratch_len, StreamEnd, StreamOptions, StreamState, Streamer as KernelStreamer, TauSource,
};
use sparsescan_kernel::{bitmap, draw, gradient, grid, tau, Draw, Error, Neighbourhood, Solver};

mod harmonic;
mod isa;
mod l1tv2;
mod morphological;
mod visibility;

/// (S_eta bitmap, S2 flat indices or the length measured, tau, tau iterations), as `refine_knn`
/// returns them to Python.
type Refined<'py> = (Bound<'py, PyArray1<bool>>, Bound<'py, PyAny>, f64, u32);
/// (S_eta bitmap, S2 flat indices, tau of the last row), as `stream_refine` returns them.
type Streamed<'py> = (Bound<'py, PyArray1<bool>>, Bound<'py, PyArray1<i64>>, f64);

fn kernel_error(context: &str, error: Error) -> PyErr {
    PyValueError::new_err(format!("{context}: {}", error.message()))
}

fn parse_neighbourhood(neighbourhood: &str) -> PyResult<Neighbourhood> {
    match neighbourhood {
        "square" => Ok(Neighbourhood::Square),
        "diamond" => Ok(Neighbourhood::Diamond),
        "8nn" => Ok(Neighbourhood::EightNn),
        _ => Err(PyValueError::new_err(format!("neighbourhood must be one of 'square', 'diamond', '8nn'; got {neighbourhood:?}"))),
    }
}

fn parse_tau(tau: Option<f64>) -> PyResult<TauSource> {
    match tau {
        Some(t) if t.is_finite() && t >= 0.0 => Ok(TauSource::Given(t)),
        Some(t) => Err(PyValueError::new_err(format!("tau must be a finite number >= 0; got {t}"))),
        None => Ok(TauSource::Running),
    }
}

fn parse_solver(solver: &str) -> PyResult<Solver> {
    match solver {
        "exact" => Ok(Solver::Exact),
        "bisection" => Ok(Solver::Bisection),
        "fixed" => Ok(Solver::Fixed),
        _ => Err(PyValueError::new_err(format!("solver must be one of 'exact', 'bisection', 'fixed'; got {solver:?}"))),
    }
}

fn parse_draw(draw: &str, seed: u64) -> PyResult<Draw> {
    match draw {
        "random" => Ok(Draw::Random { seed }),
        "deterministic" => Ok(Draw::Deterministic),
        _ => Err(PyValueError::new_err(format!("draw must be one of 'random', 'deterministic'; got {draw:?}"))),
    }
}

fn parse_seed(seed: &Bound<'_, PyAny>) -> PyResult<u64> {
    let bad = || PyValueError::new_err(format!("seed must be an integer in [0, 2**64); got {seed}"));
    if seed.is_instance_of::<PyBool>() {
        return Err(bad());
    }
    let value: i128 = seed.extract().map_err(|_| bad())?;
    u64::try_from(value).map_err(|_| bad())
}

fn parse_iterations(iterations: i64) -> PyResult<u32> {
    if (1..=u32::MAX as i64).contains(&iterations) {
        Ok(iterations as u32)
    } else {
        Err(PyValueError::new_err(format!("iterations must be an integer >= 1; got {iterations}")))
    }
}

fn parse_count(count: i64, size: usize) -> PyResult<usize> {
    if count < 0 {
        return Err(PyValueError::new_err(format!("count must be an integer >= 0; got {count}")));
    }
    if count as u64 > size as u64 {
        return Err(PyValueError::new_err(format!("count must be at most the number of pixels ({size}); got {count}")));
    }
    Ok(count as usize)
}

fn parse_ratio(ratio: f64) -> PyResult<f64> {
    if ratio > 0.0 && ratio < 1.0 {
        Ok(ratio)
    } else {
        Err(PyValueError::new_err(format!("ratio must be in (0, 1); got {ratio}")))
    }
}

/// Positions as u32, checked non-negative and below 2^32.
fn positions(name: &str, values: &PyArrayLike1<'_, i64, AllowTypeChange>) -> PyResult<Vec<u32>> {
    let view = values.as_array();
    view.iter()
        .map(|&v| u32::try_from(v).map_err(|_| PyValueError::new_err(format!("{name} must hold non-negative positions below 2**32; got {v}"))))
        .collect()
}

/// The values in row-major (raster) order: borrowed when the array is C-contiguous, copied in
/// logical order otherwise (a Fortran-ordered array is contiguous too, but column by column).
fn flat<'a, T: numpy::Element + Copy>(array: &'a numpy::PyReadonlyArrayDyn<'_, T>) -> Cow<'a, [T]> {
    if array.is_c_contiguous() {
        if let Ok(slice) = array.as_slice() {
            return Cow::Borrowed(slice);
        }
    }
    // Row by row: ndarray's element iterator recomputes the strides' offset at every element,
    // 11.5 ms for a 1216 x 352 crop against 1.3 ms contiguous; a crop's rows are contiguous.
    let view = array.as_array();
    let mut values = Vec::with_capacity(view.len());
    match view.ndim().checked_sub(1) {
        Some(last) => {
            for lane in view.lanes(numpy::ndarray::Axis(last)) {
                match lane.as_slice() {
                    Some(row) => values.extend_from_slice(row),
                    None => values.extend(lane.iter().copied()),
                }
            }
        }
        None => values.extend(view.iter().copied()),
    }
    Cow::Owned(values)
}

fn unpack_bits<'py>(py: Python<'py>, bits: &[u8], count: usize) -> Bound<'py, PyArray1<bool>> {
    // A byte at a time, as eight bools from a table (bit j of byte j / 8, least significant
    // first): a bit-by-bit loop took 3-4 us of a 17,082-bit frame.
    let mut selected: Vec<bool> = Vec::with_capacity(count.div_ceil(8) * 8);
    for &byte in &bits[..count.div_ceil(8)] {
        selected.extend_from_slice(&UNPACKED[byte as usize]);
    }
    selected.truncate(count);
    selected.into_pyarray(py)
}

/// Each byte's eight bits as bools, least significant first.
static UNPACKED: [[bool; 8]; 256] = {
    let mut table = [[false; 8]; 256];
    let mut byte = 0;
    while byte < 256 {
        let mut bit = 0;
        while bit < 8 {
            table[byte][bit] = (byte >> bit) & 1 == 1;
            bit += 1;
        }
        byte += 1;
    }
    table
};

fn widen<'py>(py: Python<'py>, indices: &[u32]) -> Bound<'py, PyArray1<i64>> {
    indices.iter().map(|&i| i as i64).collect::<Vec<_>>().into_pyarray(py)
}

/// 0-based grid positions along an axis of `length` pixels (docs/kernel.md §1), int64.
#[pyfunction]
fn grid_positions<'py>(py: Python<'py>, length: i64, ratio: f64) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let ratio = parse_ratio(ratio)?;
    if length < 1 || length > u32::MAX as i64 {
        return Err(PyValueError::new_err(format!("length must be a positive integer below 2**32; got {length}")));
    }
    let count = grid::grid_len(length as usize, ratio).map_err(|e| kernel_error("grid_positions", e))?;
    let mut out = vec![0u32; count];
    grid::grid_positions(length as usize, ratio, &mut out).map_err(|e| kernel_error("grid_positions", e))?;
    Ok(widen(py, &out))
}

/// |grad x| of a 2-D array with numpy `gradient` differences; NaN is unknown: like the outside of the image (docs/kernel.md §2).
#[pyfunction]
fn gradient_magnitude<'py>(py: Python<'py>, x: PyArrayLikeDyn<'py, f64, AllowTypeChange>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if x.ndim() != 2 {
        return Err(PyValueError::new_err(format!("x must be a 2-D array; got shape {:?}", x.shape())));
    }
    let (height, width) = (x.shape()[0], x.shape()[1]);
    if height == 0 || width == 0 {
        return Err(PyValueError::new_err(format!("x must not be empty; got shape ({height}, {width})")));
    }
    let values = flat(&x);
    let mut out = vec![0.0f64; height * width];
    isa::run(#[inline(always)] || gradient::gradient_magnitude(&values, height, width, &mut out))
        .map_err(|e| kernel_error("gradient_magnitude(x)", e))?;
    let array = Array2::from_shape_vec((height, width), out).expect("shape matches length");
    Ok(array.into_pyarray(py))
}

fn gradient_values<'a>(a: &'a PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<Cow<'a, [f64]>> {
    if a.len() == 0 {
        return Err(PyValueError::new_err("the gradient map must not be empty"));
    }
    Ok(flat(a))
}

/// tau for `count` representatives (eq. 8) and the iterations used: (tau, iterations).
#[pyfunction]
#[pyo3(signature = (a, count, *, solver = "exact", iterations = 64))]
fn solve_tau(a: PyArrayLikeDyn<'_, f64, AllowTypeChange>, count: i64, solver: &str, iterations: i64) -> PyResult<(f64, u32)> {
    let values = gradient_values(&a)?;
    let count = parse_count(count, values.len())?;
    let solver = parse_solver(solver)?;
    let iterations = parse_iterations(iterations)?;
    let mut scratch = vec![0u64; values.len()];
    let t = isa::run(#[inline(always)] || tau::solve_tau(&values, count, solver, iterations, &mut scratch))
        .map_err(|e| kernel_error("solve_tau(a)", e))?;
    Ok((t.tau, t.iterations))
}

/// The representatives among the flattened gradient `a`: (selected bool array, tau, iterations).
#[pyfunction]
#[pyo3(signature = (a, count, *, draw = "random", seed = None, solver = "exact", iterations = 64))]
fn select_representatives<'py>(
    py: Python<'py>,
    a: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    count: i64,
    draw: &str,
    seed: Option<Bound<'py, PyAny>>,
    solver: &str,
    iterations: i64,
) -> PyResult<(Bound<'py, PyArray1<bool>>, f64, u32)> {
    let values = gradient_values(&a)?;
    let count = parse_count(count, values.len())?;
    let seed = seed.as_ref().map(parse_seed).transpose()?.unwrap_or(0);
    let draw = parse_draw(draw, seed)?;
    let solver = parse_solver(solver)?;
    let iterations = parse_iterations(iterations)?;
    let m = values.len();
    let mut scratch = vec![0u64; m];
    let mut bits = vec![0u8; bitmap::bitmap_bytes(m)];
    let t = isa::run(#[inline(always)] || draw::select_representatives(&values, count, draw, solver, iterations, &mut scratch, &mut bits))
        .map_err(|e| kernel_error("select_representatives(a)", e))?;
    Ok((unpack_bits(py, &bits, m), t.tau, t.iterations))
}

/// `n` uniforms in [0, 1) of the SplitMix64 stream of `seed` (docs/kernel.md §5).
#[pyfunction]
fn splitmix64_uniform<'py>(py: Python<'py>, seed: Bound<'py, PyAny>, n: i64) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let seed = parse_seed(&seed)?;
    if n < 0 {
        return Err(PyValueError::new_err(format!("n must be an integer >= 0; got {n}")));
    }
    // The stream is indexed by pixel (docs/kernel.md §5): no image has more than 2**32 - 1.
    if n > u32::MAX as i64 {
        return Err(PyValueError::new_err(format!("n must be at most 2**32 - 1 (the largest image's pixel count); got {n}")));
    }
    let mut out = Vec::new();
    out.try_reserve_exact(n as usize)
        .map_err(|_| PyMemoryError::new_err(format!("splitmix64_uniform: cannot allocate {n} values (n)")))?;
    out.resize(n as usize, 0.0f64);
    draw::fill_uniform(seed, &mut out);
    Ok(out.into_pyarray(py))
}

fn image_size(size: (i64, i64)) -> PyResult<(usize, usize)> {
    let (h, w) = size;
    if h < 1 || w < 1 || (h as u128) * (w as u128) > u32::MAX as u128 {
        return Err(PyValueError::new_err(format!("size must be (H, W) with H, W >= 1 and H*W < 2**32; got ({h}, {w})")));
    }
    Ok((h as usize, w as usize))
}

/// An (nh, nw) array must match the pilot grid's row and column counts.
fn check_grid_shape(name: &str, dim: (usize, usize), rows: &[u32], cols: &[u32]) -> PyResult<()> {
    if dim != (rows.len(), cols.len()) {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (len(rows), len(cols)) = ({}, {}); got {:?}",
            rows.len(),
            cols.len(),
            dim
        )));
    }
    Ok(())
}

fn make_grid<'a>(rows: &'a [u32], cols: &'a [u32], height: usize, width: usize) -> PyResult<Grid<'a>> {
    Grid::new(rows, cols, height, width).map_err(|e| match e {
        Error::InvalidArgument => PyValueError::new_err(format!(
            "rows and cols must be strictly increasing positions inside the {height}x{width} image"
        )),
        other => kernel_error("rows/cols", other),
    })
}

/// The k-NN expansion S2 (int64 flat indices, emission order) of the (nh, nw) boolean map
/// `selected` on the grid `rows` x `cols` of an image of `size` = (H, W) (docs/kernel.md §6).
#[pyfunction]
#[pyo3(signature = (selected, rows, cols, neighbourhood, size))]
fn expand_representatives<'py>(
    py: Python<'py>,
    selected: PyArrayLike2<'py, bool, AllowTypeChange>,
    rows: PyArrayLike1<'py, i64, AllowTypeChange>,
    cols: PyArrayLike1<'py, i64, AllowTypeChange>,
    neighbourhood: &str,
    size: (i64, i64),
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let neighbourhood = parse_neighbourhood(neighbourhood)?;
    let (height, width) = image_size(size)?;
    let rows = positions("rows", &rows)?;
    let cols = positions("cols", &cols)?;
    let view = selected.as_array();
    check_grid_shape("selected", view.dim(), &rows, &cols)?;
    let grid = make_grid(&rows, &cols, height, width)?;
    let m = rows.len() * cols.len();
    let mut bits = vec![0u8; bitmap::bitmap_bytes(m)];
    let mut ones = 0usize;
    for (j, &v) in view.iter().enumerate() {
        if v {
            bitmap::set(&mut bits, j);
            ones += 1;
        }
    }
    let mut out = vec![0u32; ones * neighbourhood.k()];
    let n = kernel_expand(&bits, &grid, neighbourhood, &mut out).map_err(|e| kernel_error("expand_representatives", e))?;
    Ok(widen(py, &out[..n]))
}

/// The fused refinement stage on the pilot image `x1` (nh, nw): returns
/// (selected bool (nh*nw,), s2 int64, tau, iterations used).
///
/// With `into = (depth, measured, record_indices, record_values)`, the simulated sensor's arrays,
/// S2 is measured in the same call instead of returned: checked against `measured` and written,
/// with the depth at each, into `record_indices` and `record_values` from their first entry (the
/// sensor passes the free part of its record: a view apart from the pilot values that `x1`
/// views), as [`sensor_measure`] does, with no array of positions in between; the second item is
/// then n, the length of S2 measured, or `-needed - 1` when nothing was measured, because the
/// record has no room for the `needed` positions or a check failed (`measured` then is as it was;
/// the caller computes S2 without `into` and its own checks say why).
#[pyfunction]
#[pyo3(signature = (x1, rows, cols, height, width, *, count, neighbourhood = "square", draw = "random", seed = None, solver = "exact", iterations = 64, into = None))]
#[allow(clippy::too_many_arguments)]
fn refine_knn<'py>(
    py: Python<'py>,
    x1: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    rows: PyArrayLike1<'py, i64, AllowTypeChange>,
    cols: PyArrayLike1<'py, i64, AllowTypeChange>,
    height: i64,
    width: i64,
    count: i64,
    neighbourhood: &str,
    draw: &str,
    seed: Option<Bound<'py, PyAny>>,
    solver: &str,
    iterations: i64,
    into: Option<SensorArrays<'py>>,
) -> PyResult<Refined<'py>> {
    let (height, width) = image_size((height, width))?;
    let rows = positions("rows", &rows)?;
    let cols = positions("cols", &cols)?;
    let m = rows.len() * cols.len();
    if x1.len() != m || (x1.ndim() == 2 && x1.shape() != [rows.len(), cols.len()]) || x1.ndim() > 2 {
        return Err(PyValueError::new_err(format!(
            "x1 must have shape (len(rows), len(cols)) = ({}, {}) or hold that many values; got shape {:?}",
            rows.len(),
            cols.len(),
            x1.shape()
        )));
    }
    let grid = make_grid(&rows, &cols, height, width)?;
    let seed = seed.as_ref().map(parse_seed).transpose()?.unwrap_or(0);
    let options = Refinement {
        count: parse_count(count, m)?,
        neighbourhood: parse_neighbourhood(neighbourhood)?,
        draw: parse_draw(draw, seed)?,
        solver: parse_solver(solver)?,
        iterations: parse_iterations(iterations)?,
    };
    // The sensor's arrays are borrowed before the kernel runs, so that a bad one is refused first.
    let mut record = match &into {
        Some((depth, measured, record_indices, record_values)) => Some(SensorRecord::borrow(depth, measured, record_indices, record_values)?),
        None => None,
    };
    let values = flat(&x1);
    SCRATCH.with(|cell| {
        let mut scratch = cell.borrow_mut();
        let Scratch { gradient, keys, bits, s2 } = &mut *scratch;
        // At most every pilot pixel is a representative with k neighbours each.
        grow(gradient, m);
        grow(keys, m);
        grow(bits, bitmap::bitmap_bytes(m));
        grow(s2, m * options.neighbourhood.k());
        let refined = isa::run(#[inline(always)] || kernel_refine(&values, &grid, &options, Workspace { gradient, keys }, bits, s2))
            .map_err(|e| kernel_error("refine_knn", e))?;
        let s2 = &s2[..refined.s2_len];
        let second = match record.as_mut() {
            None => widen(py, s2).into_any(),
            Some(record) => {
                // S2 holds image indices (below 2^32), which the record's checks take as they come.
                let recorded = matches!(record.measure(s2.iter().map(|&i| i as i64), s2.len(), 0)?, Measurement::Recorded);
                let n = if recorded { s2.len() as i64 } else { -(s2.len() as i64) - 1 };
                n.into_pyobject(py)?.into_any()
            }
        };
        Ok((unpack_bits(py, bits, m), second, refined.tau.tau, refined.tau.iterations))
    })
}

/// The instruction-set variants of the kernel's computations this processor runs, the widest
/// first ("x86-64-v4", "x86-64-v3", "baseline"; only "baseline" off x86-64).
#[pyfunction]
fn instruction_sets() -> Vec<&'static str> {
    isa::InstructionSet::ALL.into_iter().filter(|set| set.supported()).map(|set| set.name()).collect()
}

/// The variant the kernel's computations run (the refinement's bindings and the reconstructors'):
/// the widest this processor runs, unless `use_instruction_set` chose another.
#[pyfunction]
fn instruction_set() -> &'static str {
    isa::chosen().name()
}

/// Run the kernel's computations with the variant `name` (one of `instruction_sets()`) from now
/// on, in every thread, and return the one used before. Every variant gives the same bits; this is for
/// benchmarks and tests that compare them.
#[pyfunction]
fn use_instruction_set(name: &str) -> PyResult<&'static str> {
    let previous = isa::chosen();
    match isa::InstructionSet::named(name) {
        Some(set) if isa::choose(set) => Ok(previous.name()),
        _ => Err(PyValueError::new_err(format!(
            "name must be one of the instruction sets this processor runs, {}; got {name:?}",
            instruction_sets().join(", ")
        ))),
    }
}

/// The simulated sensor's arrays a refinement measures S2 into: the depth map, the map of
/// measured pixels and the free part of the record (indices, values).
type SensorArrays<'py> =
    (numpy::PyReadonlyArray1<'py, f64>, Bound<'py, PyArray1<bool>>, Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f64>>);

/// Working memory kept between calls, so that a frame pays no allocation or zeroing: the kernel
/// overwrites (or clears) whatever it reads.
#[derive(Default)]
struct Scratch {
    gradient: Vec<f64>,
    keys: Vec<u64>,
    bits: Vec<u8>,
    s2: Vec<u32>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

fn grow<T: Default + Clone>(buffer: &mut Vec<T>, len: usize) {
    if buffer.len() < len {
        buffer.resize(len, T::default());
    }
}

/// The streaming single-pass refinement (beyond the paper; see sparsescan.sampling.streaming):
/// pilot values `x1` (nh, nw) arrive in raster order, refinement positions are emitted as soon
/// as a pilot pixel's gradient is known, with tau given (`tau`) or estimated while streaming.
/// Returns (selected bool (nh*nw,), s2 int64, tau used at the end of the frame).
#[pyfunction]
#[pyo3(signature = (x1, rows, cols, height, width, *, count, neighbourhood = "square", seed = None, tau = None))]
#[allow(clippy::too_many_arguments)]
fn stream_refine<'py>(
    py: Python<'py>,
    x1: PyArrayLike2<'py, f64, AllowTypeChange>,
    rows: PyArrayLike1<'py, i64, AllowTypeChange>,
    cols: PyArrayLike1<'py, i64, AllowTypeChange>,
    height: i64,
    width: i64,
    count: i64,
    neighbourhood: &str,
    seed: Option<Bound<'py, PyAny>>,
    tau: Option<f64>,
) -> PyResult<Streamed<'py>> {
    let (height, width) = image_size((height, width))?;
    let rows = positions("rows", &rows)?;
    let cols = positions("cols", &cols)?;
    let m = rows.len() * cols.len();
    let view = x1.as_array();
    check_grid_shape("x1", view.dim(), &rows, &cols)?;
    let grid = make_grid(&rows, &cols, height, width)?;
    let source = parse_tau(tau)?;
    let seed = seed.as_ref().map(parse_seed).transpose()?.unwrap_or(0);
    let neighbourhood = parse_neighbourhood(neighbourhood)?;
    let options = StreamOptions { count: parse_count(count, m)?, neighbourhood, seed, tau: source };
    let values: Vec<f64> = view.iter().copied().collect();
    let mut bits = vec![0u8; bitmap::bitmap_bytes(m)];
    let mut s2 = vec![0u32; m * neighbourhood.k()];
    let mut emitted = 0usize;
    let mut scratch = vec![0.0f64; stream_scratch_len(cols.len())];
    let end = isa::run(#[inline(always)] || {
        kernel_stream(&values, &grid, &options, &mut scratch, &mut bits, |index| {
            s2[emitted] = index;
            emitted += 1;
        })
    })
    .map_err(|e| kernel_error("stream_refine", e))?;
    Ok((unpack_bits(py, &bits, m), widen(py, &s2[..emitted]), end.tau))
}

/// The streaming refinement one pilot row at a time, as the sensor delivers them: the kernel's
/// `Streamer`. `push_row(values)` takes the next pilot row (len(cols) values, NaN = no return)
/// and returns the refinement positions (int64 flat indices) that became known, those of the
/// previous row; `finish()` returns the last row's. Concatenated, they are `stream_refine`'s S2
/// for the same arguments. Each call costs O(len(cols)), whatever the row.
#[pyclass(module = "sparsescan._native")]
struct Streamer {
    rows: Vec<u32>,
    cols: Vec<u32>,
    height: usize,
    width: usize,
    options: StreamOptions,
    scratch: Vec<f64>,
    selected: Vec<u8>,
    state: StreamState,
    end: Option<StreamEnd>,
    emitted: Vec<i64>,
}

impl Streamer {
    fn grid(&self) -> Grid<'_> {
        Grid::new(&self.rows, &self.cols, self.height, self.width).expect("checked when the streamer was made")
    }

    /// Runs `step` on the kernel streamer rebuilt over this object's buffers and keeps its state.
    fn step(&mut self, step: impl FnOnce(&mut KernelStreamer<'_, '_>, &mut Vec<i64>) -> Result<(), Error>) -> Result<(), Error> {
        let grid = Grid::new(&self.rows, &self.cols, self.height, self.width)?;
        let mut streamer = KernelStreamer::resume(&grid, self.options, &mut self.scratch, &mut self.selected, self.state)?;
        self.emitted.clear();
        let result = isa::run(#[inline(always)] || step(&mut streamer, &mut self.emitted));
        self.state = streamer.suspend();
        result
    }

    fn check_open(&self) -> PyResult<()> {
        if self.end.is_some() {
            return Err(PyValueError::new_err("the frame is finished: make a new Streamer for the next one"));
        }
        Ok(())
    }
}

#[pymethods]
impl Streamer {
    #[new]
    #[pyo3(signature = (rows, cols, height, width, *, count, neighbourhood = "square", seed = None, tau = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        rows: PyArrayLike1<'_, i64, AllowTypeChange>,
        cols: PyArrayLike1<'_, i64, AllowTypeChange>,
        height: i64,
        width: i64,
        count: i64,
        neighbourhood: &str,
        seed: Option<Bound<'_, PyAny>>,
        tau: Option<f64>,
    ) -> PyResult<Self> {
        let (height, width) = image_size((height, width))?;
        let rows = positions("rows", &rows)?;
        let cols = positions("cols", &cols)?;
        // Grid::new checks the positions against the image before any buffer is sized by them.
        let grid = make_grid(&rows, &cols, height, width)?;
        let m = grid.pilot_count();
        let shape = parse_neighbourhood(neighbourhood).map_err(|_| {
            PyValueError::new_err(format!("neighbourhood must be one of 'square', 'diamond', '8nn'; got {neighbourhood:?}"))
        })?;
        let seed = seed.as_ref().map(parse_seed).transpose()?.unwrap_or(0);
        let options = StreamOptions { count: parse_count(count, m)?, neighbourhood: shape, seed, tau: parse_tau(tau)? };
        let mut scratch = vec![0.0f64; stream_scratch_len(cols.len())];
        let mut selected = vec![0u8; bitmap::bitmap_bytes(m)];
        let state = KernelStreamer::new(&grid, options, &mut scratch, &mut selected)
            .map_err(|e| kernel_error("Streamer", e))?
            .suspend();
        let emitted = Vec::with_capacity(cols.len() * shape.k());
        Ok(Streamer { rows, cols, height, width, options, scratch, selected, state, end: None, emitted })
    }

    /// The next pilot row; returns the refinement positions emitted (int64, emission order).
    fn push_row<'py>(&mut self, py: Python<'py>, values: PyArrayLike1<'py, f64, AllowTypeChange>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        self.check_open()?;
        let view = values.as_array();
        if view.len() != self.cols.len() {
            return Err(PyValueError::new_err(format!("values must hold len(cols) = {} pilot values; got {}", self.cols.len(), view.len())));
        }
        if self.state.rows_in() >= self.rows.len() {
            return Err(PyValueError::new_err(format!("all {} pilot rows were pushed: call finish()", self.rows.len())));
        }
        let row: Cow<'_, [f64]> = match view.as_slice() {
            Some(slice) => Cow::Borrowed(slice),
            None => Cow::Owned(view.iter().copied().collect()),
        };
        self.step(#[inline(always)] |streamer, out| streamer.push_row(&row, &mut |index| out.push(index as i64)))
            .map_err(|e| kernel_error("Streamer.push_row(values)", e))?;
        Ok(PyArray1::from_slice(py, &self.emitted))
    }

    /// Ends the frame (every pilot row pushed); returns the last row's refinement positions.
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        self.check_open()?;
        if self.state.rows_in() != self.rows.len() {
            return Err(PyValueError::new_err(format!(
                "finish() needs all {} pilot rows; {} were pushed",
                self.rows.len(),
                self.state.rows_in()
            )));
        }
        let grid = Grid::new(&self.rows, &self.cols, self.height, self.width).map_err(|e| kernel_error("Streamer", e))?;
        let streamer = KernelStreamer::resume(&grid, self.options, &mut self.scratch, &mut self.selected, self.state)
            .map_err(|e| kernel_error("Streamer.finish", e))?;
        let mut out = Vec::with_capacity(self.cols.len() * self.options.neighbourhood.k());
        let end = isa::run(#[inline(always)] || streamer.finish(&mut |index| out.push(index as i64)))
            .map_err(|e| kernel_error("Streamer.finish", e))?;
        self.end = Some(end);
        Ok(out.into_pyarray(py))
    }

    /// Pilot rows pushed so far.
    #[getter]
    fn rows_pushed(&self) -> usize {
        self.state.rows_in()
    }

    /// tau used for the last row drawn (after finish(): carry it to the next frame).
    #[getter]
    fn tau(&self) -> Option<f64> {
        self.end.map(|end| end.tau)
    }

    /// The expected number of representatives (sum of the probabilities used), after finish().
    #[getter]
    fn expected(&self) -> Option<f64> {
        self.end.map(|end| end.expected)
    }

    /// S_eta as a bool array over the pilot grid (raster order), after finish().
    #[getter]
    fn selected<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<bool>>> {
        self.end.map(|_| unpack_bits(py, &self.selected, self.grid().pilot_count()))
    }
}

fn zeroed<T: Default + Clone>(name: &str, len: usize) -> PyResult<Vec<T>> {
    let mut buffer = Vec::new();
    buffer
        .try_reserve_exact(len)
        .map_err(|_| PyMemoryError::new_err(format!("{name}: cannot allocate {len} working values")))?;
    buffer.resize(len, T::default());
    Ok(buffer)
}

/// The samples of a reconstruction, as `biharmonic_fill` and `harmonic_fill` take them: as many
/// values as indices, at least one, every value finite. Returns the values.
pub(crate) fn check_samples(
    indices: &PyArrayLike1<'_, i64, AllowTypeChange>,
    values: &PyArrayLike1<'_, f64, AllowTypeChange>,
) -> PyResult<Vec<f64>> {
    let values = values.as_array();
    if indices.len() != values.len() {
        return Err(PyValueError::new_err(format!(
            "indices and values must have the same length; got {} and {}",
            indices.len(),
            values.len()
        )));
    }
    if indices.len() == 0 {
        return Err(PyValueError::new_err("indices must hold at least one sample"));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("values must be finite (leave no-returns out)"));
    }
    Ok(values.iter().copied().collect())
}

/// The flat sample indices as u32, each in [0, `n`) (the kernels refuse others, but only this
/// side can say which index).
pub(crate) fn pixel_indices(indices: &PyArrayLike1<'_, i64, AllowTypeChange>, n: usize) -> PyResult<Vec<u32>> {
    indices
        .as_array()
        .iter()
        .map(|&i| {
            if (0..n as i64).contains(&i) {
                Ok(i as u32)
            } else {
                Err(PyValueError::new_err(format!("indices must lie in [0, {n}); got {i}")))
            }
        })
        .collect()
}

/// The real-time reconstruction of `sparsescan.reconstruct.biharmonic` (its numpy reference):
/// the (H, W) float64 map through `values` at the distinct flat `indices` of an image of
/// `size` = (H, W). Returns (map, pyramid levels, final residual norm).
#[pyfunction]
#[pyo3(signature = (indices, values, size, *, iterations = 10, edge = Some(0.01)))]
fn biharmonic_fill<'py>(
    py: Python<'py>,
    indices: PyArrayLike1<'py, i64, AllowTypeChange>,
    values: PyArrayLike1<'py, f64, AllowTypeChange>,
    size: (i64, i64),
    iterations: i64,
    edge: Option<f64>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, usize, f64)> {
    let (height, width) = image_size(size)?;
    let iterations = parse_iterations(iterations)?;
    if let Some(e) = edge {
        if !(e > 0.0 && e.is_finite()) {
            return Err(PyValueError::new_err(format!("edge must be a finite number > 0 or None; got {e}")));
        }
    }
    let n = height * width;
    let values = check_samples(&indices, &values)?;
    let flat_indices = pixel_indices(&indices, n)?;
    let scratch_len = biharmonic_scratch_len(height, width).map_err(|e| kernel_error("biharmonic_fill(size)", e))?;
    let mut scratch: Vec<f32> = zeroed("biharmonic_fill", scratch_len)?;
    let mut out: Vec<f64> = zeroed("biharmonic_fill", n)?;
    let end = py
        .allow_threads(|| {
            isa::run(#[inline(always)] || kernel_biharmonic(height, width, &flat_indices, &values, iterations, edge, &mut scratch, &mut out))
        })
        .map_err(|e| kernel_error("biharmonic_fill", e))?;
    let array = Array2::from_shape_vec((height, width), out).expect("shape matches length");
    Ok((array.into_pyarray(py), end.levels, end.residual))
}

/// The simulated sensor's check-and-set (`sparsescan.sensor.SimulatedLidar.measure`) in one pass
/// over `indices` (int64): each must lie in [0, len(depth)) and be unmarked in `measured` (the
/// sensor's bool map of measured pixels, len(depth) entries), which is set for each index as it
/// goes, so a repeat inside the call and one of an earlier call are both a marked entry. Each
/// index and the depth at it are written to `record_indices` and `record_values` (the sensor's
/// whole record, of one length) from entry `start` on: the caller passes its buffers, not slices
/// of them, which would be two more arrays per call. Returns whether every check passed; when
/// one fails, `measured` is as it was (the record's entries are left to be overwritten) and the
/// caller's own checks give the exact error.
#[pyfunction]
fn sensor_measure<'py>(
    indices: numpy::PyReadonlyArray1<'py, i64>,
    depth: numpy::PyReadonlyArray1<'py, f64>,
    measured: &Bound<'py, PyArray1<bool>>,
    record_indices: &Bound<'py, PyArray1<i64>>,
    record_values: &Bound<'py, PyArray1<f64>>,
    start: usize,
) -> PyResult<bool> {
    let indices = indices.as_slice().map_err(|_| contiguous("indices"))?;
    let mut record = SensorRecord::borrow(&depth, measured, record_indices, record_values)?;
    match record.measure(indices.iter().copied(), indices.len(), start)? {
        Measurement::Recorded => Ok(true),
        Measurement::Refused => Ok(false),
        Measurement::NoRoom { indices: indices_len, values: values_len } => Err(PyValueError::new_err(format!(
            "record_indices and record_values must have one length, with room for len(indices) = {} \
             entries from start = {start}; got lengths {indices_len} and {values_len}",
            indices.len()
        ))),
    }
}

/// How a [`SensorRecord::measure`] went.
enum Measurement {
    /// Every index passed and is recorded.
    Recorded,
    /// An index is out of range or measured before: nothing is marked.
    Refused,
    /// The record (of these lengths) has no room from the start: nothing is read or written.
    NoRoom { indices: usize, values: usize },
}

fn contiguous(name: &str) -> PyErr {
    PyValueError::new_err(format!("{name} must be a contiguous 1-D array"))
}

/// The simulated sensor's state, borrowed from its arrays for one measurement: the depth map,
/// the map of measured pixels and the record of indices and values.
struct SensorRecord<'py, 'a> {
    depth: &'a [f64],
    marks: numpy::PyReadwriteArray1<'py, bool>,
    record_indices: numpy::PyReadwriteArray1<'py, i64>,
    record_values: numpy::PyReadwriteArray1<'py, f64>,
}

impl<'py, 'a> SensorRecord<'py, 'a> {
    fn borrow(
        depth: &'a numpy::PyReadonlyArray1<'py, f64>,
        measured: &Bound<'py, PyArray1<bool>>,
        record_indices: &Bound<'py, PyArray1<i64>>,
        record_values: &Bound<'py, PyArray1<f64>>,
    ) -> PyResult<Self> {
        use numpy::PyArrayMethods;
        let depth = depth.as_slice().map_err(|_| contiguous("depth"))?;
        let marks = measured.try_readwrite().map_err(|_| PyValueError::new_err("measured must be writeable"))?;
        let record_indices = record_indices
            .try_readwrite()
            .map_err(|_| PyValueError::new_err("record_indices must be writeable and not alias the other arrays"))?;
        let record_values = record_values
            .try_readwrite()
            .map_err(|_| PyValueError::new_err("record_values must be writeable and not alias the other arrays"))?;
        Ok(SensorRecord { depth, marks, record_indices, record_values })
    }

    /// The check-and-set of `sensor_measure` over the `len` indices of `indices`.
    fn measure(&mut self, indices: impl Iterator<Item = i64> + Clone, len: usize, start: usize) -> PyResult<Measurement> {
        let depth = self.depth;
        let marks = self.marks.as_slice_mut().map_err(|_| contiguous("measured"))?;
        let record_indices = self.record_indices.as_slice_mut().map_err(|_| contiguous("record_indices"))?;
        let record_values = self.record_values.as_slice_mut().map_err(|_| contiguous("record_values"))?;
        if marks.len() != depth.len() {
            return Err(PyValueError::new_err(format!(
                "measured must have len(depth) = {} entries; got {}",
                depth.len(),
                marks.len()
            )));
        }
        if record_indices.len() != record_values.len() || record_indices.len().saturating_sub(start) < len {
            return Ok(Measurement::NoRoom { indices: record_indices.len(), values: record_values.len() });
        }
        let end = start + len;
        let (out_indices, out_values) = (&mut record_indices[start..end], &mut record_values[start..end]);
        // One pass: on this machine each pass over the indices costs about as much as the work in it.
        let mut accepted = 0;
        for ((index, out_index), out_value) in indices.clone().zip(out_indices.iter_mut()).zip(out_values.iter_mut()) {
            // A negative index has no usize; one past the end has no entry: both refused here.
            let Ok(position) = usize::try_from(index) else { break };
            let (Some(mark), Some(&value)) = (marks.get_mut(position), depth.get(position)) else { break };
            if *mark {
                break;
            }
            *mark = true;
            *out_index = index;
            *out_value = value;
            accepted += 1;
        }
        if accepted < len {
            // Only entries that were unmarked were set, so clearing them restores the map.
            for index in indices.take(accepted) {
                if let Some(mark) = marks.get_mut(index as usize) {
                    *mark = false;
                }
            }
            return Ok(Measurement::Refused);
        }
        Ok(Measurement::Recorded)
    }
}

/// The Rust kernel of docs/kernel.md (see native/README.md).
/// The version of this module's Python interface: what `sparsescan.engine.ABI_VERSION` expects.
/// Raise both together whenever a function's arguments, results or presence change, so that a
/// build left over from an older source fails at import instead of misbehaving in a frame.
const ABI_VERSION: u32 = 6;

#[pymodule]
fn _native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_function(wrap_pyfunction!(morphological::morphological_fill, module)?)?;
    module.add_function(wrap_pyfunction!(grid_positions, module)?)?;
    module.add_function(wrap_pyfunction!(gradient_magnitude, module)?)?;
    module.add_function(wrap_pyfunction!(solve_tau, module)?)?;
    module.add_function(wrap_pyfunction!(select_representatives, module)?)?;
    module.add_function(wrap_pyfunction!(splitmix64_uniform, module)?)?;
    module.add_function(wrap_pyfunction!(expand_representatives, module)?)?;
    module.add_function(wrap_pyfunction!(refine_knn, module)?)?;
    module.add_function(wrap_pyfunction!(instruction_sets, module)?)?;
    module.add_function(wrap_pyfunction!(instruction_set, module)?)?;
    module.add_function(wrap_pyfunction!(use_instruction_set, module)?)?;
    module.add_function(wrap_pyfunction!(stream_refine, module)?)?;
    module.add_class::<Streamer>()?;
    module.add_function(wrap_pyfunction!(biharmonic_fill, module)?)?;
    module.add_function(wrap_pyfunction!(harmonic::harmonic_fill, module)?)?;
    module.add_function(wrap_pyfunction!(l1tv2::l1_tv2_step, module)?)?;
    module.add_function(wrap_pyfunction!(sensor_measure, module)?)?;
    module.add_function(wrap_pyfunction!(visibility::hidden_returns, module)?)?;
    module.add("ABI_VERSION", ABI_VERSION)?;
    module.add("SHAPES", ("square", "diamond", "8nn"))?;
    module.add("SOLVERS", ("exact", "bisection", "fixed"))?;
    module.add("DRAWS", ("random", "deterministic"))?;
    Ok(())
}
