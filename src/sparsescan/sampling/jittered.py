"""Jittered grid sampling (stratified sampling): one pixel drawn uniformly inside each cell of the
uniform grid of eq. 25.

The cells are the grid's step x step blocks (``step = sqrt(1 / ratio)``, cell edges at
``floor(i * step)``), so the count is the grid's, close to xi N, and the samples cover the image as
evenly as a grid while no two frames share a pattern. The pattern is irregular, so it is stored as
the N-bit map of eq. 15. It is the worked example of docs/adding-a-sampler.md: this file and one
line in the registry's list are all the library needed to know of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import RngLike, make_rng
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .sampler import SamplerResult, declares


@dataclass(frozen=True)
class JitteredOptions(OptionsRecord):
    """The options of the jittered grid (:data:`jittered_sampler`)."""

    ratio: float = option(check="fraction", help="Sampling ratio xi in (0, 1): one sample per 1/xi pixels.")


def cell_edges(length: int, step: float) -> np.typing.NDArray[np.int64]:
    """Edges ``0 = e_0 < e_1 < ... < e_m = length`` of the cells along an axis."""
    count = max(int(math.ceil(length / step)), 1)
    edges = np.floor(np.arange(count + 1) * step).astype(np.int64)
    edges[-1] = length
    return np.unique(np.minimum(edges, length))


@declares("jittered", JitteredOptions, pattern_kind="full", memory_model="irregular", randomised=True,
          label="Jittered grid",
          help="One pixel drawn uniformly in each cell of the grid (stratified); the N-bit map of eq. 15.")
def jittered_sampler(lidar: SimulatedLidar, options: JitteredOptions, rng: RngLike) -> SamplerResult:
    """One uniformly drawn pixel per cell of the step = sqrt(1/ratio) grid, in raster order of the cells."""
    gen = make_rng(rng)
    lidar.reset_clock()
    height, width = lidar.shape
    step = math.sqrt(1.0 / options.ratio)
    row_edges, col_edges = cell_edges(height, step), cell_edges(width, step)
    row_low, row_size = row_edges[:-1], np.diff(row_edges)
    col_low, col_size = col_edges[:-1], np.diff(col_edges)
    rows = row_low[:, None] + np.floor(gen.random((row_low.size, col_low.size)) * row_size[:, None]).astype(np.int64)
    cols = col_low[None, :] + np.floor(gen.random((row_low.size, col_low.size)) * col_size[None, :]).astype(np.int64)
    indices = (rows * width + cols).ravel()
    lidar.measure(indices, stage="pilot")
    return SamplerResult(options.ratio, info={"step": step, "cells": int(indices.size)})


__all__ = ["JitteredOptions", "cell_edges", "jittered_sampler"]
