"""What ``sparsescan.sample`` adds on top of a sampler: the registry lookup and the options record.

Prints, for each sampler at 463x370 and xi = 0.2, the median time of the dispatch alone (the
options record, built and checked on every ``sample()`` call; a loop builds it once and calls
``entry.run``, which takes it as it is) and of the whole ``sample()`` call, which includes the
sensor and the sampler's own work.
One core:

    OMP_NUM_THREADS=1 python benchmarks/bench_sample_dispatch.py [--repeats 200]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import sparsescan as ss
from sparsescan.sampling.registry import SAMPLERS

CASES = {"grid": {"ratio": 0.2}, "knn": {"ratio": 0.2, "k": 4, "neighbourhood": "square"},
         "knn-streaming": {"ratio": 0.2}, "random": {"ratio": 0.2}, "jittered": {"ratio": 0.2}}


def median_us(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e6 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    depth = np.random.default_rng(0).random((370, 463))
    scene = ss.scene_from_array(depth)
    print(f"{'sampler':<15}{'dispatch us':>12}{'sample() us':>14}")
    for name, options in CASES.items():
        entry = SAMPLERS[name]

        def dispatch():
            return entry.options_from(options)

        whole = median_us(lambda: ss.sample(scene, name, rng=1, **options), max(args.repeats // 10, 5))
        print(f"{name:<15}{median_us(dispatch, args.repeats):>12.1f}{whole:>14.0f}")


if __name__ == "__main__":
    main()
