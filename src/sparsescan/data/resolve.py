"""``load_scene``: one entry point from a name, a path, a :class:`SceneSource` or nothing to a
:class:`Scene` (the name parsed by :mod:`sparsescan.data.source`)."""

from __future__ import annotations

import os

import numpy as np

from ..files import check_name
from ..scene import Scene
from . import synthetic
from .family import FAMILIES
from .loader_checks import check_crop, check_unknown_policy
from .source import SceneSource, parse_source

def synthetic_names() -> tuple[str, ...]:
    """The built-in synthetic scene families (``synthetic/planes``, ...)."""
    return tuple(name for name in FAMILIES if name.startswith("synthetic/"))


def load_scene(source: str | os.PathLike | SceneSource | Scene | None = None, *,
               data_dir: str | os.PathLike | None = None, unknown: str = "mask", crop=None) -> Scene:
    """Load a scene from a source name, a path, a :class:`SceneSource`, or the built-in default.

    Parameters
    ----------
    source:
        - None: the built-in default, ``synthetic/planes`` (piecewise planar, seed 0, 240x320);
        - a name of a scene family (data/family.py), parsed by :func:`parse_source`:
          ``"middlebury/2006/Aloe"`` (also ``"2006/Aloe"`` or ``"Aloe"``, case-insensitive);
          ``"kitti/000001/range"`` or ``"kitti/000001/camera"`` (any KITTI object frame in the data
          directory), with options ``?fov=-90,90&columns=1000&max_range=80`` or ``?max_depth=80``;
          ``"synthetic/planes?seed=3&n_planes=6&shape=120x160"``, ``"synthetic/ellipse?seed=1"``,
          ``"synthetic/fig6"``, ``"synthetic/planes-moving?frames=60&frame=5"`` (one frame);
        - a path to a ``.png`` (8-bit: Middlebury disparity, with ``view<N>.png`` beside it as
          colour; 16-bit: KITTI depth), ``.pfm`` or ``.npy`` file, to a folder holding
          ``disp1.png``, to a point cloud (``.bin`` KITTI, ``.ply``, ``.pcd``: its range image), or
          to a folder of frames (``?frame=k`` picks one, default the first);
        - a :class:`SceneSource`;
        - a :class:`Scene`, passed through (crop and unknown policy applied);
        - any of the names or paths above with ``?size=512x512`` (or ``?size=512``, the longer
          side) and optionally ``&resample=bicubic|bilinear|nearest``: the ground truth resized
          before anything else (data/resize.py; the crop applies to the resized image).
    data_dir:
        Where registry scenes live; default ``$SPARSESCAN_DATA``, then ``~/.local/share/sparsescan``.
    unknown:
        ``"mask"`` (unknown pixels excluded) or ``"zero"`` (kept as the value 0).
    crop:
        ``(row0, col0, height, width)``, or None for the whole image.
    """
    check_unknown_policy(unknown)
    if source is None:
        return finish_scene(synthetic.default_scene(), unknown=unknown, crop=crop)
    if isinstance(source, Scene):
        return finish_scene(source, unknown=unknown, crop=crop)
    if not isinstance(source, (str, os.PathLike, SceneSource)):
        raise TypeError(f"source must be None, a str, an os.PathLike, a SceneSource or a Scene; "
                        f"got {type(source).__name__}")
    if isinstance(source, str):
        check_name(source, what="scene source")  # a 100,000-character name is refused, never passed to the OS
    return finish_scene(parse_source(source).load(data_dir=data_dir), unknown=unknown, crop=crop)


def finish_scene(scene: Scene, *, unknown: str = "mask", crop=None) -> Scene:
    """``scene`` cropped (when ``crop`` is given) under the unknown policy ``unknown``."""
    scene = crop_scene(scene, crop) if crop is not None else scene
    return scene.with_unknown_policy(unknown)


def crop_scene(scene: Scene, crop) -> Scene:
    """The window ``crop = (row0, col0, height, width)`` of a scene, colour and metadata kept."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sparsescan.Scene; got {type(scene).__name__}")
    crop = check_crop(crop, scene.shape)
    if crop is None:
        return scene
    row0, col0, height, width = crop
    window = (slice(row0, row0 + height), slice(col0, col0 + width))
    original_valid = np.asarray(scene.metadata.get("original_valid", scene.valid))[window].copy()
    original_valid.setflags(write=False)
    if not scene.valid[window].any():
        raise ValueError(f"crop {crop} of scene {scene.name!r} holds no valid pixel")
    previous = scene.metadata.get("crop")
    if previous is not None:  # crops compose: record the window in the uncropped image
        crop = (previous[0] + row0, previous[1] + col0, height, width)
    return Scene(
        depth=scene.depth[window], valid=scene.valid[window], name=scene.name, unit=scene.unit,
        unit_scale=scene.unit_scale, unit_offset=scene.unit_offset,
        color=None if scene.color is None else scene.color[window], unknown_policy=scene.unknown_policy,
        metadata=dict(scene.metadata, crop=crop, original_valid=original_valid),
        geometry=None if scene.geometry is None else scene.geometry.crop(row0, col0, height, width),
        pose=scene.pose, timestamp=scene.timestamp,
    )


__all__ = ["crop_scene", "finish_scene", "load_scene", "synthetic_names"]
