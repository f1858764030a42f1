"""Writes the bare-metal harness's input: the Art disparity and the host kernel's patterns.

The harness (``native/embedded``) embeds the file this script writes and checks, bit for bit,
that the kernel built for the embedded target gives the patterns of the host kernel
(``sparsescan._native``) on the same frame. Run with the project's Python::

    python native/embedded/frame_blob.py --data "$SPARSESCAN_DATA" --out native/embedded/target/art.blob

``--corrupt`` flips the lowest bit of the last S2 index of the last case: a harness built with
that blob must fail, which is how .ci/embedded.sh shows that its check can.

Layout (little-endian; ``u32`` words, ``f64`` as two words, byte runs padded to 4):
``b"SSEB"``, version, height, width, the frame (height * width bytes, the 8-bit disparity,
0 = unknown), the case count, then per case: kind (0 two-pass ``refine_knn``, 1 streaming),
xi, pilot ratio (f64 each), count K, solver code (two-pass), seed (two words), iterations,
whether tau is given (streaming) and the given tau (f64), the host's tau (f64), nh, nw, the
S_eta bitmap (its byte count, then the bytes, bit j = bit j % 8 of byte j / 8), and S2 (its
length, then the flat indices in emission order).
"""

from __future__ import annotations

import argparse
import math
import struct
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from sparsescan import _native

MAGIC = b"SSEB"
VERSION = 1
SOLVERS = {"exact": 0, "bisection": 1, "fixed": 2}
#: The budgets of the issue (xi), the k-NN sampler's defaults (alpha, square 4-NN, seed).
RATIOS = (0.1, 0.2)
ALPHA = 0.5
K_NEIGHBOURS = 4
SEED = 1
ITERATIONS = 64


def pilot_image(disparity: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """x1 as the harness forms it: value / 255, an unknown pixel (0) read as a no-return (NaN)."""
    values = disparity[np.ix_(rows, cols)].astype(np.float64)
    return np.where(values == 0, np.nan, values / 255.0)


def _words(*values: int) -> bytes:
    return struct.pack(f"<{len(values)}I", *values)


def _f64(value: float) -> bytes:
    return struct.pack("<d", value)


def _padded(data: bytes) -> bytes:
    return data + b"\0" * (-len(data) % 4)


def _case(kind: int, xi: float, pilot_ratio: float, count: int, solver: int, tau_given: float | None,
          tau: float, nh: int, nw: int, selected: np.ndarray, s2: np.ndarray) -> bytes:
    bits = np.packbits(np.asarray(selected, dtype=bool), bitorder="little").tobytes()
    s2_words = np.asarray(s2, dtype="<u4")
    if not np.array_equal(s2_words.astype(np.int64), s2):
        raise ValueError("S2 holds an index outside u32")
    return b"".join([
        _words(kind), _f64(xi), _f64(pilot_ratio), _words(count, solver, SEED & 0xFFFFFFFF, SEED >> 32, ITERATIONS),
        _words(0 if tau_given is None else 1), _f64(0.0 if tau_given is None else tau_given), _f64(tau),
        _words(nh, nw, len(bits)), _padded(bits), _words(len(s2_words)), s2_words.tobytes(),
    ])


def build_blob(disparity: np.ndarray) -> tuple[bytes, list[str]]:
    """The blob for ``disparity`` (H, W) uint8, and one line per case describing it."""
    height, width = disparity.shape
    cases: list[bytes] = []
    lines: list[str] = []
    for xi in RATIOS:
        pilot_ratio = ALPHA * xi
        rows = _native.grid_positions(height, pilot_ratio)
        cols = _native.grid_positions(width, pilot_ratio)
        x1 = pilot_image(disparity, rows, cols)
        m = x1.size
        eta = (1.0 - ALPHA) / (K_NEIGHBOURS * ALPHA)
        count = int(min(max(math.floor(eta * m + 0.5), 0), m))
        taus = {}
        for solver, code in SOLVERS.items():
            selected, s2, tau, _ = _native.refine_knn(x1, rows, cols, height, width, count=count, neighbourhood="square",
                                                      draw="random", seed=SEED, solver=solver, iterations=ITERATIONS)
            taus[solver] = tau
            cases.append(_case(0, xi, pilot_ratio, count, code, None, tau, len(rows), len(cols), selected, s2))
            lines.append(f"two-pass xi={xi} solver={solver} M={m} K={count} |S2|={len(s2)} tau={tau!r}")
        for tau_given in (None, taus["exact"]):
            selected, s2, tau_end = _native.stream_refine(x1, rows, cols, height, width, count=count,
                                                          neighbourhood="square", seed=SEED, tau=tau_given)
            cases.append(_case(1, xi, pilot_ratio, count, 0, tau_given, tau_end, len(rows), len(cols), selected, s2))
            source = "running" if tau_given is None else "given"
            lines.append(f"streaming xi={xi} tau={source} M={m} K={count} |S2|={len(s2)} tau_end={tau_end!r}")
    header = MAGIC + _words(VERSION, height, width) + _padded(disparity.astype(np.uint8).tobytes())
    return header + _words(len(cases)) + b"".join(cases), lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, type=Path, help="the data folder (SPARSESCAN_DATA)")
    parser.add_argument("--out", required=True, type=Path, help="where to write the blob")
    parser.add_argument("--corrupt", action="store_true", help="flip one bit of the last expected S2 index")
    args = parser.parse_args(argv)
    path = args.data / "middlebury" / "2005" / "Art" / "disp1.png"
    if not path.is_file():
        parser.error(f"--data: no Art disparity at {path}")
    disparity = np.asarray(iio.imread(path))
    if disparity.dtype != np.uint8 or disparity.ndim != 2:
        parser.error(f"--data: {path} is not an 8-bit gray image (dtype {disparity.dtype}, shape {disparity.shape})")
    blob, lines = build_blob(disparity)
    if args.corrupt:
        # The blob ends with the last case's S2, so its last word is the last expected index.
        blob = blob[:-4] + bytes([blob[-4] ^ 1]) + blob[-3:]
        lines.append("corrupted: the last S2 index of the last case has its lowest bit flipped")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(blob)
    print(f"{args.out}: {len(blob)} bytes, Art {disparity.shape[0]}x{disparity.shape[1]}, {len(lines)} cases")
    for line in lines:
        print("  " + line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
