"""The result of sampling: where the LiDAR measured, what it got, and what must be stored."""

from __future__ import annotations

from dataclasses import dataclass, field

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .sensor import SimulatedLidar, Stage

#: How the sampling pattern is coded for storage or transmission (Sec. III-B, IV-E):
#: "none" for a grid (it is fixed, eq. 20), "representatives" for the k-NN sampler's S_eta
#: bitmap of M_alpha bits (eq. 31), "full" for an irregular pattern's N-bit map (eq. 15),
#: "predicted" for a temporal planner's plan, which a receiver rebuilds from its previous decoded
#: frame and the pose (no bits; sparsescan.sampling.temporal).
PATTERN_KINDS = ("none", "representatives", "full", "predicted")

_INT64 = np.dtype(np.int64)
_FLOAT64 = np.dtype(np.float64)


def _frozen_array(array: ArrayLike, dtype: np.dtype) -> np.ndarray:
    """``array`` as ``dtype``, made read-only in place (the caller's own array, when it already is
    one of ``dtype``: unlike the sensor's read-only views, nothing is left writeable)."""
    array = np.asarray(array, dtype=dtype)
    if array.flags.writeable:
        array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False, init=False)
class Acquisition:
    """One sampled frame.

    Attributes
    ----------
    shape: (H, W) of the field of view.
    indices: flat indices ``row * W + col`` in measurement order, stage by stage.
    values: the measured normalised depth, NaN for a no-return.
    stages: the sensor's record of every measurement call (pilot, refinement, ...).
    sampler: the sampler's name; ``params`` its parameters, ``ratio_target`` the budget xi.
    pattern_kind: one of PATTERN_KINDS; ``pattern_code`` the stored bits (bool array) or None.
    info: sampler diagnostics (tau, its iteration count, eta, ...).

    ``indices`` and ``values`` are held as read-only int64 and float64 arrays (an array given
    writeable is made read-only).
    """

    shape: tuple[int, int]
    indices: NDArray[np.int64]
    values: NDArray[np.float64]
    stages: tuple[Stage, ...]
    sampler: str
    ratio_target: float
    pattern_kind: str = "full"
    pattern_code: NDArray[np.bool_] | None = None
    params: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    # Written by hand: a frame loop builds one per frame, and the generated frozen __init__ sets
    # each field through object.__setattr__ before __post_init__ sets two of them again.
    def __init__(self, shape: tuple[int, int], indices: ArrayLike, values: ArrayLike, stages: tuple[Stage, ...],
                 sampler: str, ratio_target: float, pattern_kind: str = "full",
                 pattern_code: NDArray[np.bool_] | None = None, params: dict[str, Any] | None = None,
                 info: dict[str, Any] | None = None) -> None:
        if pattern_kind not in PATTERN_KINDS:
            raise ValueError(f"pattern_kind must be one of {PATTERN_KINDS}; got {pattern_kind!r}")
        indices, values = _frozen_array(indices, _INT64), _frozen_array(values, _FLOAT64)
        if indices.shape != values.shape or indices.ndim != 1:
            raise ValueError("indices and values must be 1-D arrays of the same length")
        if type(shape) is not tuple or len(shape) != 2 or type(shape[0]) is not int or type(shape[1]) is not int:
            shape = (int(shape[0]), int(shape[1]))
        # The instance's own dict: a frozen dataclass refuses attribute assignment.
        self.__dict__.update(shape=shape, indices=indices, values=values, stages=stages, sampler=sampler,
                             ratio_target=ratio_target, pattern_kind=pattern_kind, pattern_code=pattern_code,
                             params={} if params is None else params, info={} if info is None else info)

    @classmethod
    def measured_by(cls, lidar: SimulatedLidar, **fields: Any) -> Acquisition:
        """The frame ``lidar`` has measured: its record (every index and value in measurement
        order) and its stages, with the sampler's ``fields`` (sampler, ratio_target, pattern...).

        A sampler builds its Acquisition this way, so the frame holds exactly what the sensor
        measured, with no copy.
        """
        return cls(shape=lidar.shape, indices=lidar.measured_indices, values=lidar.measured_values,
                   stages=lidar.stages, **fields)

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]

    @property
    def samples(self) -> int:
        return int(self.indices.size)

    @property
    def ratio_achieved(self) -> float:
        return self.samples / self.size

    @property
    def pilot_samples(self) -> int:
        return sum(s.count for s in self.stages if s.name == "pilot")

    @property
    def refined_samples(self) -> int:
        return self.samples - self.pilot_samples

    @property
    def t_pos_s(self) -> float:
        """The sampler's compute time over all stages (eq. 10's sum of t_pos)."""
        return float(sum(s.t_pos_s for s in self.stages))

    @property
    def pattern_bits(self) -> int:
        """Bits needed to store the pattern: 0 (grid), M_alpha (k-NN), N (irregular)."""
        if self.pattern_kind in ("none", "predicted"):
            return 0
        if self.pattern_kind == "full":
            return self.size
        return int(self.pattern_code.size) if self.pattern_code is not None else 0

    def memory_bits(self, bits_per_sample: int = 8) -> int:
        """The measured G(xi, n, S): samples x n + pattern bits (eq. 15, 20, 31).

        Parameters
        ----------
        bits_per_sample : int
            n, the bits of one stored depth value (>= 1).

        Returns
        -------
        int
            The memory the frame needs, in bits.
        """
        from .budget import check_bits

        return self.samples * check_bits(bits_per_sample) + self.pattern_bits

    @property
    def mask(self) -> NDArray[np.bool_]:
        """The sampling map S as a bool (H, W) array."""
        mask = np.zeros(self.size, dtype=bool)
        mask[self.indices] = True
        return mask.reshape(self.shape)

    @property
    def returned(self) -> NDArray[np.bool_]:
        """Which samples came back with an echo (finite value)."""
        return np.isfinite(self.values)

    @property
    def returned_mask(self) -> NDArray[np.bool_]:
        """The pixels measured with a return, as a bool (H, W) array (the points a point cloud
        out marks as measured)."""
        mask = np.zeros(self.size, dtype=bool)
        mask[self.indices[self.returned]] = True
        return mask.reshape(self.shape)

    def sparse_image(self, fill: float = np.nan) -> NDArray[np.float64]:
        """b = S x (eq. 3) as an (H, W) image, ``fill`` where nothing was measured.

        Parameters
        ----------
        fill : float
            The value of the pixels not measured.

        Returns
        -------
        numpy.ndarray
            float64 (H, W).
        """
        out = np.full(self.size, fill, dtype=np.float64)
        out[self.indices] = self.values
        return out.reshape(self.shape)

    def summary(self, bits_per_sample: int = 8) -> dict[str, Any]:
        """The JSON-ready record the CLI prints.

        Parameters
        ----------
        bits_per_sample : int
            n, for the memory figure (as :meth:`memory_bits`).

        Returns
        -------
        dict
            The sampler and its k-NN options, the size, the ratios and sample counts, the
            pattern and memory, t_pos and the scalar diagnostics of ``info``.
        """
        return {
            "sampler": self.sampler,
            "neighbourhood": self.params.get("neighbourhood"),
            "k": self.params.get("k"),
            "alpha": self.params.get("alpha"),
            "height": self.shape[0],
            "width": self.shape[1],
            "ratio_target": self.ratio_target,
            "ratio_achieved": self.ratio_achieved,
            "samples": self.samples,
            "pilot_samples": self.pilot_samples,
            "refined_samples": self.refined_samples,
            "no_returns": int((~self.returned).sum()),
            "pattern_kind": self.pattern_kind,
            "pattern_bits": self.pattern_bits,
            "bits_per_sample": bits_per_sample,
            "memory_bits": self.memory_bits(bits_per_sample),
            "t_pos_s": self.t_pos_s,
            **{k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool))},
        }
