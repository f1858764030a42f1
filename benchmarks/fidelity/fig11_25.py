"""Fig. 11 at xi: grid vs 4-NN square (alpha 0.5), l1-tv2, unknown=zero, 27 scenes, one size."""
import sys, json
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
from sparsescan.experiments.presets import MIDDLEBURY_27
xi = float(sys.argv[1]); size = sys.argv[2]
for name in MIDDLEBURY_27:
    src = name if size == "third" else f"{name}?size={size}&resample=bicubic"
    sc = ss.load_scene(src, unknown="zero")
    out = {"scene": name, "size": size, "shape": sc.shape}
    for lab, kw in [("grid", dict(method="grid")), ("knn", dict(method="knn", k=4, neighbourhood="square", alpha=0.5, rng=0))]:
        a = ss.sample(sc, ratio=xi, **kw); d, _ = reconstruct(a, method="l1-tv2")
        out[lab] = round(ss.psnr(d, sc.depth), 3)
    out["gain"] = round(out["knn"] - out["grid"], 3)
    print(json.dumps(out), flush=True)
