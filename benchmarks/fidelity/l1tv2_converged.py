"""Is l1-tv2 converged at 25 %? Wood2 and Art, grid and 4-NN square: default tolerance vs tol 1e-7 / 5000 iterations."""
import sparsescan, time
from sparsescan.reconstruct.l1_tv2 import l1_tv2, DEFAULT_TOL, DEFAULT_MAX_ITERATIONS
print("defaults", DEFAULT_TOL, DEFAULT_MAX_ITERATIONS)
for name in ["middlebury/2006/Wood2","middlebury/2005/Art"]:
    sc=sparsescan.load_scene(name, unknown="zero")
    for lab,acq in [("grid",sparsescan.sample(sc, "grid", ratio=0.25)),("knn",sparsescan.sample(sc, "knn", ratio=0.25, k=4, shape="square", alpha=0.5, rng=0))]:
        for tol,it in [(DEFAULT_TOL,DEFAULT_MAX_ITERATIONS),(1e-7,5000)]:
            t=time.process_time(); d,info=l1_tv2(acq, tol=tol, max_iterations=it)
            print(name, lab, tol, it, "iters", info.iterations, f"psnr {sparsescan.psnr(d, sc.depth):.2f}", f"{time.process_time()-t:.1f}s", flush=True)
