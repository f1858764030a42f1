"""Fig. 11 at 25 %, ThirdSize, unknown=zero, l1-tv2: 8-NN alpha 0.5 vs the grid (is 6.27 dB an 8-NN gain?)."""
import json
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
from sparsescan.experiments.presets import MIDDLEBURY_27
for name in MIDDLEBURY_27:
    sc = ss.load_scene(name, unknown="zero")
    a = ss.sample(sc, "knn", ratio=0.25, k=8, neighbourhood="8nn", alpha=0.5, rng=0)
    d, _ = reconstruct(a, method="l1-tv2")
    print(json.dumps({"scene": name, "knn8": round(ss.psnr(d, sc.depth), 3), "ratio": round(a.indices.size / sc.size, 5)}), flush=True)
