"""The row-by-row binding of the kernel's Streamer against its one-shot stream_refine."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan import _native
from sparsescan.sampling.kernel.grid import grid_axes


def pilot(height, width, ratio, seed, no_returns=0.0):
    rows, cols = grid_axes((height, width), ratio, minimum=2)
    rng = np.random.default_rng(seed)
    r, c = np.meshgrid(np.arange(rows.size), np.arange(cols.size), indexing="ij")
    x1 = np.where((r - rows.size / 2) ** 2 + (c - cols.size / 3) ** 2 < rows.size * cols.size / 10, 0.8, 0.2 + 0.01 * c)
    x1 = x1 + 0.05 * rng.random(x1.shape)
    x1[rng.random(x1.shape) < no_returns] = np.nan
    return rows, cols, x1


def streamed(x1, rows, cols, height, width, **options):
    streamer = _native.Streamer(rows, cols, height, width, **options)
    batches = [streamer.push_row(row) for row in x1]
    batches.append(streamer.finish())
    return streamer, batches


@settings(max_examples=40, deadline=None)
@given(height=st.integers(8, 60), width=st.integers(8, 60), ratio=st.floats(0.05, 0.5), seed=st.integers(0, 2**32),
       neighbourhood=st.sampled_from(["square", "diamond", "8nn"]), share=st.floats(0.0, 1.0),
       tau=st.one_of(st.none(), st.floats(0.0, 50.0)), no_returns=st.sampled_from([0.0, 0.2]))
def test_row_by_row_emits_the_one_shot_indices(height, width, ratio, seed, neighbourhood, share, tau, no_returns):
    rows, cols, x1 = pilot(height, width, ratio, seed, no_returns)
    count = int(share * x1.size)
    selected, s2, tau_end = _native.stream_refine(x1, rows, cols, height, width, count=count, neighbourhood=neighbourhood,
                                                  seed=seed, tau=tau)
    streamer, batches = streamed(x1, rows, cols, height, width, count=count, neighbourhood=neighbourhood,
                                 seed=seed, tau=tau)
    np.testing.assert_array_equal(np.concatenate(batches), s2)
    np.testing.assert_array_equal(streamer.selected, selected)
    assert streamer.tau == tau_end
    assert streamer.rows_pushed == rows.size


def test_each_row_emits_the_previous_rows_refinement():
    rows, cols, x1 = pilot(80, 90, 0.1, 3)
    streamer, batches = streamed(x1, rows, cols, 80, 90, count=x1.size // 4, seed=3)
    assert batches[0].size == 0  # row 0's gradient needs row 1
    width = 90
    for r, batch in enumerate(batches[1:]):
        if batch.size:
            # The neighbours of pilot row r's representatives lie strictly between its neighbouring pilot rows.
            low = rows[r - 1] if r > 0 else -1
            high = rows[r + 1] if r + 1 < rows.size else 80
            assert low < (batch // width).min() and (batch // width).max() < high
    assert sum(b.size for b in batches) > 0


def test_refuses_bad_rows_and_calls_out_of_order():
    rows, cols, x1 = pilot(40, 40, 0.2, 1)
    streamer = _native.Streamer(rows, cols, 40, 40, count=5)
    with pytest.raises(ValueError, match="values must hold len\\(cols\\)"):
        streamer.push_row(x1[0, :-1])
    with pytest.raises(ValueError, match="pilot values must be finite or NaN"):
        streamer.push_row(np.full(cols.size, np.inf))
    with pytest.raises(ValueError, match="finish\\(\\) needs all"):
        streamer.finish()
    for row in x1:
        streamer.push_row(row)
    with pytest.raises(ValueError, match="call finish"):
        streamer.push_row(x1[0])
    streamer.finish()
    with pytest.raises(ValueError, match="finished"):
        streamer.finish()


@pytest.mark.parametrize(("options", "message"), [
    ({"count": -1}, "count must be"),
    ({"count": 10**9}, "count must be at most"),
    ({"count": 1, "neighbourhood": "hex"}, "neighbourhood must be one of"),
    ({"count": 1, "tau": float("nan")}, "tau must be a finite number"),
    ({"count": 1, "seed": -1}, "seed must be"),
])
def test_refuses_bad_options(options, message):
    rows, cols, _ = pilot(40, 40, 0.2, 1)
    with pytest.raises(ValueError, match=message):
        _native.Streamer(rows, cols, 40, 40, **options)


def test_refuses_a_grid_outside_the_image():
    with pytest.raises(ValueError, match="inside the 10x10 image"):
        _native.Streamer([0, 5, 12], [0, 5], 10, 10, count=1)
    with pytest.raises(ValueError, match="size must be"):
        _native.Streamer([0, 5], [0, 5], 2**40, 2**40, count=1)


def test_splitmix64_uniform_refuses_a_size_it_cannot_hold():
    with pytest.raises(ValueError, match="n must be at most"):
        _native.splitmix64_uniform(0, 2**40)
    assert _native.splitmix64_uniform(0, 3).shape == (3,)


@pytest.mark.parametrize("tau", [None, 0.3])
def test_the_sampler_s_native_engine_measures_the_numpy_pattern_in_the_same_order(tau):
    from sparsescan import Scene, sample
    rng = np.random.default_rng(5)
    depth = np.cumsum(rng.random((61, 47)), axis=1)
    depth = Scene(depth=depth / depth.max(), valid=np.ones(depth.shape, dtype=bool))
    native = sample(depth, "knn-streaming", ratio=0.2, rng=3, tau=tau, engine="native")
    reference = sample(depth, "knn-streaming", ratio=0.2, rng=3, tau=tau, engine="numpy")
    np.testing.assert_array_equal(native.indices, reference.indices)
    np.testing.assert_array_equal(native.values, reference.values)
    np.testing.assert_array_equal(native.pattern_code, reference.pattern_code)
    assert native.info["tau_end"] == reference.info["tau_end"]
    assert [stage.name for stage in native.stages] == [stage.name for stage in reference.stages]
