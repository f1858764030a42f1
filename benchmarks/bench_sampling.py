"""Sampling at kernel speed (issue 9 item 1): the whole `sparsescan.sample` call against the kernel.

    .venv/bin/python benchmarks/bench_sampling.py [--repeats N] [--ratio XI] [--before LIB]

On the 463x370 Middlebury Art map (from $SPARSESCAN_DATA; a synthetic map of the same size when
it is missing, said so in the output) at xi = 0.2, for each engine (native Rust kernel, numpy
reference):

- knn: the median whole `sparsescan.sample(scene, "knn", ratio=xi, rng=seed,
  engine=...)` call, the kernel's `refine_knn` alone on the same pilot image, and their ratio
  (target <= 1.5x: sample() and the simulated sensor add at most half the kernel's own time);
- the native engine under each instruction set the processor runs (``_native.instruction_sets()``,
  native/python/src/isa.rs): ``refine_knn`` and the whole call, their ratio, and each set's
  ``refine_knn`` against the baseline's (the unlabelled native lines run the widest);
- ``--before LIB``: another build of the module (a worktree's ``native/target/release/lib_native.so``,
  e.g. of 71f03fa, the kernel when issue 22 was filed), its ``refine_knn`` timed in the same rounds;
- grid: the median whole `sparsescan.sample(scene, "grid", ratio=xi)` call (target
  <= 100 us; the grid has no kernel stage, so it is the same for both engines);
- where the rest goes (the native engine's k-NN run measures S2 inside the kernel's call,
  ``refine_knn(..., into=...)``, so its "sensor" share is the pilot stage's and that pass; the figures
  below time the two stages as the numpy engine measures them): the sampler's entry run on a
  record checked once beforehand
  (``SAMPLERS["knn"].run(SimulatedLidar(scene), record, seed)``, what a frame loop calls; the
  whole call less this is the options record and the dispatch, paid per ``sample()`` call), the
  sensor alone (a fresh SimulatedLidar measuring the same stages: the
  grid's one, the k-NN sampler's pilot and refinement) and the remainder of the call (sample()'s
  dispatch and option checks, the pilot grid, concatenating the stages, the Acquisition).

The variants are timed interleaved, round after round in a shuffled order, so that the load of
this shared machine falls on all of them alike; medians and p10 over every call.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

import sparsescan
from sparsescan.engine import native_available
from sparsescan.sampling.kernel.grid import grid_axes, grid_indices
from sparsescan.sampling.kernel.pipeline import refine_knn
from sparsescan.sampling.registry import SAMPLERS
from sparsescan.scene import Scene
from sparsescan.sensor import SimulatedLidar

ART = Path("middlebury") / "2005" / "Art" / "disp1.png"
ALPHA = 0.5  # the k-NN sampler's default pilot share
SEED = 7


def art_scene() -> tuple[Scene, str]:
    root = os.environ.get("SPARSESCAN_DATA")
    if root and (Path(root) / ART).is_file():
        from sparsescan.data.png_depth import load_middlebury

        return load_middlebury(Path(root) / ART, color_path=None), "Middlebury 2005 Art"
    yy, xx = np.mgrid[0:370, 0:463] / np.array([370, 463])[:, None, None]
    depth = np.where((yy - 0.5) ** 2 + (xx - 0.4) ** 2 < 0.04, 0.8, 0.2 + 0.3 * xx)
    return sparsescan.scene_from_array(np.floor(depth * 255) / 255), "synthetic 463x370 (SPARSESCAN_DATA has no Art)"


class KnnPilot(NamedTuple):
    """The k-NN sampler's frame as the kernel takes it: the pilot grid's ``rows`` and ``cols``,
    its flat ``indices``, the values ``x1`` there (nh, nw), K = ``count`` and the refinement
    S2 the sampler measured (the numpy engine's, seed SEED)."""

    rows: np.ndarray
    cols: np.ndarray
    indices: np.ndarray
    x1: np.ndarray
    count: int
    refinement: np.ndarray


def knn_pilot(scene: Scene, ratio: float) -> KnnPilot:
    """The k-NN sampler's pilot of ``scene`` at the budget ``ratio`` (alpha 0.5), for the
    benchmarks that time the kernel alone on what the sampler would hand it."""
    rows, cols = grid_axes(scene.shape, ALPHA * ratio, minimum=2)
    indices = grid_indices(rows, cols, scene.shape[1])
    x1 = np.ascontiguousarray(scene.depth.ravel()[indices].reshape(rows.size, cols.size))
    probe = sparsescan.sample(scene, "knn", ratio=ratio, rng=SEED, engine="numpy")
    return KnnPilot(rows, cols, indices, x1, probe.info["representatives_target"], probe.indices[indices.size:])


def load_build(path: Path):
    """The compiled module at ``path`` (another tree's ``native/target/release/lib_native.so``),
    loaded beside this tree's ``sparsescan._native`` (each build keeps its own statics)."""
    import importlib.machinery
    import importlib.util

    if not path.is_file():
        raise SystemExit(f"--before must name a built lib_native.so; {path} is no file")
    loader = importlib.machinery.ExtensionFileLoader("_native", str(path))
    spec = importlib.util.spec_from_file_location("_native", str(path), loader=loader)
    if spec is None:
        raise SystemExit(f"--before: {path} is not an extension module")
    try:  # the shared object is loaded by module_from_spec, initialised by exec_module
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except ImportError as error:
        raise SystemExit(f"--before: {path} does not load as sparsescan._native: {error}") from None
    return module


def interleaved(variants: dict, rounds: int, inner: int, seed: int = 0) -> dict[str, tuple[float, float]]:
    """(median, p10) seconds per call of each variant: ``rounds`` rounds, each running every
    variant ``inner`` times in a row, in an order shuffled anew each round, each call timed on its
    own (the first call after a switch pays for the other variants' use of the caches and the
    allocator; the median sees the steady state of a loop of frames). The shuffle keeps any
    variant from always following the same one: in a fixed order, the call after the kernel alone
    measured about 10 us slower than the same call placed elsewhere."""
    times: dict[str, list[float]] = {name: [] for name in variants}
    for function in variants.values():  # warm caches and allocator
        for _ in range(3):
            function()
    order = list(variants.items())
    shuffle = random.Random(seed).shuffle
    for _ in range(rounds):
        shuffle(order)
        for name, function in order:
            for _ in range(inner):
                start = time.perf_counter()
                function()
                times[name].append(time.perf_counter() - start)
    return {name: (statistics.median(t), float(np.percentile(t, 10))) for name, t in times.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=100, help="rounds of 10 calls per variant (default 100)")
    parser.add_argument("--ratio", type=float, default=0.2, help="the budget xi (default 0.2)")
    parser.add_argument("--quick", action="store_true", help="20 rounds")
    parser.add_argument("--before", type=Path, default=None,
                        help="another build of sparsescan._native (its lib_native.so) whose refine_knn is timed beside "
                             "this one's, e.g. the kernel when issue 22 was filed (docs/kernel.md, 'Host speed')")
    args = parser.parse_args(argv)
    rounds = 20 if args.quick else args.repeats
    if rounds < 1:
        parser.error("--repeats must be at least 1")
    before = None if args.before is None else load_build(args.before)  # refused before any timing
    scene, label = art_scene()
    xi = args.ratio
    height, width = scene.shape
    print(f"scene: {label}, {width}x{height}; xi = {xi}; {rounds} rounds, interleaved; median (p10)")

    # The pilot stage as the k-NN sampler takes it, to time the kernel alone on the same input.
    rows, cols, pilot, x1, count, s2 = knn_pilot(scene, xi)

    def sensor_alone():
        lidar = SimulatedLidar(scene)
        lidar.reserve(pilot.size + s2.size)  # the sampler reserves its frame's samples too
        lidar.measure(pilot, stage="pilot")
        lidar.measure(s2, stage="refinement")

    grid_rows, grid_cols = grid_axes(scene.shape, xi)
    grid = grid_indices(grid_rows, grid_cols, width)

    def grid_sensor_alone():
        SimulatedLidar(scene).measure(grid, stage="pilot")

    engines = ["native", "numpy"] if native_available() else ["numpy"]
    if "native" not in engines:
        print("sparsescan._native is not built: numpy engine only")
    variants = {"grid: whole sample()": lambda: sparsescan.sample(scene, "grid", ratio=xi),
                "grid: sensor alone": grid_sensor_alone,
                "knn: sensor alone (2 stages)": sensor_alone}
    if "native" in engines:
        from sparsescan import _native

        flat = scene.depth.ravel()
        both = np.concatenate([pilot, s2])
        record_indices, record_values = np.empty(both.size, np.int64), np.empty(both.size)

        def kernel_pass():
            # The sensor's own kernel pass over both stages, on a fresh mask: no Python around it.
            measured = np.zeros(flat.size, dtype=bool)
            _native.sensor_measure(pilot, flat, measured, record_indices, record_values, 0)
            _native.sensor_measure(s2, flat, measured, record_indices, record_values, pilot.size)

        variants["knn: the sensor's kernel pass"] = kernel_pass
    sets: list[str] = []
    labels: dict[str, tuple[str, str]] = {}  # instruction set -> its refine_knn and whole-call variants
    for engine in engines:
        under = lambda name, function: function  # noqa: E731
        if engine == "native":
            from sparsescan import _native

            sets = _native.instruction_sets()

            def under(name, function):
                # Every native variant says which instruction set it runs (one call, a fraction
                # of a microsecond), so that those timed after another set run their own.
                def call():
                    _native.use_instruction_set(name)
                    return function()
                return call

            kernel = lambda: _native.refine_knn(x1, rows, cols, height, width, count=count,  # noqa: E731
                                                neighbourhood="square", seed=SEED)
        else:
            kernel = lambda: refine_knn(x1, rows, cols, height, width, count=count,  # noqa: E731
                                        neighbourhood="square", seed=SEED)
        widest = sets[0] if engine == "native" else None
        whole_call = lambda engine=engine: sparsescan.sample(scene, "knn", ratio=xi, rng=SEED, engine=engine)  # noqa: E731
        variants[f"{engine}: refine_knn alone"] = under(widest, kernel)
        variants[f"{engine}: whole sample(knn)"] = under(widest, whole_call)
        record = SAMPLERS["knn"].options_from({"ratio": xi, "engine": engine})
        variants[f"{engine}: run(record)"] = under(
            widest, lambda record=record: SAMPLERS["knn"].run(SimulatedLidar(scene), record, SEED))
        if engine == "native":
            labels[sets[0]] = ("native: refine_knn alone", "native: whole sample(knn)")
            for name in sets[1:]:
                labels[name] = (f"native [{name}]: refine_knn", f"native [{name}]: whole sample")
                variants[labels[name][0]] = under(name, kernel)
                variants[labels[name][1]] = under(name, whole_call)
    if before is not None:
        variants["before: refine_knn alone"] = lambda: before.refine_knn(x1, rows, cols, height, width, count=count,
                                                                          neighbourhood="square", seed=SEED)
    results = interleaved(variants, rounds, inner=10)

    print(f"pilot {rows.size}x{cols.size} = {pilot.size} samples, refinement {s2.size} samples")
    print(f"{'variant':34s} {'median':>10s} {'p10':>10s}")
    for name, (median, p10) in results.items():
        print(f"{name:34s} {median * 1e6:8.1f} us {p10 * 1e6:8.1f} us")
    whole_grid = results["grid: whole sample()"][0]
    grid_sensor = results["grid: sensor alone"][0]
    print(f"grid whole call: {whole_grid * 1e6:.1f} us (target <= 100 us: {'met' if whole_grid <= 100e-6 else 'NOT met'}); "
          f"the sensor's one stage of {grid.size} samples takes {grid_sensor * 1e6:.0f} us, the rest of sample() "
          f"{(whole_grid - grid_sensor) * 1e6:.0f} us")
    sensor = results["knn: sensor alone (2 stages)"][0]
    if "knn: the sensor's kernel pass" in results:
        kernel_pass_s = results["knn: the sensor's kernel pass"][0]
        print(f"knn sensor: {sensor * 1e6:.0f} us, of which the kernel's pass over both stages (mask included) "
              f"{kernel_pass_s * 1e6:.0f} us and Python {(sensor - kernel_pass_s) * 1e6:.0f} us")
    if sets:
        kernel_of = {name: results[kernel_label][0] for name, (kernel_label, _) in labels.items()}
        whole_of = {name: results[whole_label][0] for name, (_, whole_label) in labels.items()}
        print("native refine_knn by instruction set (native/python/src/isa.rs; the native lines above run "
              f"{sets[0]}): " + "; ".join(
                  f"{name} {kernel_of[name] * 1e6:.1f} us ({kernel_of[name] / kernel_of['baseline']:.2f}x of baseline), "
                  f"whole / refine_knn {whole_of[name] / kernel_of[name]:.2f}x" for name in sets))
    if "before: refine_knn alone" in results and "native: refine_knn alone" in results:
        earlier, now = results["before: refine_knn alone"][0], results["native: refine_knn alone"][0]
        print(f"refine_knn of {args.before}: {earlier * 1e6:.1f} us, this build's {now * 1e6:.1f} us: "
              f"{earlier / now:.2f}x faster (target of issue 22: 4x)")
    for engine in engines:
        whole, whole_p10 = results[f"{engine}: whole sample(knn)"]
        kernel, kernel_p10 = results[f"{engine}: refine_knn alone"]
        ratio = whole / kernel
        run = results[f"{engine}: run(record)"][0]
        print(f"{engine}: whole / refine_knn = {ratio:.2f}x, of the p10s {whole_p10 / kernel_p10:.2f}x "
              f"(target <= 1.5x: {'met' if ratio <= 1.5 else 'NOT met'}); "
              f"of the {(whole - kernel) * 1e6:.0f} us beyond the kernel, the sensor's two stages take "
              f"{sensor * 1e6:.0f} us, the options record and dispatch {(whole - run) * 1e6:.0f} us, the rest of the "
              f"sampler's run {(run - kernel - sensor) * 1e6:.0f} us; run(record) / refine_knn = {run / kernel:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
