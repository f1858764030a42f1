"""Native kernel vs numpy reference: pattern generation time, instruction counts, streaming PSNR.

    .venv/bin/python benchmarks/bench_native.py [--quick] [--only patterns|rust|callgrind|streaming]

- patterns: the refinement stage (gradient, tau, draw, k-NN expansion: what t_pos pays for,
  Sec. IV-E) on 463x370 (Middlebury Art, when SPARSESCAN_DATA has it) and 1024x2048 (a synthetic
  depth map), xi = 0.05..0.25, the three shapes; sparsescan._native.refine_knn against the numpy
  reference in the same run: medians, their ratio, ns per pilot pixel.
- rust: the same stage timed inside Rust (cargo example bench_kernel), without Python.
- callgrind: instructions executed by one refinement (valgrind --tool=callgrind, counting only
  inside refine_knn) — a machine-independent figure, and what 100 MHz would make of it at one
  instruction per cycle.
- streaming: PSNR of the single-pass streaming sampler (running tau; tau carried from the previous
  frame, here the same scene panned by 8 pixels) against the two-pass sampler, linear
  interpolation, the paper's six scenes.

The machine is shared: medians over many runs, and p10 beside them; ratios from one run hold.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from sparsescan import _native
from sparsescan.metrics import psnr
from sparsescan.reconstruct import reconstruct
from sparsescan.sampling import sample
from sparsescan.sampling.kernel.grid import grid_positions
from sparsescan.sampling.kernel.pipeline import refine_knn
from sparsescan.scene import Scene

ROOT = Path(__file__).resolve().parent.parent
NATIVE = ROOT / "native"
CARGO = shutil.which("cargo") or str(Path.home() / ".cargo/bin/cargo")
ALPHA = 0.5
SHAPES = {"square": 4, "diamond": 4, "8nn": 8}
PAPER_SCENES = ["2006/Aloe", "2005/Art", "2006/Baby2", "2005/Dolls", "2005/Moebius", "2006/Rocks1"]


def data_dir() -> Path | None:
    path = os.environ.get("SPARSESCAN_DATA")
    return Path(path) if path and Path(path, "middlebury").is_dir() else None


def load_scene(name: str, crop=None) -> Scene | None:
    root = data_dir()
    if root is None:
        return None
    from sparsescan.data.png_depth import load_middlebury

    return load_middlebury(root / "middlebury" / name / "disp1.png", color_path=None, crop=crop)


def synthetic_depth(height: int, width: int) -> np.ndarray:
    """Planes, a disc and a step, quantised to 8 bits like a disparity PNG."""
    yy, xx = np.mgrid[0:height, 0:width] / np.array([height, width])[:, None, None]
    depth = np.where(xx > 0.7, 0.3 + 0.2 * yy, 0.2 + 0.3 * xx)
    depth = np.where((yy - 0.5) ** 2 + (xx - 0.4) ** 2 < 0.04, 0.8 - 0.1 * yy, depth)
    return np.floor(depth * 255) / 255


def pilot(depth: np.ndarray, xi: float):
    rows = grid_positions(depth.shape[0], ALPHA * xi)
    cols = grid_positions(depth.shape[1], ALPHA * xi)
    return depth[np.ix_(rows, cols)], rows, cols


def timed(function, repeats: int) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        function()
        times.append(time.perf_counter_ns() - start)
    times.sort()
    return statistics.median(times), times[len(times) // 10]


def bench_patterns(quick: bool) -> list[dict]:
    art = load_scene("2005/Art")
    small = art.depth if art is not None else synthetic_depth(370, 463)
    sizes = [("463x370" + (" (Art)" if art is not None else " (synthetic)"), small),
             ("1024x2048 (synthetic)", synthetic_depth(1024, 2048))]
    xis = [0.10, 0.20] if quick else [0.05, 0.10, 0.15, 0.20, 0.25]
    rows_out = []
    print("\n## patterns: refine_knn through Python (median of runs; ratio = numpy / native)")
    print(f"{'image':24} {'xi':>5} {'shape':>7} {'pilot px':>9} {'native exact':>13} {'native fixed':>13} "
          f"{'numpy exact':>12} {'ratio':>7} {'ns/px':>7}")
    for label, depth in sizes:
        height, width = depth.shape
        large = height > 1000
        native_runs = (21 if large else 201) // (3 if quick else 1)
        numpy_runs = (3 if large else 15) if not quick else (2 if large else 5)
        for xi in xis:
            x1, rows, cols = pilot(np.nan_to_num(depth, nan=0.0), xi)
            x1 = np.ascontiguousarray(x1)
            for shape, k in SHAPES.items():
                count = int(min(max(np.floor((1 - ALPHA) / (k * ALPHA) * x1.size + 0.5), 0), x1.size))
                options = dict(count=count, draw="random", seed=1, iterations=64)
                native_exact, native_exact_p10 = timed(
                    lambda: _native.refine_knn(x1, rows, cols, height, width, solver="exact", neighbourhood=shape, **options),
                    native_runs)
                native_fixed, native_fixed_p10 = timed(
                    lambda: _native.refine_knn(x1, rows, cols, height, width, solver="fixed", neighbourhood=shape, **options),
                    native_runs)
                numpy_exact, _ = timed(
                    lambda: refine_knn(x1, rows, cols, height, width, solver="exact", neighbourhood=shape, **options),
                    numpy_runs)
                row = dict(image=label, xi=xi, shape=shape, pilot_pixels=int(x1.size),
                           native_exact_us=native_exact / 1e3, native_exact_p10_us=native_exact_p10 / 1e3,
                           native_fixed_us=native_fixed / 1e3, native_fixed_p10_us=native_fixed_p10 / 1e3,
                           numpy_exact_us=numpy_exact / 1e3, ratio=numpy_exact / native_exact,
                           native_ns_per_pilot_pixel=native_fixed / x1.size,
                           runs=dict(native=native_runs, numpy=numpy_runs))
                rows_out.append(row)
                print(f"{label:24} {xi:5.2f} {shape:>7} {x1.size:9d} {native_exact / 1e3:10.1f} us "
                      f"{native_fixed / 1e3:10.1f} us {numpy_exact / 1e3:9.0f} us {row['ratio']:6.0f}x "
                      f"{row['native_ns_per_pilot_pixel']:7.2f}")
    return rows_out


def build_example() -> Path:
    # With the std feature, as the Python binding builds the kernel (its vectorised square root).
    subprocess.run([CARGO, "build", "--release", "-p", "sparsescan-kernel", "--features", "std", "--example",
                    "bench_kernel"], cwd=NATIVE, check=True,
                   env={**os.environ, "CARGO_BUILD_JOBS": os.environ.get("CARGO_BUILD_JOBS", "2")})
    return NATIVE / "target" / "release" / "examples" / "bench_kernel"


def bench_rust(quick: bool) -> list[dict]:
    binary = build_example()
    out = subprocess.run([str(binary), "--repeat", "51" if quick else "201"], check=True, capture_output=True, text=True)
    results = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    print("\n## rust: refine_knn inside Rust (median, p10), seed varied per run")
    print(f"{'image':>10} {'xi':>5} {'shape':>7} {'solver':>10} {'median':>10} {'p10':>10} {'ns/px':>7}")
    for r in results:
        if quick and r["xi"] not in (0.1, 0.2):
            continue
        print(f"{r['height']}x{r['width']:<5} {r['xi']:5.2f} {r['shape']:>7} {r['solver']:>10} "
              f"{r['median_ns'] / 1e3:7.1f} us {r['p10_ns'] / 1e3:7.1f} us {r['ns_per_pilot_pixel']:7.2f}")
    return results


def bench_callgrind(quick: bool) -> list[dict]:
    if shutil.which("valgrind") is None:
        print("\n## callgrind: valgrind not installed, skipped")
        return []
    binary = build_example()
    results = []
    print("\n## callgrind: instructions inside one refine_knn, 463x370, xi = 0.2")
    print(f"{'shape':>7} {'solver':>10} {'instructions':>13} {'per pilot px':>13} {'us at 100 MHz, 1 IPC':>22}")
    for shape in SHAPES:
        for solver in ("exact", "bisection", "fixed"):
            out_file = Path("/tmp") / f"sparsescan-callgrind-{os.getpid()}-{shape}-{solver}.out"
            run = subprocess.run(
                ["valgrind", "--tool=callgrind", "--toggle-collect=*refine_knn*", f"--callgrind-out-file={out_file}",
                 str(binary), "--once", "370", "463", "0.2", shape, solver],
                capture_output=True, text=True, check=True)
            out_file.unlink(missing_ok=True)
            collected = [line for line in run.stderr.splitlines() if "Collected" in line]
            instructions = int(collected[-1].split(":")[-1].strip().replace(",", ""))
            pilot_pixels = grid_positions(370, 0.1).size * grid_positions(463, 0.1).size
            results.append(dict(shape=shape, solver=solver, instructions=instructions,
                                per_pilot_pixel=instructions / pilot_pixels))
            print(f"{shape:>7} {solver:>10} {instructions:13,d} {instructions / pilot_pixels:13.1f} "
                  f"{instructions / 100:22.0f}")
    return results + callgrind_binding()


#: One refinement through the binding, as a child process: argv = instruction set, calls. The
#: synthetic 463x370 map of bench_sampling.py when SPARSESCAN_DATA has no Art.
_BINDING_CALLS = """
import sys
sys.path.insert(0, {benchmarks!r})
from bench_sampling import SEED, art_scene, knn_pilot
from sparsescan import _native
scene, label = art_scene()
rows, cols, _, x1, count, _ = knn_pilot(scene, 0.2)
_native.use_instruction_set(sys.argv[1])
for _ in range(int(sys.argv[2])):
    _native.refine_knn(x1, rows, cols, *scene.shape, count=count, neighbourhood="square", seed=SEED)
"""


def callgrind_binding() -> list[dict]:
    """Instructions of one ``sparsescan._native.refine_knn`` call on the Art pilot (xi = 0.2)
    under each instruction set valgrind runs (it has no AVX-512, so not x86-64-v4):
    six calls less one, over five, so that the first call's growth of the working memory is left
    out."""
    script = _BINDING_CALLS.format(benchmarks=str(Path(__file__).resolve().parent))
    counted = {}
    for name in _native.instruction_sets():
        totals = []
        for calls in (1, 6):
            out_file = Path("/tmp") / f"sparsescan-callgrind-binding-{os.getpid()}-{name}-{calls}.out"
            run = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=_native::refine_knn",
                                  f"--callgrind-out-file={out_file}", sys.executable, "-c", script, name, str(calls)],
                                 capture_output=True, text=True)
            out_file.unlink(missing_ok=True)
            collected = [line for line in run.stderr.splitlines() if "Collected" in line]
            if run.returncode != 0 or not collected:
                break  # the set is not one valgrind's processor model has
            totals.append(int(collected[-1].split(":")[-1].strip().replace(",", "")))
        if len(totals) == 2:
            counted[name] = (totals[1] - totals[0]) // 5
    print("\n## callgrind: instructions of one _native.refine_knn call through Python (Art pilot, xi = 0.2, "
          "square, exact), by instruction set")
    for name, instructions in counted.items():
        print(f"{name:>10} {instructions:13,d}")
    return [dict(instruction_set=name, instructions=n) for name, n in counted.items()]


def bench_streaming(quick: bool) -> list[dict]:
    names = PAPER_SCENES[:2] if quick else PAPER_SCENES
    if data_dir() is None:
        print("\n## streaming: SPARSESCAN_DATA not set, skipped")
        return []
    xis = [0.1, 0.2]
    seeds = [1, 2] if quick else [1, 2, 3, 4]
    pan = 8
    results = []
    print(f"\n## streaming: PSNR (dB, linear interpolation) of the single pass vs the two-pass sampler, "
          f"4-NN square, mean of {len(seeds)} seeds")
    print(f"{'scene':14} {'xi':>4} {'two-pass':>9} {'stream running':>15} {'stream prev.':>13} "
          f"{'achieved xi (2p / run / prev)':>31}")
    for name in names:
        full = load_scene(name)
        height, width = full.depth.shape
        frame = load_scene(name, crop=(0, 0, height, width - pan))
        previous = load_scene(name, crop=(0, pan, height, width - pan))
        for xi in xis:
            scores = {"two_pass": [], "running": [], "previous": []}
            achieved = {key: [] for key in scores}
            for seed in seeds:
                before = sample(previous, "knn", ratio=xi, rng=seed)
                runs = {
                    "two_pass": sample(frame, "knn", ratio=xi, rng=seed),
                    "running": sample(frame, "knn-streaming", ratio=xi, rng=seed),
                    "previous": sample(frame, "knn-streaming", ratio=xi, rng=seed, tau=before.info["tau"]),
                }
                for key, acquisition in runs.items():
                    estimate, _ = reconstruct(acquisition, method="linear")
                    scores[key].append(psnr(estimate, frame.depth, mask=frame.valid))
                    achieved[key].append(acquisition.ratio_achieved)
            row = dict(scene=name, xi=xi, **{f"psnr_{k}": float(np.mean(v)) for k, v in scores.items()},
                       **{f"ratio_{k}": float(np.mean(v)) for k, v in achieved.items()})
            results.append(row)
            print(f"{name:14} {xi:4.2f} {row['psnr_two_pass']:9.2f} {row['psnr_running']:9.2f} "
                  f"({row['psnr_running'] - row['psnr_two_pass']:+.2f}) {row['psnr_previous']:7.2f} "
                  f"({row['psnr_previous'] - row['psnr_two_pass']:+.2f})   "
                  f"{row['ratio_two_pass']:.4f} / {row['ratio_running']:.4f} / {row['ratio_previous']:.4f}")
    for xi in xis:
        subset = [r for r in results if r["xi"] == xi]
        if subset:
            print(f"{'mean':14} {xi:4.2f} {np.mean([r['psnr_two_pass'] for r in subset]):9.2f} "
                  f"{np.mean([r['psnr_running'] - r['psnr_two_pass'] for r in subset]):+15.2f} "
                  f"{np.mean([r['psnr_previous'] - r['psnr_two_pass'] for r in subset]):+13.2f}")
    return results


SECTIONS = {"patterns": bench_patterns, "rust": bench_rust, "callgrind": bench_callgrind, "streaming": bench_streaming}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer sizes, repeats and scenes")
    parser.add_argument("--only", action="append", choices=sorted(SECTIONS), help="run only these sections")
    parser.add_argument("--json", type=Path, help="also write every figure to this JSON file")
    args = parser.parse_args(argv)
    print(f"# bench_native: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start")
    report = {name: SECTIONS[name](args.quick) for name in (args.only or SECTIONS)}
    report["load_average_end"] = os.getloadavg()[0]
    print(f"# load average {report['load_average_end']:.1f} at the end")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
