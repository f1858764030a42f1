"""Gain of 4-NN square over the grid at XI (argv[1]) on SCENES (argv[2:]) at ThirdSize and resized to 512x512
(scipy.ndimage.zoom order 3: the lead's first look, before the resize option; see docs/experiments.md)."""
import sparsescan, numpy as np, sys
from scipy.ndimage import zoom
from sparsescan.scene import scene_from_array
from sparsescan.reconstruct.l1_tv2 import l1_tv2
xi=float(sys.argv[1])
names=sys.argv[2:]
for name in names:
    sc=sparsescan.load_scene(name, unknown="zero")
    H,W=sc.shape
    big=np.clip(zoom(sc.depth, (512/H, 512/W), order=3), 0, 1)
    sc5=scene_from_array(big)
    for lab,s in [("third",sc),("512",sc5)]:
        g=sparsescan.sample(s, "grid", ratio=xi); k=sparsescan.sample(s, "knn", ratio=xi, k=4, shape="square", alpha=0.5, rng=0)
        pg=sparsescan.psnr(l1_tv2(g)[0], s.depth); pk=sparsescan.psnr(l1_tv2(k)[0], s.depth)
        print(name, lab, xi, f"grid {pg:.2f} knn {pk:.2f} gain {pk-pg:.2f}", flush=True)
