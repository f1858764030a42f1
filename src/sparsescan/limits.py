"""The resource limits of sparsescan: the largest input each reader accepts (the documentation's
"Limits" page gives the reason for each).

Every size or count that comes from outside (an image's header, a samples file's arrays, a frame
header, a point cloud's header, a command-line size) is checked against these numbers *before*
any memory is allocated for it, and a refusal is a ``ValueError`` that names the limit. The image
limit sits well below the C ABI's own (``SS_MAX_PIXELS`` = 2^32 - 1 in native/include/sparsescan.h):
it is what a float64 depth map plus a reconstructor's work arrays (a few maps of the same size)
fit in on a machine of a few GB.

This module is a leaf: it imports nothing from sparsescan, so every layer may read it.
"""

from __future__ import annotations

import numbers
import os
import re

#: The most pixels (H x W) of an image any reader, sampler or frame accepts: 8192 x 8192. A
#: float64 map of this size is 512 MiB.
MAX_IMAGE_PIXELS = 1 << 26
#: The longest side (H or W) of an image: a 1 x 2^26 strip is refused, 65536 x 1024 is not.
MAX_IMAGE_SIDE = 1 << 16
#: The most samples of one acquisition (a samples file or a frame): one per pixel at most.
MAX_SAMPLES = MAX_IMAGE_PIXELS
#: The most samples of one ``.ssf`` frame (its header field M): what its decoder regenerates in
#: well under 1 s in the worst case (a step-2 pilot grid whose every representative is selected,
#: benchmarks/bench_container.py --large-only). An 8192 x 8192 frame is accepted up to xi = 6.25 %.
MAX_FRAME_SAMPLES = 1 << 22
#: The most points of a point cloud (about 1 GiB of float32 x, y, z, reflectance; a 128-beam
#: sensor gives a few million per turn).
MAX_POINTS = 1 << 26
#: The largest point-cloud file (KITTI ``.bin``, PLY, PCD) a reader opens: MAX_POINTS points of
#: up to 64 bytes each (an ASCII PLY with a few properties).
MAX_POINT_CLOUD_FILE_BYTES = 64 * MAX_POINTS
#: The largest samples ``.npz`` file (bytes on disk) ``reconstruct`` reads: int64 indices and
#: float64 values for MAX_SAMPLES samples, plus the optional arrays ``unpack -o`` writes
#: (rows, cols, codes) and the zip's own overhead.
MAX_SAMPLES_FILE_BYTES = 40 * MAX_SAMPLES + (1 << 20)
#: The largest depth file (PNG, PFM, NPY) a loader reads: a float64 map of MAX_IMAGE_PIXELS
#: (a colour PFM is 12 bytes a pixel, under this) plus its header.
MAX_DEPTH_FILE_BYTES = 8 * MAX_IMAGE_PIXELS + (1 << 20)

# --- memory (docs/limits.md, "Memory") -------------------------------------------------------------
# A size the readers accept (up to 2^26 pixels) may still need more memory than the machine has;
# each stage below checks its image against the memory budget before it allocates anything.

#: The memory budget by default: 2 GiB for a whole process, its ~100 MiB of Python and libraries
#: included. ``SPARSESCAN_MEMORY_BUDGET`` (bytes, or with KiB, MiB, GiB, TiB) sets another.
DEFAULT_MEMORY_BUDGET_BYTES = 2 << 30
MEMORY_BUDGET_ENV = "SPARSESCAN_MEMORY_BUDGET"
#: What a process holds before any image: the interpreter, numpy, scipy and the kernel (measured
#: 95-100 MiB by benchmarks/bench_memory.py at 256 x 256, rounded up).
PROCESS_BASE_BYTES = 128 << 20
#: Peak resident bytes per pixel of a process through each stage, the scene it works on included
#: (``python benchmarks/bench_memory.py``: the slope of VmHWM between 256 x 256 and 768 x 768,
#: rounded up by a sixth or more). "scene": making a synthetic scene or resizing one (a PNG
#: loads at 37); "sample": any sampler with its scene; each reconstructor with its scene and
#: acquisition.
MEMORY_BYTES_PER_PIXEL = {
    "scene": 104, "sample": 88, "nearest": 88, "linear": 304, "cubic": 304, "biharmonic": 136,
    "l1-tv2": 136, "l1-tv2-diag": 152, "admm-wt": 288, "admm-wtct": 848, "morphological": 88,
}
_UNITS = {"": 1, "b": 1, "k": 1 << 10, "kb": 1 << 10, "kib": 1 << 10, "m": 1 << 20, "mb": 1 << 20, "mib": 1 << 20,
          "g": 1 << 30, "gb": 1 << 30, "gib": 1 << 30, "t": 1 << 40, "tb": 1 << 40, "tib": 1 << 40}


def memory_budget() -> int:
    """The memory budget in bytes: ``$SPARSESCAN_MEMORY_BUDGET`` when set, else 2 GiB.

    Returns
    -------
    int
        The budget.

    Raises
    ------
    ValueError
        The variable is set to anything but a size of at least 256 MiB ("8GiB", "3000MiB", bytes).
    """
    text = os.environ.get(MEMORY_BUDGET_ENV, "").strip()
    if not text:
        return DEFAULT_MEMORY_BUDGET_BYTES
    match = re.fullmatch(r"(\d{1,15}(?:\.\d{1,6})?)\s*([a-zA-Z]{0,3})", text)
    unit = _UNITS.get(match.group(2).lower()) if match else None
    if match is None or unit is None or float(match.group(1)) * unit < 256 << 20:
        raise ValueError(f"{MEMORY_BUDGET_ENV} must be a size of at least 256MiB such as 8GiB or 3000MiB; "
                         f"got {_short(text)}")
    return int(float(match.group(1)) * unit)


def check_memory(height: int, width: int, *, stage: str, what: str) -> None:
    """Refuse, before it allocates, a stage whose image needs more than the memory budget.

    Parameters
    ----------
    height, width
        The image's sides (already checked by :func:`check_image_size`).
    stage
        A key of MEMORY_BYTES_PER_PIXEL ("scene", "sample" or a reconstructor's name); a stage
        not measured yet (a new reconstructor) is given the largest figure of the table.
    what
        What is made, for the message.

    Raises
    ------
    ValueError
        The estimate ``PROCESS_BASE_BYTES + pixels * MEMORY_BYTES_PER_PIXEL[stage]`` is over
        :func:`memory_budget`; the message names both and how to raise the budget.
    """
    pixels = int(height) * int(width)
    per_pixel = MEMORY_BYTES_PER_PIXEL.get(stage, max(MEMORY_BYTES_PER_PIXEL.values()))
    need = PROCESS_BASE_BYTES + pixels * per_pixel
    budget = memory_budget()
    if need > budget:
        most = (budget - PROCESS_BASE_BYTES) // per_pixel
        raise ValueError(f"{what} of {height}x{width} pixels needs about {need / 2**30:.1f} GiB "
                         f"({per_pixel} bytes a pixel), more than the memory budget of "
                         f"{budget / 2**30:.1f} GiB (at most {max(most, 0)} pixels; set {MEMORY_BUDGET_ENV}, "
                         "docs/limits.md)")


# --- counts that set work (docs/limits.md, "Work") ------------------------------------------------
# Each bounds a loop that a number from outside sets; the bound is checked where the library takes
# the number (options records, specs, executors), so the CLI, specs and the API refuse alike.

#: Iterations of an iterative reconstructor (l1-tv2's and ADMM's ``max_iterations``, the
#: biharmonic fill's ``iterations`` per pyramid level). l1-tv2 takes 0.2-1 ms an iteration on a
#: 463 x 370 frame, so the cap is minutes, never days.
MAX_SOLVER_ITERATIONS = 100_000
#: Iterations of the tau solver (the kernel's own bound, ``SS_MAX_BISECTION_ITERATIONS``).
MAX_TAU_ITERATIONS = 4096
#: Wavelet levels: a transform of L levels pads each side to a multiple of 2^L, so L = 12 already
#: pads to 4096 and more levels than that only add padding.
MAX_WAVELET_LEVELS = 12
#: Local worker processes (``--jobs``) and Dask workers (``--dask-workers``); the executors refuse
#: more than 4 per core (at least 8) on the machine at hand, and never more than this.
MAX_WORKERS = 1024
#: Frames of one sequence or stream (a synthetic sequence's ``frames=``, a folder's depth maps, a
#: drive, an odometry sequence, a recording: about 2.8 hours of a 10 Hz sensor). A sequence's
#: listing and its per-frame text files (timestamps, poses) are counted against it before they are
#: read.
MAX_FRAMES = 100_000
#: Scenes of one experiment spec (each is loaded by every trial that names it).
MAX_SPEC_SCENES = 1000
#: Seconds a run waits, without progress, for trials another live run has claimed on a shared
#: store before it stops with an error naming that run (host and pid, from the claims table).
STORE_WAIT_S = 600.0
#: Seconds a write to a results store waits for the lock another process holds (after a warning
#: naming the runs with claims on it) before it stops with an error.
STORE_LOCK_WAIT_S = 30.0


def check_count(value: object, *, name: str, maximum: int, minimum: int = 1) -> int:
    """A count that sets work: an integer in [minimum, maximum].

    Parameters
    ----------
    value
        The count given.
    name
        Its name, for the message.
    maximum
        The bound of :mod:`sparsescan.limits` it must not pass.
    minimum
        The least value allowed.

    Returns
    -------
    int
        ``value``.

    Raises
    ------
    TypeError
        ``value`` is not an integer.
    ValueError
        ``value`` is outside [minimum, maximum]; the message names ``name`` and the limit.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer in [{minimum}, {maximum}]; got {type(value).__name__}")
    if not minimum <= int(value) <= maximum:
        raise ValueError(f"{name} must be an integer in [{minimum}, {maximum}] (sparsescan.limits); "
                         f"got {_short(value)}")
    return int(value)


def check_image_size(height: object, width: object, *, what: str = "image") -> tuple[int, int]:
    """``(height, width)`` as ints when both sides are 1..MAX_IMAGE_SIDE and the image has at
    most MAX_IMAGE_PIXELS pixels.

    Parameters
    ----------
    height, width
        The declared sides, in pixels.
    what
        What the image is, for the message ("image", "samples file x.npz", ...).

    Returns
    -------
    tuple of int
        ``(height, width)``.

    Raises
    ------
    TypeError
        A side that is not an integer.
    ValueError
        A side or the pixel count over its limit; the message names ``what`` and the limit.
    """
    sides = []
    for name, side in (("height", height), ("width", width)):
        if isinstance(side, bool) or not isinstance(side, numbers.Integral):
            raise TypeError(f"{what} {name} must be an integer; got {type(side).__name__}")
        if not 1 <= int(side) <= MAX_IMAGE_SIDE:
            raise ValueError(f"{what} {name} must be 1..{MAX_IMAGE_SIDE} pixels; got {_short(side)}")
        sides.append(int(side))
    rows, cols = sides
    if rows * cols > MAX_IMAGE_PIXELS:
        raise ValueError(f"{what} of {rows}x{cols} = {rows * cols} pixels is larger than the "
                         f"{MAX_IMAGE_PIXELS} pixels (8192x8192) sparsescan accepts (sparsescan.limits)")
    return rows, cols


def check_sample_count(count: object, *, what: str = "samples") -> int:
    """A sample count 0..MAX_SAMPLES.

    Parameters
    ----------
    count
        The declared number of samples.
    what
        What is counted, for the message.

    Returns
    -------
    int
        ``count``.

    Raises
    ------
    TypeError
        ``count`` is not an integer.
    ValueError
        ``count`` is negative or over MAX_SAMPLES.
    """
    if isinstance(count, bool) or not isinstance(count, numbers.Integral):
        raise TypeError(f"the number of {what} must be an integer; got {type(count).__name__}")
    if not 0 <= int(count) <= MAX_SAMPLES:
        raise ValueError(f"{_short(count)} {what} is more than the {MAX_SAMPLES} sparsescan accepts "
                         "(sparsescan.limits)")
    return int(count)


def check_file_bytes(size: int, limit: int, *, what: str) -> None:
    """Refuse a file of ``size`` bytes larger than ``limit`` before reading it.

    Parameters
    ----------
    size
        The file's size in bytes.
    limit
        The most bytes this reader takes.
    what
        The file, for the message.

    Raises
    ------
    ValueError
        ``size`` is over ``limit``.
    """
    if size > limit:
        raise ValueError(f"{what} is {size} bytes, more than the {limit} bytes sparsescan reads for "
                         "it (sparsescan.limits)")


def _short(number) -> str:
    """A number for a message: a 160-digit side is shown by its digit count, not in full."""
    text = str(number)
    return text if len(text) <= 24 else f"a {len(text)}-digit number"


__all__ = ["DEFAULT_MEMORY_BUDGET_BYTES", "MAX_DEPTH_FILE_BYTES", "MAX_FRAMES", "MAX_FRAME_SAMPLES",
           "MAX_IMAGE_PIXELS", "MAX_IMAGE_SIDE", "MAX_POINTS", "MAX_POINT_CLOUD_FILE_BYTES", "MAX_SAMPLES",
           "MAX_SAMPLES_FILE_BYTES", "MAX_SOLVER_ITERATIONS", "MAX_SPEC_SCENES",
           "MAX_TAU_ITERATIONS", "MAX_WAVELET_LEVELS", "MAX_WORKERS", "MEMORY_BUDGET_ENV", "MEMORY_BYTES_PER_PIXEL",
           "PROCESS_BASE_BYTES", "STORE_LOCK_WAIT_S", "STORE_WAIT_S", "check_count", "check_file_bytes",
           "check_image_size", "check_memory", "check_sample_count", "memory_budget"]
