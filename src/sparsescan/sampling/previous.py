"""What a temporal sampler may know of the frame before the current one: :class:`PreviousFrame`.

The frame loop (``sparsescan.pipeline``) hands it to a sampler whose registry entry says
``uses_previous=True``. It holds only what the receiver of the frames holds as well: the previous
frame's reconstruction (not its truth), that frame's layout (geometry), its pose and time, and
what the sender's sampler chose to remember of its own previous run (``acquisition``, sender side
only: a plan that must be rebuilt by the receiver may not read it). The current frame is still
learned only through the sensor, at the cells the sampler chooses.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..acquisition import Acquisition
    from ..scene import SceneGeometry


@dataclass(frozen=True, eq=False)
class PreviousFrame:
    """The previous frame as the receiver knows it.

    Attributes
    ----------
    depth:
        The previous frame's reconstruction, float64 (H, W), normalised with ``unit_scale`` and
        ``unit_offset`` (``original = unit_offset + unit_scale * depth``).
    unit_scale, unit_offset:
        That frame's scale to its original unit.
    geometry:
        That frame's layout (range image or camera plane), or None for a plain depth map.
    pose:
        That frame's 4 x 4 sensor-to-world transform, or None where the sequence has no poses.
    timestamp:
        That frame's time in seconds, or None.
    acquisition:
        What the sampler measured on that frame (sender side: ``info`` holds e.g. ``tau_end``).
    index:
        That frame's position in the sequence (0 for the first frame).
    """

    depth: NDArray[np.float64]
    unit_scale: float
    unit_offset: float
    geometry: SceneGeometry | None
    pose: NDArray[np.float64] | None
    timestamp: float | None
    acquisition: Acquisition
    index: int

    def checksum(self) -> int:
        """CRC-32 of the reconstruction's float64 bytes: what a temporal frame's header carries so
        that a receiver knows it rebuilds the plan from the same previous frame as the sender."""
        return zlib.crc32(np.ascontiguousarray(self.depth, dtype=np.float64).tobytes())


__all__ = ["PreviousFrame"]
