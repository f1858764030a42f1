"""PSNR of grid vs 4-NN square (alpha 0.5), l1-tv2, unknown=zero, under candidate sizes."""
import sys, json
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
xi = float(sys.argv[1]); which = sys.argv[2]; sizes = sys.argv[3].split(",")
from sparsescan.experiments.presets import SIX_TESTBEDS, MIDDLEBURY_27
scenes = SIX_TESTBEDS if which == "six" else MIDDLEBURY_27
for name in scenes:
    for size in sizes:
        src = name if size == "third" else f"{name}?size={size}&resample=bicubic"
        sc = ss.load_scene(src, unknown="zero")
        out = {"scene": name, "size": size, "shape": sc.shape, "xi": xi}
        for lab, kw in [("grid", dict(method="grid")), ("grid_origin", dict(method="grid", phase="origin")),
                        ("knn", dict(method="knn", k=4, neighbourhood="square", alpha=0.5, rng=0))]:
            a = ss.sample(sc, ratio=xi, **kw)
            d, _ = reconstruct(a, method="l1-tv2")
            out[lab] = round(ss.psnr(d, sc.depth), 3); out[lab + "_ratio"] = round(a.indices.size / sc.size, 5)
        print(json.dumps(out), flush=True)
