"""Real-time benchmark: one frame sampled, packed, unpacked, reconstructed and scored, stage by stage.

    python benchmarks/bench_realtime.py [--quick] [--data-dir DIR] [--frames N] [--json OUT]

Conditions: the 463x370 Middlebury 2005 images Art and Moebius, k-NN sampler (4-NN square,
alpha = 0.5) at xi = 0.1 and 0.2. Every frame is fresh: a new seed, so a new pattern, and the
interpolation pattern cache is cleared before each frame, as a sensor delivering frames would see.
Per frame and stage it times

- sample: ``sparsescan.sampling.sample`` (the simulated sensor and the sampler),
- pack+unpack: ``container.pack_frame`` (8-bit codes) then ``container.unpack_frame`` and
  ``Frame.to_acquisition``; the reconstruction uses the decoded (quantised) samples,
- reconstruct: the method on the decoded acquisition,
- score: ``metrics.score`` against the scene,

and prints the median of each and of the frame total over ``--frames`` frames, the total's ratio
to the 33 ms budget of a 30 fps frame, and the mean PSNR. Methods: ``biharmonic`` (the real-time
reconstructor), ``linear``, ``l1-tv2`` (its defaults: the biharmonic warm start, counted in the
reconstruct stage, and tol 5e-5), ``l1-tv2 tol=2e-5`` (the tolerance it had before) and
``l1-tv2<linear`` (l1-tv2 as it was before: linear warm start, a Delaunay per frame, tol 2e-5).

It runs on one core: the BLAS/FFT thread counts are pinned to 1 before numpy is imported. CPU
time is what is reported (the machine may be shared; wall time is printed beside it).

``--quick``: Art only, 3 frames, l1-tv2 left out.

``--psnr-all``: instead, the mean PSNR over every Middlebury scene of the registry (27) of
``biharmonic`` (holes="auto", the default, and holes="off") and ``linear`` on the same samples
(seed 0), for the k-NN, grid, random and oracle samplers at xi = 0.1 and 0.2 (``--samplers`` to
choose); "harmonic" counts the scenes whose pattern got the harmonic fill.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sparsescan import container  # noqa: E402
from sparsescan.data import load_scene  # noqa: E402
from sparsescan.metrics import score  # noqa: E402
from sparsescan.reconstruct import reconstruct  # noqa: E402
from sparsescan.reconstruct.biharmonic import biharmonic  # noqa: E402
from sparsescan.reconstruct.interpolate import clear_pattern_cache  # noqa: E402
from sparsescan.reconstruct.l1_tv2 import l1_tv2  # noqa: E402
from sparsescan.sampling import sample  # noqa: E402

SCENES = ("middlebury/2005/Art", "middlebury/2005/Moebius")
RATIOS = (0.1, 0.2)
BUDGET_S = 1.0 / 30.0
STAGES = ("sample", "pack+unpack", "reconstruct", "score")


def _linear_then_l1_tv2(acquisition):
    # l1-tv2 as it was before: the reference's warm start (linear) and tol 2e-5.
    warm, _ = reconstruct(acquisition, method="linear")
    return l1_tv2(acquisition, initial=warm, tol=2e-5)


METHODS = {
    "biharmonic": lambda acq: biharmonic(acq),
    "linear": lambda acq: reconstruct(acq, method="linear"),
    "l1-tv2": lambda acq: reconstruct(acq, method="l1-tv2"),
    "l1-tv2 tol=2e-5": lambda acq: reconstruct(acq, method="l1-tv2", tol=2e-5),
    "l1-tv2<linear": _linear_then_l1_tv2,
}


def _timed(function, *args):
    wall0, cpu0 = time.perf_counter(), time.process_time()
    result = function(*args)
    return result, time.process_time() - cpu0, time.perf_counter() - wall0


def one_frame(scene, ratio, seed, reconstructor):
    clear_pattern_cache()
    cpu, wall = {}, {}
    acq, cpu["sample"], wall["sample"] = _timed(lambda: sample(scene, "knn", ratio=ratio, rng=seed))
    decoded, cpu["pack+unpack"], wall["pack+unpack"] = _timed(
        lambda: container.unpack_frame(container.pack_frame(acq, bits=8)).to_acquisition())
    (depth, _info), cpu["reconstruct"], wall["reconstruct"] = _timed(reconstructor, decoded)
    scores, cpu["score"], wall["score"] = _timed(score, depth, scene)
    return cpu, wall, scores["psnr_db"], acq.samples


def bench_condition(scene, ratio, methods, frames):
    rows = []
    for label in methods:
        cpus, walls, psnrs, samples = [], [], [], []
        for frame in range(frames):
            cpu, wall, psnr_db, count = one_frame(scene, ratio, 1000 + frame, METHODS[label])
            cpus.append(cpu)
            walls.append(wall)
            psnrs.append(psnr_db)
            samples.append(count)
        row = {"scene": scene.name.split("/")[-1], "ratio": ratio, "method": label, "frames": frames,
               "samples": int(statistics.median(samples)), "psnr_db": statistics.mean(psnrs)}
        for stage in STAGES:
            row[f"{stage}_cpu_s"] = statistics.median(c[stage] for c in cpus)
        row["total_cpu_s"] = statistics.median(sum(c.values()) for c in cpus)
        row["total_wall_s"] = statistics.median(sum(w.values()) for w in walls)
        row["budget_ratio"] = row["total_cpu_s"] / BUDGET_S
        rows.append(row)
        print(format_row(row), flush=True)
    return rows


HEADER = (f"{'scene':<8} {'xi':>4} {'method':<18} {'sample':>8} {'pack+un':>8} {'recon':>8} {'score':>8} "
          f"{'total':>8} {'wall':>8} {'x33ms':>6} {'PSNR dB':>8}")


def format_row(row):
    ms = [f"{1e3 * row[f'{stage}_cpu_s']:>8.2f}" for stage in STAGES]
    return (f"{row['scene']:<8} {row['ratio']:>4.2f} {row['method']:<18} {' '.join(ms)} "
            f"{1e3 * row['total_cpu_s']:>8.2f} {1e3 * row['total_wall_s']:>8.2f} {row['budget_ratio']:>6.2f} "
            f"{row['psnr_db']:>8.3f}")


def middlebury_scenes():
    from sparsescan.data.registry import registry_names
    return list(registry_names(collection="middlebury"))


#: The columns of --psnr-all: label -> biharmonic keyword options (the default engine).
PSNR_VARIANTS = {"biharmonic": {}, "biharmonic holes=off": {"holes": "off"}}


def psnr_all(data_dir, samplers):
    names = middlebury_scenes()
    cells = {}
    for name in names:
        scene = load_scene(name, data_dir=data_dir)
        for sampler in samplers:
            for ratio in RATIOS:
                acq = sample(scene, sampler, ratio=ratio, rng=0)
                clear_pattern_cache()
                row = {"linear": score(reconstruct(acq, method="linear")[0], scene)["psnr_db"]}
                for label, options in PSNR_VARIANTS.items():
                    depth, info = biharmonic(acq, **options)
                    row[label] = score(depth, scene)["psnr_db"]
                    row[f"{label} fill"] = info.options["fill"]
                cells.setdefault((sampler, ratio), []).append(row)
        print(f"  {name}", file=sys.stderr, flush=True)
    labels = ["linear", *PSNR_VARIANTS]
    print(f"Mean PSNR (dB) over {len(names)} Middlebury scenes, seed 0, the same samples for every method")
    print(f"{'sampler':<8} {'xi':>4} " + " ".join(f"{label:>21}" for label in labels)
          + f" {'biharm - lin':>12} {'worst':>7} {'harmonic':>8}")
    for (sampler, ratio), rows in cells.items():
        means = [statistics.mean(r[label] for r in rows) for label in labels]
        worst = min(r["biharmonic"] - r["linear"] for r in rows)
        harmonic = sum(r["biharmonic fill"] == "harmonic" for r in rows)
        print(f"{sampler:<8} {ratio:>4.2f} " + " ".join(f"{m:>21.3f}" for m in means)
              + f" {means[1] - means[0]:>+12.3f} {worst:>+7.3f} {harmonic:>5}/{len(rows)}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="Art only, 3 frames, l1-tv2 left out.")
    parser.add_argument("--data-dir", default=os.environ.get("SPARSESCAN_DATA"),
                        help="Middlebury data directory (default: $SPARSESCAN_DATA).")
    parser.add_argument("--frames", type=int, default=None, help="Fresh frames per cell (default 15; 3 with --quick).")
    parser.add_argument("--methods", default=None,
                        help=f"Comma-separated, from {', '.join(METHODS)} (default all; --quick: no l1-tv2).")
    parser.add_argument("--json", dest="json_out", default=None, help="Also write the rows to this JSON file.")
    parser.add_argument("--psnr-all", action="store_true",
                        help="Mean PSNR over every Middlebury scene: biharmonic (holes auto / off) against linear.")
    parser.add_argument("--samplers", default="knn,grid,random,oracle", help="Samplers for --psnr-all.")
    args = parser.parse_args(argv)
    if args.psnr_all:
        if not args.data_dir or not os.path.isdir(os.path.join(args.data_dir, "middlebury")):
            sys.exit("--psnr-all needs the data directory (set SPARSESCAN_DATA or pass --data-dir)")
        psnr_all(args.data_dir, [s.strip() for s in args.samplers.split(",") if s.strip()])
        return
    frames = args.frames or (3 if args.quick else 15)
    if frames < 1:
        parser.error("--frames must be at least 1")
    if args.methods is None:
        labels = [m for m in METHODS if not (args.quick and m.startswith("l1-tv2"))]
    else:
        labels = [m.strip() for m in args.methods.split(",") if m.strip()]
        unknown = [m for m in labels if m not in METHODS]
        if unknown:
            parser.error(f"unknown method {unknown[0]!r}; choose from {', '.join(METHODS)}")
    scenes = SCENES[:1] if args.quick else SCENES
    print(f"sparsescan real-time benchmark: {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}, one thread; k-NN 4-NN square, "
          f"alpha 0.5; {frames} fresh frame(s) per cell; medians of CPU time in ms; budget 33.3 ms")
    print(HEADER)
    rows = []
    for name in scenes:
        try:
            scene = load_scene(name, data_dir=args.data_dir)
        except (FileNotFoundError, ValueError, OSError) as exc:
            sys.exit(f"cannot load {name}: {exc} (set SPARSESCAN_DATA or pass --data-dir)")
        for ratio in RATIOS:
            rows.extend(bench_condition(scene, ratio, labels, frames))
    if args.json_out:
        with open(args.json_out, "w") as handle:
            json.dump(rows, handle, indent=1)


if __name__ == "__main__":
    main()
