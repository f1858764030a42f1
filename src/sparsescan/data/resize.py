"""Resizing a scene's ground truth before it is sampled (issue 13: the paper's image set).

The paper's tables may have been computed on the Middlebury maps resized to 512 pixels (the
toolbox of [13] ships its demo data as ``<Scene>_disp1_512.png``), so the image size is an option
of every scene source, given as a query: ``middlebury/2005/Art?size=512x512&resample=bicubic``.

- ``size``: ``HxW`` (an exact shape) or ``N`` (the longer side becomes N pixels, the other
  ``ceil(N * shorter / longer)``, as MATLAB's ``imresize(A, [NaN N])`` computes it).
- ``resample``: ``bicubic`` (the default, MATLAB ``imresize``'s), ``bilinear`` or ``nearest``.

The kernels are Pillow's (``Image.resize`` on 32-bit float images): its bicubic is Keys' cubic
with a = -0.5 and its bilinear the triangle filter, both widened by the scale factor when
shrinking, which is the antialiasing MATLAB's ``imresize`` applies by default; sample positions are
pixel centres as in MATLAB. scipy.ndimage.zoom was not used: it interpolates with B-splines
(another kernel) and never antialiases; scikit-image antialiases with a Gaussian prefilter, not by
widening the kernel. Pillow pads at the borders by renormalising the kernel where MATLAB mirrors,
so the outermost one or two pixels can differ from MATLAB's.

Unknown pixels do not bleed into known ones: the validity mask is resized by nearest neighbour,
and before the depth is interpolated every unknown pixel is filled with the depth of its nearest
known pixel (scipy.ndimage.distance_transform_edt), so no 0 or NaN enters an interpolated value.
Under ``unknown="zero"`` the resized unknown pixels then become 0 again (the policy is applied
after the resize). Colour, if any, is resized with the same kernel. Scenes with a sensor geometry
(range images, camera projections) are refused: their pixels are rays, not an image to rescale.
The size, the kernel and the library are recorded in ``scene.metadata["resize"]``, and the
scene's name carries the query (``middlebury/2005/Art?size=512x512&resample=bicubic``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..limits import check_image_size, check_memory
from ..scene import Scene

#: The resampling kernels a resize takes, the first the default.
RESAMPLE_KERNELS = ("bicubic", "bilinear", "nearest")
#: Neither side of a resized scene may exceed this (checked before anything is allocated).
MAX_SIDE = 16384


@dataclass(frozen=True)
class ResizeRequest:
    """A resize: an exact ``shape`` (H, W) or a ``longer`` side, and the ``resample`` kernel."""

    shape: tuple[int, int] | None = None
    longer: int | None = None
    resample: str = "bicubic"

    def __post_init__(self) -> None:
        if (self.shape is None) == (self.longer is None):
            raise ValueError("size must be either an exact HxW shape or a longer side N, not both or neither")
        for side in (self.shape or ()) + ((self.longer,) if self.longer is not None else ()):
            if isinstance(side, bool) or not isinstance(side, (int, np.integer)) or not 1 <= side <= MAX_SIDE:
                raise ValueError(f"size sides must be integers in [1, {MAX_SIDE}]; got {side!r}")
        if self.resample not in RESAMPLE_KERNELS:
            raise ValueError(f"resample must be one of {', '.join(RESAMPLE_KERNELS)}; got {self.resample!r}")

    @property
    def size_text(self) -> str:
        return f"{self.shape[0]}x{self.shape[1]}" if self.shape is not None else str(self.longer)

    def target_shape(self, shape: tuple[int, int]) -> tuple[int, int]:
        """The (H, W) this request gives an image of ``shape``."""
        if self.shape is not None:
            return self.shape
        height, width = shape
        assert self.longer is not None  # __post_init__: exactly one of shape and longer is set
        if height >= width:
            return self.longer, max(1, math.ceil(self.longer * width / height))
        return max(1, math.ceil(self.longer * height / width)), self.longer


def parse_size(text: str, *, resample: str = "bicubic") -> ResizeRequest:
    """``"512x512"`` -> an exact shape; ``"512"`` -> the longer side (ValueError otherwise)."""
    if not isinstance(text, str):
        raise TypeError(f"size must be a str such as '512x512' or '512'; got {type(text).__name__}")
    exact = re.fullmatch(r"\s*(\d+)\s*x\s*(\d+)\s*", text)
    if exact:
        return ResizeRequest(shape=(int(exact.group(1)), int(exact.group(2))), resample=resample)
    longer = re.fullmatch(r"\s*(\d+)\s*", text)
    if longer:
        return ResizeRequest(longer=int(longer.group(1)), resample=resample)
    raise ValueError(f"size must be HxW (e.g. 512x512) or the longer side N (e.g. 512); got {text!r}")


def resize_request(size: str | None, resample: str | None) -> ResizeRequest | None:
    """The resize ``size`` and ``resample`` ask for (None for none); checked."""
    if size is None:
        if resample is not None:
            raise ValueError("resample needs a size: give size too (e.g. size=512x512)")
        return None
    return parse_size(size, resample=resample or RESAMPLE_KERNELS[0])


def resize_query(size: str | None, resample: str | None) -> str:
    """The query suffix (``?size=...&resample=...``) naming a resize, or "" for none; checked."""
    request = resize_request(size, resample)
    return "" if request is None else f"?size={request.size_text}&resample={request.resample}"


def _pillow_filter(resample: str):
    from PIL import Image

    return {"bicubic": Image.Resampling.BICUBIC, "bilinear": Image.Resampling.BILINEAR,
            "nearest": Image.Resampling.NEAREST}[resample]


def _resize_plane(plane: np.ndarray, shape: tuple[int, int], resample: str) -> np.ndarray:
    from PIL import Image

    image = Image.fromarray(np.ascontiguousarray(plane, dtype=np.float32), mode="F")
    return np.asarray(image.resize((shape[1], shape[0]), resample=_pillow_filter(resample)), dtype=np.float64)


def _fill_unknown_with_nearest_known(depth: np.ndarray, valid: np.ndarray) -> np.ndarray:
    from scipy.ndimage import distance_transform_edt

    if valid.all():
        return depth
    nearest = distance_transform_edt(~valid, return_distances=False, return_indices=True)
    return depth[tuple(nearest)]


def resize_scene(scene: Scene, request: ResizeRequest) -> Scene:
    """``scene`` resized by ``request`` (see the module docstring); the unknown policy is kept."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sparsescan.Scene; got {type(scene).__name__}")
    if not isinstance(request, ResizeRequest):
        raise TypeError(f"request must be a ResizeRequest; got {type(request).__name__}")
    if scene.geometry is not None:
        raise ValueError(f"scene {scene.name!r} carries a sensor geometry ({scene.geometry.kind}); "
                         "its pixels are rays and cannot be resized")
    if scene.metadata.get("crop") is not None:
        raise ValueError(f"scene {scene.name!r} is already cropped; resize first, then crop")
    shape = check_image_size(*request.target_shape(scene.shape), what="resized scene")
    check_memory(*shape, stage="scene", what="a resized scene")
    original_valid = np.asarray(scene.metadata.get("original_valid", scene.valid), dtype=bool)
    known = np.where(original_valid, np.nan_to_num(scene.depth, nan=0.0), 0.0)
    filled = _fill_unknown_with_nearest_known(known, original_valid)
    depth = np.clip(_resize_plane(filled, shape, request.resample), 0.0, 1.0)  # bicubic overshoots edges
    valid = _resize_plane(original_valid.astype(np.float32), shape, "nearest") > 0.5
    if not valid.any():
        raise ValueError(f"scene {scene.name!r} resized to {shape[0]}x{shape[1]} keeps no known pixel")
    valid.setflags(write=False)
    color = None
    if scene.color is not None:
        planes = [_resize_plane(scene.color[..., c], shape, request.resample) for c in range(scene.color.shape[2])]
        color = np.clip(np.rint(np.stack(planes, axis=-1)), 0, 255).astype(np.uint8)
    record = {"size": request.size_text, "shape": list(shape), "from_shape": list(scene.shape),
              "resample": request.resample, "library": "Pillow Image.resize (mode F)",
              "unknown": "mask resized by nearest; depth filled from the nearest known pixel first"}
    resized = Scene(
        depth=np.where(valid, depth, np.nan), valid=valid, unit=scene.unit,
        name=f"{scene.name}?size={request.size_text}&resample={request.resample}",
        unit_scale=scene.unit_scale, unit_offset=scene.unit_offset, color=color, unknown_policy="mask",
        metadata=dict(scene.metadata, resize=record, original_valid=valid), pose=scene.pose,
        timestamp=scene.timestamp,
    )
    return resized.with_unknown_policy(scene.unknown_policy)


__all__ = ["RESAMPLE_KERNELS", "ResizeRequest", "parse_size", "resize_query", "resize_request", "resize_scene"]
