"""KITTI frames as scenes: any object frame of the data directory by its number, or any frame's files by path.

``kitti/<frame>/range`` is the scan as a range image (:mod:`sparsescan.data.range_image`),
``kitti/<frame>/camera`` the scan projected into the left colour camera (image_2) with its colour
view (:mod:`sparsescan.data.camera`). Options ride on the name as a query:
``kitti/000000/range?fov=-90,90&columns=1000&max_range=80``, ``kitti/000000/camera?max_depth=80``.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..options import OptionsRecord, option
from ..scene import Scene
from .calibration import read_kitti_calibration
from .camera import camera_scene
from .errors import CorruptFileError, DataError, SceneNotFoundError
from .pointcloud import read_kitti_bin
from .range_image import DEFAULT_FOV_DEG, DEFAULT_MAX_RANGE_M, range_image_scene
from .registry import DATA_DIR_ENV, KITTI_OBJECT_DIR, resolve_data_dir

logger = logging.getLogger(__name__)

@dataclass(frozen=True)
class KittiRangeOptions(OptionsRecord):
    """The options of a KITTI frame's range image (``kitti/000000/range?fov=-90,90&columns=1000``)."""

    fov: tuple[float, float] = option(DEFAULT_FOV_DEG, help="Horizontal field of view MIN,MAX in degrees.")
    columns: int | None = option(None, help="Azimuth bins (default: the field of view over the scan's step).",
                                 check="positive_int", optional=True)
    max_range: float = option(DEFAULT_MAX_RANGE_M, help="The range (m) normalised depth 1 stands for.",
                              check="positive")


@dataclass(frozen=True)
class KittiCameraOptions(OptionsRecord):
    """The options of a KITTI frame projected into the camera (``kitti/000000/camera?max_depth=80``)."""

    max_depth: float = option(DEFAULT_MAX_RANGE_M, help="The depth (m) normalised depth 1 stands for.",
                              check="positive")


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


def load_kitti_object(frame: str, view: str, record: KittiRangeOptions | KittiCameraOptions, *,
                      data_dir: str | os.PathLike[str] | None = None) -> Scene:
    """Any KITTI object frame of the data directory as the scene ``view`` makes of it.

    Parameters
    ----------
    frame
        The frame's number, six digits (``"000001"``).
    view
        ``"range"`` (the scan as a range image) or ``"camera"`` (projected into image_2).
    record
        The view's options (:class:`KittiRangeOptions` or :class:`KittiCameraOptions`).
    data_dir
        The data directory (default: ``$SPARSESCAN_DATA``); the frame's files are under
        ``kitti/object/training/`` as the benchmark unpacks.

    Returns
    -------
    Scene
        The range image or the camera view, named ``kitti/<frame>/<view>``.

    Raises
    ------
    SceneNotFoundError
        The frame's scan is not in the data directory (the frames that are are listed).
    DataError
        A file of the frame is missing or damaged.
    """
    root = resolve_data_dir(data_dir) / KITTI_OBJECT_DIR
    scan = root / "velodyne" / f"{frame}.bin"
    name = f"kitti/{frame}/{view}"
    if not scan.is_file():
        scans = root / "velodyne"
        present = sorted(path.stem for path in scans.glob("*.bin")) if scans.is_dir() else []
        raise SceneNotFoundError(
            f"scene {name} is not in the data directory {resolve_data_dir(data_dir)} (looked for {scan}; frames "
            f"there: {', '.join(present[:20]) or 'none'}); KITTI frames are not downloaded: put the object "
            f"benchmark's files there or set {DATA_DIR_ENV}")
    if view == "range":
        assert isinstance(record, KittiRangeOptions)  # the family picks the record by the view
        scene = load_kitti_range(scan, name=name, fov_deg=record.fov, columns=record.columns,
                                 max_range_m=record.max_range)
    else:
        assert isinstance(record, KittiCameraOptions)
        scene = load_kitti_camera(scan, name=name, max_depth_m=record.max_depth)
    logger.info("%s: %dx%d from %s, %.1f %% of pixels with a return", scene.name, *scene.shape, scan,
                100.0 * scene.metadata["fill_share"])
    return scene


__all__ = ["KITTI_OBJECT_DIR", "KittiCameraOptions", "KittiRangeOptions", "kitti_frame_paths", "load_kitti_camera",
           "load_kitti_object", "load_kitti_range"]
