"""The data layer: loaders, point clouds (range-image and camera-plane scenes), the registry,
downloads, synthetic scenes, and scene sources as typed values (``SceneSource``, the scene
families)."""

from .calibration import KittiCalibration, read_kitti_calibration
from .camera import CameraGeometry, camera_scene, project_to_camera
from .errors import ChecksumError, CorruptFileError, DataError, OfflineError, SceneNotFoundError
from .fetch import FetchResult, fetch_scene, fetch_scenes
from .loaders import load_depth_file
from .npy_depth import load_npy
from .pfm import PfmImage, load_pfm, read_pfm, write_pfm
from .png_depth import load_kitti_depth, load_middlebury
from .kitti import load_kitti_camera, load_kitti_range
from .kitti_raw import KittiRawDrive
from .pointcloud import MAX_POINTS, PointCloud, read_kitti_bin, read_pcd, read_ply, read_point_cloud, write_ply
from .points_out import write_scene_points
from .range_image import RangeImageGeometry, bin_range_image, range_image_scene, recover_beams
from .registry import (DATA_DIR_ENV, PAPER_TESTBEDS, REGISTRY, RegistryFile, RegistryScene, SceneStatus,
                       default_data_dir, find_scene_file, lookup_scene, registry_names, scene_status)
from .registry import resolve_data_dir as data_dir
from .resolve import crop_scene, load_scene, synthetic_names
from .family import FAMILIES, SceneFamily, register_family
from .source import DEFAULT_SEQUENCE, SceneSource, format_source, parse_sequence, parse_source
from .synthetic import FIG6_PILOT_POSITIONS, default_scene, ellipse, fig6_example, piecewise_planar

__all__ = [
    "KittiCalibration", "read_kitti_calibration", "CameraGeometry", "camera_scene", "project_to_camera",
    "load_kitti_camera", "load_kitti_range", "KittiRawDrive", "MAX_POINTS", "PointCloud", "read_kitti_bin", "read_pcd", "read_ply",
    "read_point_cloud", "write_ply", "write_scene_points", "RangeImageGeometry", "bin_range_image",
    "range_image_scene", "recover_beams",
    "ChecksumError", "CorruptFileError", "DataError", "OfflineError", "SceneNotFoundError",
    "FetchResult", "fetch_scene", "fetch_scenes",
    "PfmImage", "load_depth_file", "load_kitti_depth", "load_middlebury", "load_npy", "load_pfm",
    "read_pfm", "write_pfm",
    "DATA_DIR_ENV", "PAPER_TESTBEDS", "REGISTRY", "RegistryFile", "RegistryScene", "SceneStatus",
    "data_dir", "default_data_dir", "find_scene_file", "lookup_scene", "registry_names", "scene_status",
    "crop_scene", "load_scene", "synthetic_names",
    "FAMILIES", "SceneFamily", "register_family",
    "DEFAULT_SEQUENCE", "SceneSource", "format_source", "parse_sequence", "parse_source",
    "FIG6_PILOT_POSITIONS", "default_scene", "ellipse", "fig6_example", "piecewise_planar",
]
