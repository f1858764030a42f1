"""The library frame loop against the same steps written out by hand: what ``sparsescan.pipeline``
costs a frame.

    python benchmarks/bench_pipeline.py [--quick] [--data-dir DIR] [--rounds N] [--json OUT]

Condition: Middlebury 2005 Art (463 x 370; the synthetic 240 x 320 planes when the data is
absent), the k-NN sampler at xi = 0.1, biharmonic, 8-bit frames, a fresh seed per round. Three
variants, interleaved in a shuffled order each round so that the machine's load falls on all:

- ``by hand``: ``sample`` -> ``pack_frame`` -> ``unpack_frame().to_acquisition()`` -> ``reconstruct``;
- ``run_frame``: ``pipeline.run_frame(..., scored=False)`` (the same four stages, each timed);
- ``stream``: one frame of ``pipeline.stream`` (options checked once, the PreviousFrame built).

Each variant's median CPU time over the rounds is printed with its ratio to ``by hand``. One core:
the BLAS/FFT thread counts are pinned to 1 before numpy is imported.
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import random  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from sparsescan.container import pack_frame, unpack_frame  # noqa: E402
from sparsescan.data import load_scene  # noqa: E402
from sparsescan.pipeline import run_frame, stream  # noqa: E402
from sparsescan.reconstruct import reconstruct  # noqa: E402
from sparsescan.reconstruct.interpolate import clear_pattern_cache  # noqa: E402
from sparsescan.sampling import sample  # noqa: E402

RATIO = 0.1
METHOD = "biharmonic"


def by_hand(scene, seed):
    acquisition = sample(scene, "knn", ratio=RATIO, rng=seed)
    decoded = unpack_frame(pack_frame(acquisition, bits=8)).to_acquisition()
    return reconstruct(decoded, method=METHOD)[0]


def with_run_frame(scene, seed):
    return run_frame(scene, "knn", METHOD, sampler_options={"ratio": RATIO}, rng=seed, scored=False).depth


def with_stream(scene, seed):
    return next(stream([scene], "knn", METHOD, sampler_options={"ratio": RATIO}, rng=seed, scored=False)).depth


VARIANTS = {"by hand": by_hand, "run_frame": with_run_frame, "stream": with_stream}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 rounds instead of --rounds.")
    parser.add_argument("--rounds", type=int, default=40)
    parser.add_argument("--data-dir", default=None)
    parser.add_argument("--json", default=None, help="Also write the medians to this JSON file.")
    args = parser.parse_args(argv)
    rounds = 10 if args.quick else args.rounds
    try:
        scene = load_scene("middlebury/2005/Art", data_dir=args.data_dir)
    except (ValueError, OSError):
        scene = load_scene()
    order = list(VARIANTS)
    shuffler = random.Random(0)
    times: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for name in VARIANTS:  # one warm-up each (imports, the kernel's first call)
        VARIANTS[name](scene, 0)
    for index in range(rounds):
        shuffler.shuffle(order)
        for name in order:
            clear_pattern_cache()
            start = time.process_time()
            VARIANTS[name](scene, 1000 + index)
            times[name].append(time.process_time() - start)
    base = statistics.median(times["by hand"])
    print(f"{scene.name} {scene.shape[0]}x{scene.shape[1]}, knn xi={RATIO}, {METHOD}, 8-bit frames; "
          f"CPU time, median of {rounds} rounds")
    print(f"{'variant':<10} {'median ms':>10} {'p10 ms':>8} {'p90 ms':>8} {'x by hand':>10}")
    results = {}
    for name in VARIANTS:
        ordered = sorted(times[name])
        median = statistics.median(ordered)
        p10, p90 = ordered[len(ordered) // 10], ordered[(9 * len(ordered)) // 10]
        results[name] = {"median_s": median, "ratio": median / base}
        print(f"{name:<10} {1e3 * median:>10.2f} {1e3 * p10:>8.2f} {1e3 * p90:>8.2f} {median / base:>10.3f}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"scene": scene.name, "rounds": rounds, "variants": results}, handle, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
