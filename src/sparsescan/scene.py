"""A depth scene: the ground truth a simulated LiDAR measures.

The depth map is normalised to [0, 1] as in Sec. II-A of the paper (``0 <= x_i <= 1``). Pixels
whose truth is unknown (Middlebury's value 0, KITTI's missing returns, PFM's inf) are either
masked out (``valid`` is False there and ``depth`` holds NaN) or, under the ``unknown="zero"``
convention, kept as the value 0 with ``valid`` all True, as a MATLAB pipeline reading the PNG
would. ``unknown_policy`` records which convention produced the scene so that every reported
number can say how unknown pixels were treated.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import check_depth_array

UNKNOWN_POLICIES = ("mask", "zero")


class SceneGeometry(Protocol):
    """The way back from a scene's pixels to points in the sensor's frame (:attr:`Scene.geometry`):
    a range image's beam layout (``data.range_image.RangeImageGeometry``) or a camera's calibration
    (``data.camera.CameraGeometry``)."""

    @property
    def kind(self) -> str: ...

    @property
    def shape(self) -> tuple[int, int]: ...

    def points(self, depth_in_unit: NDArray[np.float64], mask: NDArray[np.bool_], /) -> NDArray[np.float64]:
        """The (K, 3) point of each pixel in ``mask`` from its depth in the scene's unit."""
        ...

    def crop(self, row0: int, col0: int, height: int, width: int, /) -> SceneGeometry:
        """The geometry of the window ``[row0:row0+height, col0:col0+width]``."""
        ...


@dataclass(frozen=True, eq=False)
class Scene:
    """Ground-truth depth in [0, 1] with its validity mask and its unit.

    Attributes
    ----------
    depth:
        float64 array (H, W) in [0, 1]; NaN where ``valid`` is False.
    valid:
        bool array (H, W): True where the truth is known.
    name:
        Human-readable name (registry name, file name or synthetic generator).
    unit:
        The unit of the original data ("disparity_px", "m", "normalised", ...).
    unit_scale, unit_offset:
        ``original = unit_offset + unit_scale * depth``.
    color:
        Optional colour view aligned with the depth, uint8 (H, W, 3).
    unknown_policy:
        "mask" (unknown pixels excluded) or "zero" (unknown pixels kept as the value 0).
    geometry:
        The way back from pixels to points in the sensor's frame, for scenes made from a point
        cloud (a range image's beam layout, a camera's calibration), or None. It has ``kind``,
        ``shape`` (the scene's), ``points(depth_in_unit, mask) -> (K, 3)`` giving the point of
        each pixel in ``mask`` from its depth in the scene's unit, and
        ``crop(row0, col0, height, width)``.
    pose:
        For a frame of a sequence with recorded ego-motion: the 4 x 4 rigid transform from the
        sensor's frame to the world frame at this frame (float64, last row 0 0 0 1), else None.
    timestamp:
        For a frame of a sequence: its time in seconds on the sequence's clock, else None.
    """

    depth: NDArray[np.float64]
    valid: NDArray[np.bool_]
    name: str = "scene"
    unit: str = "normalised"
    unit_scale: float = 1.0
    unit_offset: float = 0.0
    color: NDArray[Any] | None = None
    unknown_policy: str = "mask"
    metadata: dict[str, Any] = field(default_factory=dict)
    geometry: SceneGeometry | None = None
    pose: NDArray[np.float64] | None = None
    timestamp: float | None = None

    def __post_init__(self) -> None:
        depth = np.asarray(self.depth, dtype=np.float64)
        valid = np.asarray(self.valid, dtype=bool)
        if depth.ndim != 2:
            raise ValueError(f"depth must be a 2-D array (H, W); got shape {depth.shape}")
        if valid.shape != depth.shape:
            raise ValueError(f"valid must have the depth's shape {depth.shape}; got {valid.shape}")
        known = depth[valid]
        if not np.all(np.isfinite(known)):
            raise ValueError("depth must be finite wherever valid is True")
        if known.size and (known.min() < 0.0 or known.max() > 1.0):
            raise ValueError(
                f"depth must be normalised to [0, 1]; got range [{known.min():g}, {known.max():g}]"
            )
        if not valid.any():
            raise ValueError("the scene has no valid pixel: every depth value is unknown")
        if self.unknown_policy not in UNKNOWN_POLICIES:
            raise ValueError(f"unknown_policy must be one of {UNKNOWN_POLICIES}; got {self.unknown_policy!r}")
        depth = np.where(valid, depth, np.nan)
        depth.setflags(write=False)
        valid = valid.copy()
        valid.setflags(write=False)
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "valid", valid)
        if self.color is not None:
            color = np.asarray(self.color)
            if color.shape[:2] != depth.shape:
                raise ValueError(f"color must be aligned with the depth {depth.shape}; got {color.shape}")
            object.__setattr__(self, "color", color)
        if self.geometry is not None and tuple(self.geometry.shape) != depth.shape:
            raise ValueError(f"geometry must have the depth's shape {depth.shape}; got {tuple(self.geometry.shape)}")
        if self.pose is not None:
            object.__setattr__(self, "pose", check_pose(self.pose))
        if self.timestamp is not None:
            if isinstance(self.timestamp, bool) or not isinstance(self.timestamp, (int, float, np.floating)) \
                    or not np.isfinite(self.timestamp):
                raise ValueError(f"timestamp must be a finite number of seconds or None; got {self.timestamp!r}")
            object.__setattr__(self, "timestamp", float(self.timestamp))

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape

    @property
    def size(self) -> int:
        return self.depth.size

    def to_original(self, normalised: ArrayLike) -> NDArray[np.float64]:
        """Convert normalised depth back to the original unit.

        Parameters
        ----------
        normalised : array_like
            Depth on the scene's [0, 1] scale.

        Returns
        -------
        numpy.ndarray
            ``unit_offset + unit_scale * normalised`` (float64).
        """
        return self.unit_offset + self.unit_scale * np.asarray(normalised, dtype=np.float64)

    def with_unknown_policy(self, policy: str) -> "Scene":
        """The same scene under another unknown-pixel convention ("mask" or "zero").

        Parameters
        ----------
        policy : str
            "mask" (unknown pixels excluded) or "zero" (kept as the value 0).

        Returns
        -------
        Scene
            This scene when the policy is already ``policy``, else a new one.

        Raises
        ------
        ValueError
            When ``policy`` is neither.
        """
        if policy not in UNKNOWN_POLICIES:
            raise ValueError(f"unknown_policy must be one of {UNKNOWN_POLICIES}; got {policy!r}")
        if policy == self.unknown_policy:
            return self
        original_valid = self.metadata.get("original_valid", self.valid)
        if policy == "zero":
            depth = np.where(original_valid, np.nan_to_num(self.depth, nan=0.0), 0.0)
            valid = np.ones(self.shape, dtype=bool)
        else:
            depth = np.where(original_valid, self.depth, np.nan)
            valid = original_valid
        metadata = dict(self.metadata, original_valid=original_valid)
        return Scene(
            depth=depth, valid=valid, name=self.name, unit=self.unit, unit_scale=self.unit_scale,
            unit_offset=self.unit_offset, color=self.color, unknown_policy=policy, metadata=metadata,
            geometry=self.geometry, pose=self.pose, timestamp=self.timestamp,
        )

    def restricted_to(self, known: ArrayLike, *, metadata: dict[str, Any], name: str | None = None) -> "Scene":
        """This scene with only the pixels of ``known`` known (the others NaN, ``unknown_policy``
        "mask"), everything else kept: the fast way to drop returns (the visibility step, a
        held-out share). The kept values are not checked again (each was when this scene was
        made), so this costs one pass over the image instead of the constructor's checks.

        Parameters
        ----------
        known : array_like of bool
            (H, W): a subset of :attr:`valid` with at least one pixel.
        metadata : dict
            The new scene's metadata (this scene's is not carried over implicitly).
        name : str, optional
            The new scene's name; default this one's.

        Returns
        -------
        Scene
            A new scene.

        Raises
        ------
        ValueError
            When ``known`` has another shape, no pixel, or a pixel outside :attr:`valid`.
        """
        known = np.asarray(known, dtype=bool)
        if known.shape != self.shape:
            raise ValueError(f"known must have the scene's shape {self.shape}; got {known.shape}")
        if not known.any():
            raise ValueError("known must keep at least one pixel: the scene would have no valid pixel")
        if np.count_nonzero(known & ~self.valid):
            raise ValueError("known must be a subset of the scene's valid pixels")
        # Off valid the depth is NaN already (or valid is everywhere): only the dropped pixels change.
        depth = self.depth.copy()
        np.copyto(depth, np.nan, where=self.valid & ~known)
        depth.setflags(write=False)
        known = known.copy()
        known.setflags(write=False)
        restricted = copy.copy(self)
        for attribute, value in (("depth", depth), ("valid", known), ("unknown_policy", "mask"), ("metadata", dict(metadata)),
                            ("name", self.name if name is None else name)):
            object.__setattr__(restricted, attribute, value)
        return restricted


def check_pose(pose: ArrayLike, *, name: str = "pose") -> NDArray[np.float64]:
    """``pose`` as a read-only float64 4 x 4 rigid transform (rotation, translation, last row 0 0 0 1).

    Parameters
    ----------
    pose : array_like
        The transform from a sensor's frame to the world frame.
    name : str
        The parameter's name in the error message.

    Returns
    -------
    numpy.ndarray
        A read-only float64 copy.

    Raises
    ------
    ValueError
        When it is not 4 x 4, holds NaN/inf, its last row is not 0 0 0 1, or its rotation part is
        not orthonormal with determinant +1 (to 1e-6).
    """
    matrix = np.array(pose, dtype=np.float64)
    if matrix.shape != (4, 4):
        raise ValueError(f"{name} must be a 4 x 4 rigid transform; got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"{name} must be finite; it holds NaN or inf")
    if not np.array_equal(matrix[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name}'s last row must be 0 0 0 1; got {matrix[3].tolist()}")
    rotation = matrix[:3, :3]
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or not np.linalg.det(rotation) > 0.0:
        raise ValueError(f"{name}'s upper-left 3 x 3 block must be a rotation (orthonormal, determinant +1)")
    matrix.setflags(write=False)
    return matrix


def scene_from_array(depth: ArrayLike, *, name: str = "array", valid: ArrayLike | None = None,
                     color: ArrayLike | None = None) -> Scene:
    """Wrap an already normalised depth array (NaN marks unknown pixels).

    Parameters
    ----------
    depth : array_like
        Real (H, W) depth in [0, 1]; NaN marks unknown pixels.
    name : str
        The scene's name.
    valid : array_like of bool, optional
        Known pixels; default: where ``depth`` is finite.
    color : array_like, optional
        A colour view aligned with the depth, (H, W, 3).

    Returns
    -------
    Scene
        The wrapped scene.

    Raises
    ------
    TypeError
        When ``depth`` holds no real numbers.
    ValueError
        When ``depth`` is not 2-D, holds inf, or lies outside [0, 1] where valid.
    """
    checked = check_depth_array(depth, name="depth")
    mask = np.isfinite(checked) if valid is None else np.asarray(valid)
    return Scene(depth=checked, valid=mask, name=name, color=None if color is None else np.asarray(color))
