"""Beyond: k-NN configs x l1-tv2 on the six whole ThirdSize testbeds, unknown=zero, rng 0."""
import sys, json
import sparsescan as ss
from sparsescan.reconstruct import reconstruct
from sparsescan.experiments.presets import SIX_TESTBEDS
ratios = [float(x) for x in sys.argv[1].split(",")]
configs = [(4, "square", 0.25), (4, "square", 0.5), (4, "diamond", 0.5), (8, "8nn", 0.25), (8, "8nn", 0.5), (8, "8nn", 0.7)]
for name in SIX_TESTBEDS:
    sc = ss.load_scene(name, unknown="zero")
    for xi in ratios:
        for k, nb, alpha in configs:
            a = ss.sample(sc, "knn", ratio=xi, k=k, neighbourhood=nb, alpha=alpha, rng=0)
            d, _ = reconstruct(a, method="l1-tv2")
            print(json.dumps({"scene": name, "xi": xi, "k": k, "neighbourhood": nb, "alpha": alpha,
                              "psnr": round(ss.psnr(d, sc.depth), 3), "ratio": round(a.indices.size / sc.size, 5)}), flush=True)
