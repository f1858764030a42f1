"""A decoded frame: its header's fields, the rebuilt positions and the samples, and the
:class:`~sparsescan.acquisition.Acquisition` they give for reconstruction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..acquisition import Acquisition
from ..sensor import Stage


@dataclass(frozen=True, eq=False)
class Frame:
    """A decoded frame: positions and quantised samples in canonical order.

    ``codes`` are the stored n-bit integers, ``values`` their dequantised depths (NaN for a no
    echo). ``pattern_code`` is the stored pattern (S_eta or the N-bit map, flattened bool), None for
    a grid. The header's sampler, ``ratio_target`` and ``params`` come back as they were written.
    """

    shape: tuple[int, int]
    bits: int
    sampler: str
    ratio_target: float
    params: dict
    pattern_kind: str
    pattern_code: np.ndarray | None
    indices: np.ndarray
    codes: np.ndarray
    values: np.ndarray
    no_echo_reserved: bool
    pilot_count: int = 0

    @property
    def samples(self) -> int:
        return int(self.indices.size)

    @property
    def pattern_bits(self) -> int:
        return 0 if self.pattern_code is None else int(self.pattern_code.size)

    @property
    def payload_bits(self) -> int:
        """G(xi, n, S) of this frame: pattern bits + samples x n."""
        return self.pattern_bits + self.samples * self.bits

    def to_acquisition(self) -> Acquisition:
        """An Acquisition of the dequantised samples (for reconstruction).

        The frame stores no timing, so the stages carry ``t_pos_s = 0``: a k-NN frame has a
        "pilot" and a "refinement" stage, a grid a "pilot" stage, an irregular pattern one
        "decoded" stage.
        """
        stages: tuple[Stage, ...]
        if self.pattern_code is not None and self.pattern_kind in ("representatives", "predicted"):
            stages = (Stage("pilot", _readonly(self.indices[:self.pilot_count]), 0.0),
                      Stage("refinement", _readonly(self.indices[self.pilot_count:]), 0.0))
        else:
            name = "pilot" if self.pattern_kind == "none" else "decoded"
            stages = (Stage(name, _readonly(self.indices), 0.0),)
        return Acquisition(shape=self.shape, indices=self.indices, values=self.values, stages=stages,
                           sampler=self.sampler, ratio_target=self.ratio_target,
                           pattern_kind=self.pattern_kind, pattern_code=self.pattern_code,
                           params=dict(self.params), info={"decoded_bits": self.bits})


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=np.int64)
    array.setflags(write=False)
    return array
