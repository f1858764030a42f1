"""Table III at 10 % with ADMM WT+CT (the paper's reconstructor, default limits): grid and 4-NN square, six testbeds, one size."""
import json, sys
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
from sparsescan.experiments.presets import SIX_TESTBEDS
size = sys.argv[1]; xi = float(sys.argv[2])
for name in SIX_TESTBEDS:
    sc = ss.load_scene(name if size == "third" else f"{name}?size={size}", unknown="zero")
    out = {"scene": name, "size": size, "xi": xi}
    for lab, kw in [("grid", dict(method="grid")), ("knn", dict(method="knn", k=4, neighbourhood="square", alpha=0.5, rng=0))]:
        d, info = reconstruct(ss.sample(sc, ratio=xi, **kw), method="admm-wtct")
        out[lab] = round(ss.psnr(d, sc.depth), 3)
    print(json.dumps(out), flush=True)
