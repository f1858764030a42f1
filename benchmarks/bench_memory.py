"""Peak memory per pixel of each stage: making a scene, resizing one, sampling, reconstructing.

Each stage runs in a fresh process at two image sizes; its peak resident memory (Linux VmHWM,
reset by /proc/self/clear_refs just before the stage, so what the setup held counts but not its
own peak) is read after it, and the slope between the two sizes is the stage's bytes per pixel.
These slopes are what ``sparsescan.limits`` budgets against (docs/limits.md, "Memory"):

    python benchmarks/bench_memory.py [--sizes 256 768] [--only reconstruct:linear ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

#: stage -> the code run after the setup (``scene``/``acq`` made at side N), in a fresh process.
STAGES = {
    "scene:synthetic": ("", "scene = load_scene(f'synthetic/planes?shape={N}x{N}')"),
    "scene:resize": ("", "scene = load_scene(f'synthetic/planes?shape=64x64&size={N}x{N}')"),
    "scene:png": ("import numpy as np, imageio.v3 as iio, tempfile, os; "
                  "path = os.path.join(tempfile.mkdtemp(), 'd.png'); "
                  "iio.imwrite(path, (np.random.default_rng(0).random((N, N)) * 254 + 1).astype(np.uint8))",
                  "scene = load_scene(path)"),
}
_SCENE = "scene = load_scene(f'synthetic/planes?shape={N}x{N}')"
for _sampler in ("grid", "knn", "oracle"):
    STAGES[f"sample:{_sampler}"] = (_SCENE, f"acq = sample(scene, '{_sampler}', ratio=0.2, rng=0)"
                                    if _sampler != "grid" else "acq = sample(scene, 'grid', ratio=0.2)")
for _method, _options in (("nearest", ""), ("linear", ""), ("cubic", ""), ("biharmonic", ""),
                          ("l1-tv2", ", max_iterations=5"), ("l1-tv2-diag", ", max_iterations=5"),
                          ("admm-wt", ", max_iterations=3"), ("admm-wtct", ", max_iterations=3"),
                          ("morphological", "")):
    STAGES[f"reconstruct:{_method}"] = (
        _SCENE + "; acq = sample(scene, 'knn', ratio=0.2, rng=0)",
        f"depth, info = reconstruct(acq, method='{_method}'{_options})")

_RUNNER = """
import json, sys
from sparsescan import load_scene, sample, reconstruct
N = {side}
def hwm():
    return next(int(l.split()[1]) * 1024 for l in open('/proc/self/status') if l.startswith('VmHWM'))
{setup}
open('/proc/self/clear_refs', 'w').write('5')
{stage}
print(json.dumps({{"peak": hwm()}}))
"""


def measure(stage: str, side: int) -> int:
    setup, code = STAGES[stage]
    script = _RUNNER.format(side=side, setup=setup, stage=code)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                         env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", **_environ()})
    return json.loads(out.stdout.strip().splitlines()[-1])["peak"]


def _environ() -> dict:
    import os

    return dict(os.environ)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs=2, default=(256, 768), metavar=("SMALL", "LARGE"))
    parser.add_argument("--only", action="append", choices=sorted(STAGES))
    args = parser.parse_args(argv)
    small, large = args.sizes
    print(f"{'stage':<26}{'peak ' + str(small) + '^2':>14}{'peak ' + str(large) + '^2':>14}{'bytes/pixel':>14}")
    for stage in args.only or STAGES:
        low, high = measure(stage, small), measure(stage, large)
        slope = (high - low) / (large * large - small * small)
        print(f"{stage:<26}{low / 2**20:>11.1f} MiB{high / 2**20:>11.1f} MiB{slope:>14.0f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
