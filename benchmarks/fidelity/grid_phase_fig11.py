"""Fig. 11 at XI (argv[1], default 0.25): grid with the centred vs the origin phase against 4-NN square
(alpha 0.5), l1-tv2, unknown=zero, the 27 Middlebury scenes; one JSON-ish line per scene, then the means."""
import math, sys, json, numpy as np, sparsescan
from sparsescan.acquisition import Acquisition
from sparsescan.sensor import SimulatedLidar
from sparsescan.experiments.presets import MIDDLEBURY_27
from sparsescan.reconstruct import reconstruct
xi=float(sys.argv[1]) if len(sys.argv)>1 else 0.25
def origin_positions(L, s):
    out=[]
    i=0
    while math.ceil(i*s)<=L-1:
        out.append(math.ceil(i*s)); i+=1
    return np.array(out)
rows=[]
for name in MIDDLEBURY_27:
    sc=sparsescan.load_scene(name, unknown="zero")
    H,W=sc.shape; s=math.sqrt(1/xi)
    r=origin_positions(H,s); c=origin_positions(W,s)
    idx=(r[:,None]*W+c[None,:]).ravel()
    lid=SimulatedLidar(sc); vals=lid.measure(idx, stage="pilot")
    acq_o=Acquisition(shape=sc.shape, indices=idx, values=vals, stages=lid.stages, sampler="grid", ratio_target=xi, pattern_kind="none")
    acq_c=sparsescan.sample(sc, "grid", ratio=xi)
    acq_k=sparsescan.sample(sc, "knn", ratio=xi, k=4, shape="square", alpha=0.5, rng=0)
    out={}
    for lab,a in [("grid_centred",acq_c),("grid_origin",acq_o),("knn",acq_k)]:
        d,_=reconstruct(a, method="l1-tv2")
        out[lab]=sparsescan.psnr(d, sc.depth)
        out[lab+"_ratio"]=a.indices.size/sc.size
    rows.append((name,out)); print(name, json.dumps({k:round(v,4) for k,v in out.items()}), flush=True)
g_c=np.mean([o["knn"]-o["grid_centred"] for _,o in rows]); g_o=np.mean([o["knn"]-o["grid_origin"] for _,o in rows])
print(f"xi={xi} mean gain knn-grid: centred {g_c:.2f} dB, origin {g_o:.2f} dB; grid origin-centred {np.mean([o['grid_origin']-o['grid_centred'] for _,o in rows]):.2f} dB")
