"""``load_scene``: one entry point from a name, a path or nothing to a :class:`Scene`."""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..files import check_name
from ..scene import Scene
from . import synthetic
from .errors import SceneNotFoundError
from .loader_checks import check_crop, check_unknown_policy
from .loaders import load_depth_file
from .png_depth import load_middlebury
from .resize import resize_scene, split_resize_query
from .registry import find_scene_file, lookup_scene, registry_names

_FILE_SUFFIXES = (".png", ".pfm", ".npy")
#: Point clouds, loaded as a range image at the default layout.
_POINT_CLOUD_SUFFIXES = (".bin", ".ply", ".pcd")

# name -> (generator, {query key: converter}); keys map one to one onto keyword arguments.
#: Each synthetic scene: its generator and the query options it takes, with their types.
_SYNTHETIC: dict[str, tuple[Callable[..., Scene], dict[str, type | str]]] = {
    "planes": (synthetic.piecewise_planar, {"seed": int, "n_planes": int, "shape": "shape"}),
    "ellipse": (synthetic.ellipse, {"seed": int, "n_ellipses": int, "shape": "shape"}),
    "fig6": (synthetic.fig6_example, {"background": float, "plateau": float}),
    "planes-moving": (synthetic.moving_planes, {"seed": int, "frames": int, "frame": int, "n_planes": int,
                                                "shape": "shape"}),
}


def synthetic_names() -> tuple[str, ...]:
    return tuple(f"synthetic/{key}" for key in _SYNTHETIC)


def load_scene(source: str | os.PathLike | Scene | None = None, *, data_dir: str | os.PathLike | None = None,
               unknown: str = "mask", crop=None) -> Scene:
    """Load a scene from a registry name, a file, a synthetic name, or the built-in default.

    Parameters
    ----------
    source:
        - None: the built-in default, ``synthetic/planes`` (piecewise planar, seed 0, 240x320);
        - a registry name, ``"middlebury/2006/Aloe"``, ``"2006/Aloe"`` or ``"Aloe"``
          (case-insensitive), read from the data directory;
        - a path to a ``.png`` (8-bit: Middlebury disparity, with ``view<N>.png`` beside it as
          colour; 16-bit: KITTI depth), ``.pfm`` or ``.npy`` file, or to a folder holding
          ``disp1.png``;
        - ``"kitti/000000/range"`` (the registered KITTI scan as a range image, rows = beams) or
          ``"kitti/000000/camera"`` (projected into the colour camera, colour attached), with
          options as a query: ``?fov=-90,90&columns=1000&max_range=80`` or ``?max_depth=80``;
        - a path to a point cloud (``.bin`` KITTI, ``.ply``, ``.pcd``): its range image;
        - ``"synthetic/planes?seed=3&n_planes=6&shape=120x160"``, ``"synthetic/ellipse?seed=1"``,
          ``"synthetic/fig6"``;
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
        return _finish(synthetic.default_scene(), unknown=unknown, crop=crop)
    if isinstance(source, Scene):
        return _finish(source, unknown=unknown, crop=crop)
    if isinstance(source, os.PathLike):
        return load_depth_file(source, unknown=unknown, crop=crop)
    if not isinstance(source, str):
        raise TypeError(f"source must be None, a str, an os.PathLike or a Scene; got {type(source).__name__}")
    check_name(source, what="scene source")  # a 100,000-character name is refused, never passed to the OS
    rest, request = split_resize_query(source)
    if request is not None:
        resized = resize_scene(load_scene(rest, data_dir=data_dir, unknown=unknown), request)
        return _finish(resized, unknown=unknown, crop=crop)
    if source.strip().lower().startswith("synthetic/"):
        return _finish(_synthetic_from_name(source.strip()), unknown=unknown, crop=crop)
    if source.strip().lower().startswith("kitti/"):
        return _finish(_kitti_from_name(source.strip(), data_dir=data_dir), unknown=unknown, crop=crop)
    path = Path(source).expanduser()
    if path.suffix.lower() in _POINT_CLOUD_SUFFIXES:
        from .pointcloud import read_point_cloud
        from .range_image import range_image_scene

        return _finish(range_image_scene(read_point_cloud(path)), unknown=unknown, crop=crop)
    if path.is_file() or path.suffix.lower() in _FILE_SUFFIXES:
        return load_depth_file(path, unknown=unknown, crop=crop)
    if path.is_dir() and (path / "disp1.png").is_file():  # an unpacked 2-view scene folder
        return load_depth_file(path / "disp1.png", unknown=unknown, crop=crop)
    try:
        entry = lookup_scene(source)
    except KeyError:
        raise SceneNotFoundError(
            f"source {source!r} is neither a file, a registered scene nor a synthetic name; registered: "
            f"{', '.join(n.rsplit('/', 1)[1] for n in registry_names())}; synthetic: {', '.join(synthetic_names())}"
        ) from None
    return load_middlebury(find_scene_file(entry.name, data_dir=data_dir), unknown=unknown, crop=crop,
                           name=entry.name)


def _kitti_from_name(source: str, *, data_dir) -> Scene:
    from .kitti import load_registered_kitti

    name, _, query = source.partition("?")
    try:
        entry = lookup_scene(name)
    except KeyError:
        raise SceneNotFoundError(
            f"source {source!r} names no registered KITTI scene; registered: "
            f"{', '.join(registry_names(collection='kitti'))}"
        ) from None
    return load_registered_kitti(entry, query=query, data_dir=data_dir, source=source)


def _finish(scene: Scene, *, unknown: str, crop) -> Scene:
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
    )


def _synthetic_from_name(source: str) -> Scene:
    body = source[len("synthetic/"):]
    kind, _, query = body.partition("?")
    kind = kind.lower()
    if kind not in _SYNTHETIC:
        raise ValueError(f"unknown synthetic scene {source!r}; choose one of {', '.join(synthetic_names())}")
    generator, allowed = _SYNTHETIC[kind]
    options = {}
    for part in filter(None, query.split("&")):
        key, equals, text = part.partition("=")
        if key not in allowed or not equals:
            raise ValueError(
                f"synthetic scene {source!r}: option {part!r} must be key=value with key one of "
                f"{', '.join(allowed) or '(none)'}"
            )
        if key in options:
            raise ValueError(f"synthetic scene {source!r}: {key} is given twice; give each option once")
        options[key] = _convert(text, allowed[key], key=key, source=source)
    return generator(**options)


def _convert(text: str, kind, *, key: str, source: str):
    try:
        if kind == "shape":
            match = re.fullmatch(r"(\d+)x(\d+)", text)
            if match is None:
                raise ValueError
            return int(match.group(1)), int(match.group(2))
        return kind(text)
    except ValueError:
        expected = "HEIGHTxWIDTH, e.g. 120x160" if kind == "shape" else kind.__name__
        raise ValueError(f"synthetic scene {source!r}: {key} must be {expected}; got {text!r}") from None


__all__ = ["load_scene", "crop_scene", "synthetic_names"]
