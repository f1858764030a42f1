"""Beyond at 512x512 (bicubic), rest of the rates: l1-tv2, six testbeds, unknown=zero, rng 0."""
import json
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
from sparsescan.experiments.presets import SIX_TESTBEDS
runs = [(0.05, 4, "square", 0.5), (0.05, 8, "8nn", 0.7), (0.15, 4, "square", 0.5), (0.15, 8, "8nn", 0.5),
        (0.2, 4, "square", 0.5), (0.2, 8, "8nn", 0.5), (0.1, 8, "8nn", 0.7)]
for name in SIX_TESTBEDS:
    sc = ss.load_scene(f"{name}?size=512x512&resample=bicubic", unknown="zero")
    for xi, k, nb, alpha in runs:
        a = ss.sample(sc, "knn", ratio=xi, k=k, neighbourhood=nb, alpha=alpha, rng=0)
        d, _ = reconstruct(a, method="l1-tv2")
        print(json.dumps({"scene": name, "xi": xi, "k": k, "alpha": alpha, "psnr": round(ss.psnr(d, sc.depth), 3)}), flush=True)
    g = ss.sample(sc, "grid", ratio=0.25); d, _ = reconstruct(g, method="l1-tv2")
    print(json.dumps({"scene": name, "xi": 0.25, "k": 0, "alpha": 0, "psnr": round(ss.psnr(d, sc.depth), 3)}), flush=True)
