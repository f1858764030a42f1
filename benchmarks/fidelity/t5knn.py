"""Table V 'This work' row (4-NN square, alpha 0.5, xi from chi by Table IV) under phases and sizes."""
import numpy as np, sparsescan as ss
from sparsescan.experiments.presets import SIX_TESTBEDS
from sparsescan.budget import max_ratio
paper = [4.7321, 9.5067, 14.198, 18.8839, 23.0648]
chis = [0.05, 0.10, 0.15, 0.20, 0.25]
for size in ["third", "512x512", "512"]:
    scenes = [ss.load_scene(n if size == "third" else f"{n}?size={size}", unknown="zero") for n in SIX_TESTBEDS]
    for phase in ["centred", "origin"]:
        row = []
        for chi in chis:
            xi = max_ratio("knn", chi)
            vals = [ss.sample(sc, "knn", ratio=xi, k=4, neighbourhood="square", alpha=0.5, rng=seed, phase=phase).indices.size / sc.size
                    for sc in scenes for seed in range(10)]
            row.append(100 * np.mean(vals))
        print(f"{size:8s} {phase:8s} " + " ".join(f"{v:.4f}" for v in row) + f"  max|diff| {max(abs(a-b) for a,b in zip(row,paper)):.4f}", flush=True)
print("paper            ", " ".join(f"{v:.4f}" for v in paper))
