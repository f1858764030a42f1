"""Beyond at 512x512 (bicubic): 4-NN square a0.5 and 8-NN a0.5, l1-tv2, six testbeds, unknown=zero."""
import json
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
from sparsescan.experiments.presets import SIX_TESTBEDS
for name in SIX_TESTBEDS:
    sc = ss.load_scene(f"{name}?size=512x512&resample=bicubic", unknown="zero")
    for xi in (0.1, 0.25):
        for k, nb in ((4, "square"), (8, "8nn")):
            a = ss.sample(sc, "knn", ratio=xi, k=k, neighbourhood=nb, alpha=0.5, rng=0)
            d, _ = reconstruct(a, method="l1-tv2")
            print(json.dumps({"scene": name, "xi": xi, "k": k, "psnr": round(ss.psnr(d, sc.depth), 3)}), flush=True)
