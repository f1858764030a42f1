"""Shared fixtures.

``data_dir`` is the test-data directory: ``$SPARSESCAN_DATA`` when set, else ``../shared/data``
next to the repository. Tests that need it skip cleanly when it is absent. ``aloe`` and ``art`` are
small crops (96x128, with depth edges and some unknown pixels) of two of the paper's testbeds, under the default
``unknown="mask"`` convention; ``aloe_full``/``art_full`` are the whole images. Scenes are
immutable, so the fixtures are shared by the whole session.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sparsescan.data import load_scene

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"

#: (row0, col0, height, width) windows used by the ``aloe`` and ``art`` fixtures.
ALOE_CROP = (192, 272, 96, 128)
ART_CROP = (144, 16, 96, 128)


def _test_data_dir() -> Path | None:
    candidate = Path(os.environ.get("SPARSESCAN_DATA") or SHARED_DATA)
    return candidate if (candidate / "middlebury").is_dir() else None


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """The SPARSESCAN_DATA directory (Middlebury 2005/2006 ThirdSize); skips when absent."""
    found = _test_data_dir()
    if found is None:
        pytest.skip("test data not found: set SPARSESCAN_DATA or provide ../shared/data")
    return found


#: The shared KITTI raw drive (frames 0-19), relative to the data directory.
RAW_DRIVE = "kitti/raw/2011_09_26/2011_09_26_drive_0009_sync"


@pytest.fixture(scope="session")
def raw_drive_dir(data_dir) -> Path:
    """The shared KITTI raw drive's folder; skips when the test data lacks it."""
    path = data_dir / RAW_DRIVE
    if not (path / "velodyne_points" / "data" / "0000000000.bin").is_file():
        pytest.skip("the KITTI raw drive is not in the test data")
    return path


@pytest.fixture(scope="session")
def aloe(data_dir):
    """A 96x128 crop of Middlebury 2006 Aloe (with colour), unknown pixels masked."""
    return load_scene("middlebury/2006/Aloe", data_dir=data_dir, crop=ALOE_CROP)


@pytest.fixture(scope="session")
def art(data_dir):
    """A 96x128 crop of Middlebury 2005 Art (with colour), unknown pixels masked."""
    return load_scene("middlebury/2005/Art", data_dir=data_dir, crop=ART_CROP)


@pytest.fixture(scope="session")
def aloe_full(data_dir):
    return load_scene("middlebury/2006/Aloe", data_dir=data_dir)


@pytest.fixture(scope="session")
def art_full(data_dir):
    return load_scene("middlebury/2005/Art", data_dir=data_dir)


@pytest.fixture(scope="session")
def synthetic_scene():
    """A small (48x64) piecewise-planar scene, seed 0: needs no data directory."""
    return load_scene("synthetic/planes?seed=0&shape=48x64")
