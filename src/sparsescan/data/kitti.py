"""KITTI frames as scenes: the registered frame by name, or any frame's files by path.

``kitti/<frame>/range`` is the scan as a range image (:mod:`sparsescan.data.range_image`),
``kitti/<frame>/camera`` the scan projected into the left colour camera (image_2) with its colour
view (:mod:`sparsescan.data.camera`). Options ride on the name as a query:
``kitti/000000/range?fov=-90,90&columns=1000&max_range=80``, ``kitti/000000/camera?max_depth=80``.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from ..scene import Scene
from .calibration import read_kitti_calibration
from .camera import camera_scene
from .errors import CorruptFileError, DataError
from .pointcloud import read_kitti_bin
from .range_image import DEFAULT_FOV_DEG, DEFAULT_MAX_RANGE_M, range_image_scene
from .registry import RegistryScene, find_scene_file

logger = logging.getLogger(__name__)

#: Query keys of each view, with the keyword argument each sets.
RANGE_OPTIONS = {"fov": "fov_deg", "columns": "columns", "max_range": "max_range_m"}
CAMERA_OPTIONS = {"max_depth": "max_depth_m"}


def kitti_frame_paths(velodyne_path: str | os.PathLike[str]) -> dict[str, Path]:
    """The calibration and image_2 files of a frame, beside its ``velodyne/<frame>.bin`` as the
    object benchmark lays them out.

    Parameters
    ----------
    velodyne_path
        The scan, ``<root>/velodyne/<frame>.bin``.

    Returns
    -------
    dict
        ``{"velodyne": scan, "calib": <root>/calib/<frame>.txt, "image_2": <root>/image_2/<frame>.png}``
        (whether they exist is not checked).
    """
    scan = Path(velodyne_path)
    root, frame = scan.parent.parent, scan.stem
    return {"velodyne": scan, "calib": root / "calib" / f"{frame}.txt", "image_2": root / "image_2" / f"{frame}.png"}


def load_kitti_range(velodyne_path: str | os.PathLike[str], *, fov_deg: tuple[float, float] = DEFAULT_FOV_DEG,
                     columns: int | None = None,
                     max_range_m: float = DEFAULT_MAX_RANGE_M, name: str | None = None) -> Scene:
    """A KITTI ``.bin`` scan as a range-image scene: one row per beam, one column per azimuth bin.

    Parameters
    ----------
    velodyne_path
        The scan, ``velodyne/<frame>.bin`` (float32 x, y, z, reflectance).
    fov_deg
        The horizontal field of view (MIN, MAX) in degrees kept in the image.
    columns
        Azimuth bins (default: the field of view over the scan's measured azimuth step).
    max_range_m
        The range that normalised depth 1 stands for, in metres; points farther are dropped.
    name
        Scene name (default from the file).

    Returns
    -------
    Scene
        Range in [0, 1] (NaN where no return), in metres through ``unit_scale``.

    Raises
    ------
    DataError
        The scan is missing, damaged or over the point limit.
    """
    return range_image_scene(read_kitti_bin(velodyne_path), fov_deg=fov_deg, columns=columns,
                             max_range_m=max_range_m, name=name)


def load_kitti_camera(velodyne_path: str | os.PathLike[str], *, calib_path: str | os.PathLike[str] | None = None,
                      image_path: str | os.PathLike[str] | None = None, camera: int = 2,
                      max_depth_m: float = DEFAULT_MAX_RANGE_M, name: str | None = None) -> Scene:
    """A KITTI ``.bin`` scan projected into camera ``camera`` with its colour view.

    Parameters
    ----------
    velodyne_path
        The scan, ``velodyne/<frame>.bin``.
    calib_path
        The frame's calibration (default: ``calib/<frame>.txt`` beside ``velodyne/``).
    image_path
        The colour view (default: ``image_2/<frame>.png`` beside ``velodyne/``).
    camera
        The camera index of the projection matrix ``P<camera>``.
    max_depth_m
        The depth that normalised depth 1 stands for, in metres.
    name
        Scene name (default from the file).

    Returns
    -------
    Scene
        Sparse depth in the camera's image (NaN where no point lands), with the colour view.

    Raises
    ------
    DataError
        A file is missing; :class:`CorruptFileError` when one is damaged (an image that is not
        8-bit RGB, a calibration without ``P<camera>``, ``R0_rect`` or ``Tr_velo_to_cam``).
    """
    from .png_depth import _read_png

    paths = kitti_frame_paths(velodyne_path)
    calibration = read_kitti_calibration(calib_path or paths["calib"], required=(f"P{camera}", "R0_rect",
                                                                                 "Tr_velo_to_cam"))
    image_path = Path(image_path or paths["image_2"])
    if not image_path.is_file():
        raise DataError(f"colour view {image_path} not found (give image_path)")
    color = _read_png(image_path, what="KITTI colour image")
    if color.ndim != 3 or color.shape[2] not in (3, 4) or color.dtype != np.uint8:
        raise CorruptFileError(f"KITTI colour image {image_path} must be 8-bit RGB; got {color.dtype} {color.shape}")
    return camera_scene(read_kitti_bin(velodyne_path), calibration, color=np.ascontiguousarray(color[:, :, :3]),
                        camera=camera, max_depth_m=max_depth_m, name=name)


def _parse_query(query: str, allowed: dict, *, source: str) -> dict:
    options = {}
    for part in filter(None, query.split("&")):
        key, equals, text = part.partition("=")
        if key not in allowed or not equals:
            raise ValueError(f"scene {source!r}: option {part!r} must be key=value with key one of {', '.join(allowed)}")
        if allowed[key] in options:
            raise ValueError(f"scene {source!r}: {key} is given twice; give each option once")
        value: tuple[float, float] | int | float
        try:
            if key == "fov":
                low, high = text.split(",")
                value = (float(low), float(high))
            elif key == "columns":
                value = int(text)
            else:
                value = float(text)
        except ValueError:
            expected = "MIN,MAX in degrees" if key == "fov" else ("an integer" if key == "columns" else "a number")
            raise ValueError(f"scene {source!r}: {key} must be {expected}; got {text!r}") from None
        options[allowed[key]] = value
    return options


def load_registered_kitti(entry: RegistryScene, *, query: str = "", data_dir: str | os.PathLike | None = None,
                          source: str | None = None) -> Scene:
    """The registered KITTI frame as the scene its entry names (range or camera).

    Parameters
    ----------
    entry
        The registry's entry (``kitti/<frame>/range`` or ``kitti/<frame>/camera``).
    query
        Options after "?" in the scene name: ``fov=-45,45``, ``columns=512``, ``max_range=80``
        (range) or ``max_depth=80`` (camera).
    data_dir
        The data directory (default: ``$SPARSESCAN_DATA``).
    source
        The name as written, for messages.

    Returns
    -------
    Scene
        The range image or the camera view.

    Raises
    ------
    ValueError
        An option the entry does not take, or a value that is not a number.
    DataError
        The frame's files are missing or damaged.
    """
    scan = find_scene_file(entry.name, data_dir=data_dir)
    source = source or entry.name
    if entry.view == "range":
        scene = load_kitti_range(scan, name=entry.name, **_parse_query(query, RANGE_OPTIONS, source=source))
    else:
        scene = load_kitti_camera(scan, name=entry.name, **_parse_query(query, CAMERA_OPTIONS, source=source))
    logger.info("%s: %dx%d from %s, %.1f %% of pixels with a return", scene.name, *scene.shape, scan,
                100.0 * scene.metadata["fill_share"])
    return scene


__all__ = ["kitti_frame_paths", "load_kitti_camera", "load_kitti_range", "load_registered_kitti"]
