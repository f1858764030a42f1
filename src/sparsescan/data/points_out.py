"""Points out: a depth map over a point-cloud scene written back as a point cloud (PLY).

The scene's geometry is the way back: a range image through its beam layout, a camera plane
through the intrinsics (:attr:`sparsescan.Scene.geometry`). The points are in the sensor's
(LiDAR) frame, in metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..scene import Scene
from .pointcloud import write_ply


@dataclass(frozen=True)
class WrittenPoints:
    """What :func:`write_scene_points` wrote: the file, its points, and how many were measured."""

    path: Path
    points: int
    measured: int


def write_scene_points(path, scene: Scene, depth, *, measured=None, text: bool = False) -> WrittenPoints:
    """Write ``depth`` (normalised like ``scene.depth``, (H, W)) as a PLY point cloud in the
    sensor's frame.

    Every pixel with a finite, positive depth becomes a point with the properties ``row``, ``col``
    and ``measured`` (1 where ``measured`` -- the sampled pixels with a return, e.g.
    ``FrameResult.measured`` -- is True, else 0: a reconstructed point). ``measured`` defaults to
    the scene's known pixels. This is the library's one point-cloud writer (``run``, ``stream``
    and ``reconstruct --points`` call it).

    Returns
    -------
    WrittenPoints
        The path, the number of points written and of those marked measured.

    Raises
    ------
    TypeError
        When ``scene`` is no Scene.
    ValueError
        When the scene has no geometry or an array's shape is not the scene's.
    OSError
        When the file cannot be written.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sparsescan.Scene; got {type(scene).__name__}")
    if scene.geometry is None:
        raise ValueError(f"scene {scene.name!r} has no geometry (it was not made from a point cloud): "
                         "there is no way back to points")
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != scene.shape:
        raise ValueError(f"depth must have the scene's shape {scene.shape}; got {depth.shape}")
    measured = scene.valid if measured is None else np.asarray(measured, dtype=bool)
    if measured.shape != scene.shape:
        raise ValueError(f"measured must have the scene's shape {scene.shape}; got {measured.shape}")
    original = scene.to_original(depth)
    keep = np.isfinite(original) & (original > 0)
    xyz = scene.geometry.points(np.where(keep, original, 0.0), keep)
    rows, cols = np.nonzero(keep)
    write_ply(Path(path), xyz, text=text, properties={
        "row": rows.astype(np.int32), "col": cols.astype(np.int32), "measured": measured[rows, cols].astype(np.uint8),
    })
    return WrittenPoints(Path(path), int(xyz.shape[0]), int(np.count_nonzero(measured[rows, cols])))


__all__ = ["WrittenPoints", "write_scene_points"]
