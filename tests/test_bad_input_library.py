"""Bad input through the Python API: declared sizes over the limits (docs/limits.md) refused
before decoding, and the k-NN streaming sampler's underspent budget said out loud."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from corpus.build import _npy_declaring, _png_declaring
from sparsescan.data import load_depth_file
from sparsescan.data.errors import CorruptFileError
from sparsescan.limits import (MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, check_file_bytes, check_image_size,
                               check_sample_count)
from sparsescan.sampling import sample
from sparsescan.scene import scene_from_array


@pytest.mark.parametrize("height, width, error, message", [
    (8192, 8192, None, None),
    (MAX_IMAGE_SIDE, MAX_IMAGE_PIXELS // MAX_IMAGE_SIDE, None, None),
    (8193, 8192, ValueError, "larger than the 67108864 pixels"),
    (MAX_IMAGE_SIDE + 1, 1, ValueError, "height must be 1..65536"),
    (0, 5, ValueError, "height must be 1..65536"),
    (5, 10**160, ValueError, "a 161-digit number"),
    (5.0, 5, TypeError, "must be an integer"),
    (True, 5, TypeError, "must be an integer"),
])
def test_check_image_size(height, width, error, message):
    if error is None:
        assert check_image_size(height, width) == (height, width)
    else:
        with pytest.raises(error, match=message):
            check_image_size(height, width)


def test_check_sample_count_and_file_bytes():
    assert check_sample_count(MAX_IMAGE_PIXELS) == MAX_IMAGE_PIXELS
    with pytest.raises(ValueError, match="more than the 67108864"):
        check_sample_count(MAX_IMAGE_PIXELS + 1)
    with pytest.raises(ValueError, match="more than the 10 bytes"):
        check_file_bytes(11, 10, what="x")


@pytest.mark.parametrize("suffix, data, message", [
    (".png", _png_declaring(30000, 30000), "larger than the 67108864 pixels"),
    (".png", _png_declaring(MAX_IMAGE_SIDE + 1, 2), "width must be 1..65536"),
    (".npy", _npy_declaring((30000, 30000), dtype="<f8"), "larger than the 67108864 pixels"),
    (".npy", _npy_declaring((8192, 8192, 8192), dtype="<f8"), "must hold a non-empty 2-D array"),
    (".pfm", b"Pf\n30000 30000\n-1.0\n" + b"\x00" * 16, "larger than the 67108864 pixels"),
    (".pfm", b"Pf\n" + b"9" * 160 + b" 2\n-1.0\n", "160-digit number"),
])
def test_declared_sizes_over_the_limit_are_refused_before_decoding(tmp_path, suffix, data, message):
    import tracemalloc

    path = tmp_path / f"huge{suffix}"
    path.write_bytes(data)
    tracemalloc.start()
    with pytest.raises(CorruptFileError, match=message):
        load_depth_file(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 8 << 20


def test_a_depth_file_larger_than_any_accepted_image_is_refused_unread(tmp_path, monkeypatch):
    import sparsescan.data.loader_checks as loader_checks

    path = tmp_path / "d.npy"
    np.save(path, np.zeros((4, 4)))
    monkeypatch.setattr(loader_checks, "MAX_DEPTH_FILE_BYTES", 64)
    with pytest.raises(CorruptFileError, match="more than the 64 bytes"):
        load_depth_file(path)


def test_streaming_on_a_flat_scene_warns_with_the_achieved_ratio():
    flat = scene_from_array(np.full((96, 128), 0.5))
    with pytest.warns(RuntimeWarning, match=r"knn-streaming spent 0\.0\d+ of the budget xi=0\.2"):
        acq = sample(flat, "knn-streaming", ratio=0.2, rng=0)
    assert acq.ratio_achieved < 0.8 * 0.2


def test_streaming_on_a_real_scene_spends_its_budget_without_a_warning(aloe):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        acq = sample(aloe, "knn-streaming", ratio=0.2, rng=0)
    assert acq.ratio_achieved >= 0.8 * 0.2
