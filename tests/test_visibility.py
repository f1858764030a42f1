"""The visibility step's two engines: the Rust kernel (``native/kernel/src/visibility.rs``) gives
the numpy reference's mask bit for bit, on any sparse map and every reach."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sparsescan.engine import native_available
from sparsescan.visibility import MAX_REACH, hidden_returns

needs_kernel = pytest.mark.skipif(not native_available(), reason="the Rust kernel is not built")

# Returns at a few depths (ties with the margin's edge included), no-returns as NaN, 0, negatives
# and inf: everything a caller may hand over.
depth_values = st.one_of(st.just(np.nan), st.just(0.0), st.just(-1.0), st.just(np.inf), st.just(-np.inf),
                         st.sampled_from([0.3, 0.5, 0.8, 1.0, 1.05, 5.0, 20.0]), st.floats(1e-3, 120.0))


@needs_kernel
@settings(max_examples=150, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 24), st.integers(1, 24)), elements=depth_values),
       st.integers(1, MAX_REACH), st.sampled_from([0.0, 0.05, 0.5, 0.99]), st.sampled_from([1e-3, 0.5, 3.0]))
def test_the_kernel_hides_exactly_what_numpy_hides(depth, reach, tolerance, tolerance_m):
    options = {"reach": reach, "tolerance": tolerance, "tolerance_m": tolerance_m}
    expected = hidden_returns(depth, engine="numpy", **options)
    got = hidden_returns(depth, engine="native", **options)
    assert got.dtype == np.bool_ and got.shape == depth.shape
    np.testing.assert_array_equal(got, expected)


@needs_kernel
def test_the_kernel_agrees_on_a_scan_like_map_and_on_strided_input():
    rng = np.random.default_rng(3)
    rows, cols = np.indices((90, 160))
    depth = 10.0 + 0.1 * rows + 0.02 * cols
    depth[30:60, 40:90] = 4.0                          # a foreground box
    depth = np.where(rng.random(depth.shape) < 0.3, depth, np.nan)
    depth[rng.random(depth.shape) < 0.05] = 40.0      # returns seen through it
    expected = hidden_returns(depth, engine="numpy")
    assert expected.sum() > 10
    np.testing.assert_array_equal(hidden_returns(depth, engine="native"), expected)
    np.testing.assert_array_equal(hidden_returns(np.asfortranarray(depth), engine="native"), expected)
    np.testing.assert_array_equal(hidden_returns(depth[::2, ::3], engine="native"),
                                  hidden_returns(depth[::2, ::3], engine="numpy"))


def test_bad_engines_and_options_are_named_on_either_engine():
    with pytest.raises(ValueError, match="engine"):
        hidden_returns(np.ones((3, 3)), engine="gpu")
    for engine in ("numpy", "native") if native_available() else ("numpy",):
        with pytest.raises(ValueError, match="reach"):
            hidden_returns(np.ones((3, 3)), reach=MAX_REACH + 1, engine=engine)
        with pytest.raises(ValueError, match="depth"):
            hidden_returns(np.ones(4), engine=engine)
