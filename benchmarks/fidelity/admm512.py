"""Is L1-TV2 our best reconstructor for the beyond answer? 8-NN alpha 0.5 at 512x512: L1-TV2 vs ADMM WT+CT vs ADMM WT (defaults)."""
import json, time
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
for name in ("middlebury/2006/Aloe", "middlebury/2005/Art"):
    sc = ss.load_scene(f"{name}?size=512x512", unknown="zero")
    for xi in (0.1, 0.25):
        a = ss.sample(sc, "knn", ratio=xi, k=8, neighbourhood="8nn", alpha=0.5, rng=0)
        for m in ("l1-tv2", "admm-wtct", "admm-wt"):
            t = time.process_time(); d, info = reconstruct(a, method=m)
            print(json.dumps({"scene": name, "xi": xi, "method": m, "psnr": round(ss.psnr(d, sc.depth), 3),
                              "cpu_s": round(time.process_time() - t, 1)}), flush=True)
