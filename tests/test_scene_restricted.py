"""Scene.restricted_to: a scene with fewer known pixels, without the constructor's checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sparsescan.scene import Scene


@settings(max_examples=40, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 9), st.integers(1, 9)),
                  elements=st.one_of(st.just(np.nan), st.floats(0.0, 1.0))),
       st.integers(0, 2**32 - 1), st.sampled_from(["mask", "zero"]))
def test_restricted_to_is_the_scene_built_with_fewer_known_pixels(depth, seed, policy):
    assume(np.isfinite(depth).any())
    scene = Scene(depth=depth, valid=np.isfinite(depth)).with_unknown_policy(policy)
    rng = np.random.default_rng(seed)
    known = scene.valid & (rng.random(scene.shape) < 0.6)
    assume(known.any())
    restricted = scene.restricted_to(known, metadata={"kept": True}, name="part")
    built = Scene(depth=np.where(known, scene.depth, np.nan), valid=known, name="part", unit=scene.unit,
                  unit_scale=scene.unit_scale, metadata={"kept": True})
    np.testing.assert_array_equal(restricted.depth, built.depth)
    np.testing.assert_array_equal(restricted.valid, built.valid)
    assert (restricted.name, restricted.unknown_policy, restricted.metadata) == ("part", "mask", {"kept": True})
    assert not restricted.depth.flags.writeable and not restricted.valid.flags.writeable
    assert scene.valid.sum() >= restricted.valid.sum()        # the source is left as it was


def test_restricted_to_refuses_pixels_outside_valid_none_and_another_shape():
    scene = Scene(depth=np.array([[0.5, np.nan]]), valid=np.array([[True, False]]))
    with pytest.raises(ValueError, match="subset"):
        scene.restricted_to(np.array([[True, True]]), metadata={})
    with pytest.raises(ValueError, match="at least one"):
        scene.restricted_to(np.array([[False, False]]), metadata={})
    with pytest.raises(ValueError, match="shape"):
        scene.restricted_to(np.array([True, False]), metadata={})
