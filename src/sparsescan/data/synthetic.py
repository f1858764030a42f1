"""Synthetic scenes, deterministic by seed: the built-in default when no data is given.

- :func:`ellipse`: the "Ellipse" image of Fig. 2 -- ellipses of different depths on a background.
- :func:`fig6_example`: the 25x25 image of Fig. 6, a smooth raised square that the 8x8 pilot grid
  (step sqrt(10)) sees as a 4x4 raised block.
- :func:`piecewise_planar`: slanted planes with occlusion edges, the default scene.
- :func:`moving_planes`: frame ``frame`` of a sequence of slanted planar polygons that translate
  and rotate in front of a slanted background, occluding each other (``sparsescan stream``).

All values lie in [0, 1] and every pixel is valid; unit ``"normalised"``.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from .._validate import check_positive_int, short_repr
from ..limits import MAX_FRAMES, check_image_size, check_memory
from ..options import OptionsRecord, option
from ..scene import Scene

DEFAULT_SHAPE = (240, 320)

_SEED_HELP = "Seed of the scene's random layout."
_SHAPE_HELP = "Image shape HEIGHTxWIDTH."


@dataclass(frozen=True)
class PlanesOptions(OptionsRecord):
    """The options of :func:`piecewise_planar` (``synthetic/planes?seed=3&n_planes=4&shape=120x160``)."""

    seed: int = option(0, help=_SEED_HELP, check="nonnegative_int")
    n_planes: int = option(6, help="Planes, the background included (1-64).", check="positive_int")
    shape: tuple[int, int] = option(DEFAULT_SHAPE, help=_SHAPE_HELP)


@dataclass(frozen=True)
class EllipseOptions(OptionsRecord):
    """The options of :func:`ellipse` (``synthetic/ellipse?seed=1``)."""

    seed: int = option(0, help=_SEED_HELP, check="nonnegative_int")
    n_ellipses: int = option(5, help="Ellipses on the background (1-64).", check="positive_int")
    shape: tuple[int, int] = option(DEFAULT_SHAPE, help=_SHAPE_HELP)


@dataclass(frozen=True)
class Fig6Options(OptionsRecord):
    """The options of :func:`fig6_example` (``synthetic/fig6?plateau=0.9``)."""

    background: float = option(0.2, help="Depth of the background.", check="nonnegative")
    plateau: float = option(0.8, help="Depth of the raised square.", check="nonnegative")


@dataclass(frozen=True)
class MovingPlanesOptions(OptionsRecord):
    """The options of :func:`moving_planes` (``synthetic/planes-moving?frames=60&seed=0``)."""

    seed: int = option(0, help=_SEED_HELP, check="nonnegative_int")
    frames: int = option(60, help="Frames of the sequence (1-100000).", check="positive_int")
    frame: int = option(0, help="The frame a single load takes, in [0, frames).", check="nonnegative_int")
    n_planes: int = option(5, help="Planes, the background included (1-64).", check="positive_int")
    shape: tuple[int, int] = option(DEFAULT_SHAPE, help=_SHAPE_HELP)


def _check_shape(shape, *, minimum: int = 4) -> tuple[int, int]:
    if isinstance(shape, (str, bytes)) or not hasattr(shape, "__len__") or len(shape) != 2:
        raise ValueError(f"shape must be a pair (height, width); got {shape!r}")
    if not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in shape):
        raise TypeError(f"shape must hold two integers (height, width); got {shape!r}")
    height, width = int(shape[0]), int(shape[1])
    if height < minimum or width < minimum:
        raise ValueError(f"shape must have height, width >= {minimum}; got {short_repr(shape)}")
    height, width = check_image_size(height, width, what="synthetic scene")
    check_memory(height, width, stage="scene", what="a synthetic scene")
    return height, width


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer; got {seed!r}")
    return int(seed)


def _synthetic_scene(depth: np.ndarray, *, name: str, parameters: dict) -> Scene:
    valid = np.ones(depth.shape, dtype=bool)
    valid.setflags(write=False)
    return Scene(depth=depth, valid=valid, name=name, unit="normalised",
                 metadata={"format": "synthetic", "parameters": parameters, "original_valid": valid})


def ellipse(shape=DEFAULT_SHAPE, *, seed: int = 0, n_ellipses: int = 5) -> Scene:
    """The "Ellipse" image of Fig. 2: ``n_ellipses`` rotated ellipses of distinct constant depths
    on a constant background, later ellipses occluding earlier ones."""
    height, width = _check_shape(shape, minimum=8)
    seed = _check_seed(seed)
    n_ellipses = check_positive_int(n_ellipses, name="n_ellipses")
    if n_ellipses > 64:
        raise ValueError(f"n_ellipses must be in [1, 64]; got {n_ellipses}")
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:height, 0:width].astype(np.float64)
    background = 0.15
    depth = np.full((height, width), background)
    # Distinct levels keep every ellipse boundary a real depth edge.
    levels = np.linspace(0.35, 0.95, n_ellipses)[rng.permutation(n_ellipses)]
    for level in levels:
        centre_row = rng.uniform(0.2, 0.8) * height
        centre_col = rng.uniform(0.2, 0.8) * width
        semi_a = rng.uniform(0.08, 0.25) * min(height, width)
        semi_b = rng.uniform(0.4, 1.0) * semi_a
        angle = rng.uniform(0.0, np.pi)
        du, dv = cols - centre_col, rows - centre_row
        along = du * np.cos(angle) + dv * np.sin(angle)
        across = -du * np.sin(angle) + dv * np.cos(angle)
        depth[(along / semi_a) ** 2 + (across / semi_b) ** 2 <= 1.0] = level
    return _synthetic_scene(depth, name=f"synthetic/ellipse?seed={seed}",
                            parameters={"shape": (height, width), "seed": seed, "n_ellipses": n_ellipses})


#: 0-based positions of the 8x8 pilot grid on the 25x25 image of Fig. 6: floor(step/2 + k*step)
#: for k = 0..7 with step = sqrt(10) (docs/kernel.md, Sec. 1; the paper's 1-based start index 2).
FIG6_PILOT_POSITIONS = (1, 4, 7, 11, 14, 17, 20, 23)


def fig6_example(*, background: float = 0.2, plateau: float = 0.8) -> Scene:
    """The 25x25 synthetic image of Fig. 6.

    A raised square whose plateau covers rows and columns 7..17, with a two-pixel smooth rim
    (5, 6 and 18, 19) down to the background, so that the pilot grid at
    :data:`FIG6_PILOT_POSITIONS` sees exactly a 4x4 raised block in the centre of its 8x8 image
    (Fig. 6(b)).
    """
    for label, value in (("background", background), ("plateau", plateau)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= value <= 1.0:
            raise ValueError(f"{label} must be a real number in [0, 1]; got {value!r}")
    if plateau == background:
        raise ValueError(f"plateau must differ from background; both are {plateau!r}")
    profile = np.zeros(25)
    profile[7:18] = 1.0
    profile[[5, 19]] = 1.0 / 3.0
    profile[[6, 18]] = 2.0 / 3.0
    # The product of the two profiles is a square whose rim falls off smoothly in both directions.
    shape = np.outer(profile, profile)
    depth = background + (plateau - background) * shape
    return _synthetic_scene(depth, name="synthetic/fig6",
                            parameters={"background": float(background), "plateau": float(plateau)})


def piecewise_planar(shape=DEFAULT_SHAPE, *, seed: int = 0, n_planes: int = 6) -> Scene:
    """Slanted planes with occlusion edges: a slanted background plane and ``n_planes - 1``
    random convex polygons, each carrying its own slanted plane, painted far to near so that
    nearer polygons occlude farther ones (larger value = nearer, as for disparity)."""
    height, width = _check_shape(shape, minimum=8)
    seed = _check_seed(seed)
    n_planes = check_positive_int(n_planes, name="n_planes")
    if n_planes > 64:
        raise ValueError(f"n_planes must be in [1, 64]; got {n_planes}")
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:height, 0:width].astype(np.float64)
    u, v = cols / max(width - 1, 1), rows / max(height - 1, 1)  # in [0, 1]

    # Each layer gets its own depth band, far to near, so that layer boundaries are depth edges.
    edges = np.linspace(0.05, 0.95, n_planes + 1)
    depth = _slanted_plane(u, v, rng, low=edges[0], high=edges[1])
    for layer in range(1, n_planes):
        region = _convex_polygon(u, v, rng, aspect=width / height)
        plane = _slanted_plane(u, v, rng, low=edges[layer], high=edges[layer + 1])
        depth = np.where(region, plane, depth)
    return _synthetic_scene(
        depth, name=f"synthetic/planes?seed={seed}&n_planes={n_planes}",
        parameters={"shape": (height, width), "seed": seed, "n_planes": n_planes},
    )


def _slanted_plane(u, v, rng, *, low: float, high: float) -> np.ndarray:
    """A plane a + b u + c v over the unit square whose values span a random part of [low, high]."""
    direction = rng.uniform(0.0, 2.0 * np.pi)
    ramp = np.cos(direction) * u + np.sin(direction) * v
    ramp = (ramp - ramp.min()) / max(ramp.max() - ramp.min(), 1e-12)
    span = (high - low) * rng.uniform(0.3, 0.9)
    start = low + rng.uniform(0.0, (high - low) - span)
    return start + span * ramp


def _convex_polygon(u, v, rng, *, aspect: float) -> np.ndarray:
    """The inside of a random convex polygon (3..7 vertices on a jittered ellipse)."""
    n_vertices = int(rng.integers(3, 8))
    centre = rng.uniform(0.2, 0.8, size=2)
    radius = rng.uniform(0.12, 0.3)
    # Jittered even spacing keeps every gap below pi, so the centre stays inside the polygon.
    angles = (np.arange(n_vertices) + rng.uniform(-0.3, 0.3, size=n_vertices)) * (2.0 * np.pi / n_vertices)
    angles = angles + rng.uniform(0.0, 2.0 * np.pi)
    xs = centre[0] + radius * np.cos(angles) / aspect
    ys = centre[1] + radius * np.sin(angles)
    inside = np.ones(u.shape, dtype=bool)
    # Points on a circle taken in angular order form a convex polygon: its inside is the set of
    # points on the centre's side of every edge.
    for k in range(n_vertices):
        x0, y0 = xs[k] * aspect, ys[k]
        x1, y1 = xs[(k + 1) % n_vertices] * aspect, ys[(k + 1) % n_vertices]
        side = (x1 - x0) * (v - y0) - (y1 - y0) * (u * aspect - x0)
        centre_side = (x1 - x0) * (centre[1] - y0) - (y1 - y0) * (centre[0] * aspect - x0)
        inside &= side * centre_side >= 0
    return inside


def moving_planes(shape=DEFAULT_SHAPE, *, seed: int = 0, frames: int = 60, frame: int = 0,
                  n_planes: int = 5) -> Scene:
    """Frame ``frame`` (0 <= frame < frames) of a moving piecewise-planar scene.

    A slanted background plane and ``n_planes - 1`` convex polygons, each carrying a slanted plane
    fixed to it; over the ``frames`` frames every polygon's centre moves along a straight line
    (bouncing off the borders of [0.1, 0.9]^2) and the polygon and its plane turn by up to half a
    turn. Each layer keeps its own depth band, nearer layers painted last, so polygons occlude
    each other with depth edges wherever they overlap. The motion depends on ``seed`` only, the
    frame is its position in time: frame k of any two sequences with the same seed and length is
    the same map.
    """
    height, width = _check_shape(shape, minimum=8)
    seed = _check_seed(seed)
    frames = check_positive_int(frames, name="frames", maximum=MAX_FRAMES)
    if frames > 100_000:
        raise ValueError(f"frames must be in [1, 100000]; got {frames}")
    if isinstance(frame, bool) or not isinstance(frame, numbers.Integral) or not 0 <= frame < frames:
        raise ValueError(f"frame must be an integer in [0, frames) = [0, {frames}); got {frame!r}")
    n_planes = check_positive_int(n_planes, name="n_planes")
    if n_planes > 64:
        raise ValueError(f"n_planes must be in [1, 64]; got {n_planes}")
    rng = np.random.default_rng(seed)
    time = frame / frames
    rows, cols = np.mgrid[0:height, 0:width].astype(np.float64)
    u, v = cols / max(width - 1, 1), rows / max(height - 1, 1)
    aspect = width / height
    edges = np.linspace(0.05, 0.95, n_planes + 1)
    depth = _slanted_plane(u, v, rng, low=edges[0], high=edges[1])
    for layer in range(1, n_planes):
        start = rng.uniform(0.2, 0.8, size=2)
        velocity = rng.uniform(-0.6, 0.6, size=2)  # field widths per sequence
        turn = rng.uniform(-np.pi, np.pi) / 2
        radius = rng.uniform(0.12, 0.25)
        n_vertices = int(rng.integers(3, 8))
        angles = (np.arange(n_vertices) + rng.uniform(-0.3, 0.3, size=n_vertices)) * (2.0 * np.pi / n_vertices)
        slope_direction = rng.uniform(0.0, 2.0 * np.pi)
        low, high = edges[layer], edges[layer + 1]
        span = (high - low) * rng.uniform(0.3, 0.9)
        base = low + rng.uniform(0.0, (high - low) - span)
        # Straight-line motion folded into [0.1, 0.9] (a bounce off each border).
        centre = 0.1 + 0.8 * (1 - np.abs(1 - np.mod((start - 0.1) / 0.8 + velocity * time, 2.0)))
        rotation = turn * time
        du, dv = (u - centre[0]) * aspect, v - centre[1]
        xs = radius * np.cos(angles + rotation)
        ys = radius * np.sin(angles + rotation)
        inside = np.ones(u.shape, dtype=bool)
        for k in range(n_vertices):
            x0, y0, x1, y1 = xs[k], ys[k], xs[(k + 1) % n_vertices], ys[(k + 1) % n_vertices]
            # The centre (du, dv) = (0, 0) is inside (vertices in angular order, gaps below pi):
            # keep the points on its side of every edge.
            centre_side = (x1 - x0) * (-y0) - (y1 - y0) * (-x0)
            inside &= ((x1 - x0) * (dv - y0) - (y1 - y0) * (du - x0)) * centre_side >= 0
        ramp = (np.cos(slope_direction + rotation) * du + np.sin(slope_direction + rotation) * dv) / (2 * radius) + 0.5
        plane = base + span * np.clip(ramp, 0.0, 1.0)
        depth = np.where(inside, plane, depth)
    return _synthetic_scene(
        depth, name=f"synthetic/planes-moving?seed={seed}&frames={frames}&frame={frame}&n_planes={n_planes}",
        parameters={"shape": (height, width), "seed": seed, "frames": frames, "frame": int(frame),
                    "n_planes": n_planes},
    )


def default_scene() -> Scene:
    """The built-in default: a piecewise-planar scene, seed 0, 240x320."""
    return piecewise_planar(DEFAULT_SHAPE, seed=0)
