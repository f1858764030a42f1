"""Seed spread of the six-image mean: 8-NN alpha 0.7 at 10 %, 512x512, L1-TV2, seeds 0-3."""
import numpy as np, sparsescan as ss
from sparsescan.reconstruct import reconstruct
from sparsescan.experiments.presets import SIX_TESTBEDS
scenes = [ss.load_scene(f"{n}?size=512x512", unknown="zero") for n in SIX_TESTBEDS]
means = []
for seed in range(4):
    v = [ss.psnr(reconstruct(ss.sample(sc, "knn", ratio=0.1, k=8, neighbourhood="8nn", alpha=0.7, rng=seed), method="l1-tv2")[0], sc.depth) for sc in scenes]
    means.append(np.mean(v)); print(seed, round(means[-1], 3), flush=True)
print("spread (max-min) %.3f, std %.3f" % (max(means) - min(means), np.std(means, ddof=1)))
