"""ADMM WT+CT run far past its iteration cap: residuals, penalties and PSNR per iteration (issue 13).

    python benchmarks/admm_convergence.py [--scene middlebury/2005/Art] [--ratio 0.1]
        [--iterations 5000] [--penalty-decay 0.95] [--initial samples|l1-tv2] [--unknown zero]
        [--csv OUT.csv] [--check]

Samples the scene with the 4-NN square k-NN sampler (alpha 0.5, rng 0), then runs the ADMM of
[13] (single scale, toolbox defaults, ``sparsescan.reconstruct.admm``) for ``--iterations``
iterations with no stopping rule, and logs at every iteration:

- the objective 1/2 ||S x - b||^2 + lambda1 ||W1 Phi1 x||_1 + lambda2 ||W2 Phi2 x||_1 + beta ||D x||_1;
- the relative change ||x_k - x_{k-1}|| / ||x_k|| (what the default rule compares with tol = 1e-5);
- the primal residuals ||r - x||, ||u1 - Phi1 x||, ||u2 - Phi2 x||, ||v - D x|| and the dual ones,
  measured as penalty x change of the split variable (mu ||r_k - r_{k-1}||, rho_l ||u_l,k - u_l,k-1||,
  gamma ||v_k - v_{k-1}||: Boyd et al.'s s = rho A^T B (z_k - z_{k-1}) without the A^T, which is an
  isometry or nearly one here);
- the penalties mu, rho1, rho2, gamma after the schedule;
- the PSNR of clip(x, 0, 1) against the truth (valid pixels) every ``--psnr-every`` iterations.

It prints a summary at 100, 150, 400, 1000, 2000, ... iterations, l1-tv2 on the same samples, and
the objective at the truth. ``--initial l1-tv2`` starts the ADMM from the l1-tv2 reconstruction of
the same samples instead of [13]'s start (the samples, zero elsewhere): whether the ADMM keeps a
better map or leaves it for a lower objective tells the model from the stopping point. ``--check`` also runs ``admm_wtct(acq, max_iterations=400)`` and
checks that its history equals this loop's first 400 iterations (the loop is the library's).
Runs on one core (thread counts pinned before numpy is imported).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sparsescan.data import load_scene  # noqa: E402
from sparsescan.metrics import psnr  # noqa: E402
from sparsescan.reconstruct.admm import DEFAULTS, admm_objective, admm_wtct  # noqa: E402
from sparsescan.reconstruct.admm_multiscale import sample_images, sparsity_terms  # noqa: E402
from sparsescan.reconstruct.admm_solver import ADMMSolver  # noqa: E402
from sparsescan.reconstruct.l1_tv2 import l1_tv2  # noqa: E402
from sparsescan.sampling import sample  # noqa: E402

MILESTONES = (1, 10, 50, 100, 150, 200, 400, 700, 1000, 1500, 2000, 3000, 4000, 5000, 7500, 10000, 20000)


def _norm(values: np.ndarray) -> float:
    flat = values.reshape(-1)
    return math.sqrt(float(np.dot(flat, flat)))


def run(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene, data_dir=args.data_dir, unknown=args.unknown)
    acq = sample(scene, "knn", ratio=args.ratio, k=4, alpha=0.5, rng=args.seed)
    truth = scene.depth
    print(f"scene {args.scene} {truth.shape[0]}x{truth.shape[1]} unknown={args.unknown}; 4-NN square k-NN, "
          f"xi={args.ratio}, {acq.samples} samples; penalty_decay={args.penalty_decay}", flush=True)

    options = dict(DEFAULTS, wavelet="db2", wavelet_levels=2, dfb_levels=(5, 6), fan_filters="9-7",
                   contourlet_step="inverse")
    mask, data = sample_images(acq)
    terms = sparsity_terms("admm-wtct", mask.shape, options)
    initial = None
    if args.initial == "l1-tv2":
        initial, _ = l1_tv2(acq)
        print(f"start: l1-tv2, {psnr(initial, truth, mask=scene.valid):.3f} dB, ADMM objective "
              f"{admm_objective(acq, initial):.6g}", flush=True)
    solver = ADMMSolver(mask, data, terms, beta=options["beta"], mu=options["mu"], gamma=options["gamma"],
                        penalty_decay=args.penalty_decay, residual_growth=options["residual_growth"],
                        initial=initial)
    rows = []
    started = time.process_time()
    for iteration in range(1, args.iterations + 1):
        before_r, before_u, before_v = solver.r.copy(), [u.copy() for u in solver.u], solver.v.copy()
        record = solver.step()
        row = {"iteration": iteration, "objective": record["objective"], "relative_change": record["relative_change"],
               "primal_r": _norm(solver.r - solver.x), "dual_r": solver.mu * _norm(solver.r - before_r)}
        for term, u, analysed, old in zip(solver.terms, solver.u, solver.coefficients, before_u):
            row[f"primal_{term.name}"] = _norm(u - analysed)
            row[f"dual_{term.name}"] = term.penalty * _norm(u - old)
        row["primal_tv"] = _norm(solver.v - solver.dx)
        row["dual_tv"] = solver.gamma * _norm(solver.v - before_v)
        row.update(mu=solver.mu, gamma=solver.gamma, **{f"rho_{t.name}": t.penalty for t in solver.terms})
        if iteration % args.psnr_every == 0 or iteration in MILESTONES or iteration == args.iterations:
            row["psnr_db"] = psnr(np.clip(solver.x, 0.0, 1.0), truth, mask=scene.valid)
        rows.append(row)
        if iteration in MILESTONES or iteration == args.iterations:
            _print_row(row, time.process_time() - started)
    cpu = time.process_time() - started
    print(f"{args.iterations} iterations in {cpu:.1f} s CPU ({1000 * cpu / args.iterations:.1f} ms each)")

    changes = np.array([r["relative_change"] for r in rows])
    below = np.nonzero(changes[1:] <= DEFAULTS["tol"])[0]
    first = int(below[0]) + 2 if below.size else None
    print(f"first iteration with relative change <= tol {DEFAULTS['tol']:g}: {first}")
    objective_truth = admm_objective(acq, np.clip(truth, 0.0, 1.0))
    print(f"objective at the truth: {objective_truth:.6g}; at the last iterate: {rows[-1]['objective']:.6g}")
    depth, info = l1_tv2(acq)
    print(f"l1-tv2 on the same samples: {psnr(depth, truth, mask=scene.valid):.3f} dB "
          f"({info.iterations} iterations, converged={info.converged}); its ADMM objective "
          f"{admm_objective(acq, depth):.6g}")

    if args.check:
        _, reference = admm_wtct(acq, max_iterations=min(400, args.iterations), tol=1e-300,
                                 penalty_decay=args.penalty_decay, initial=initial)
        same = all(a["objective"] == b["objective"] for a, b in zip(reference.history, rows))
        print(f"check: admm_wtct's history equals this loop's first {len(reference.history)} iterations: {same}")
        if not same:
            return 1
    if args.csv:
        fields = sorted({key for row in rows for key in row}, key=lambda k: (k != "iteration", k))
        with open(args.csv, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fields)
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {len(rows)} rows to {args.csv}")
    return 0


def _print_row(row: dict, cpu: float) -> None:
    psnr_text = f"{row['psnr_db']:.3f}" if "psnr_db" in row else "-"
    print(f"it {row['iteration']:>6d}  obj {row['objective']:.6f}  change {row['relative_change']:.2e}  "
          f"primal r/wt/ct/tv {row['primal_r']:.2e}/{row['primal_wavelet']:.2e}/{row['primal_contourlet']:.2e}/"
          f"{row['primal_tv']:.2e}  dual {row['dual_r']:.2e}/{row['dual_wavelet']:.2e}/{row['dual_contourlet']:.2e}/"
          f"{row['dual_tv']:.2e}  mu {row['mu']:.2e} rho {row['rho_wavelet']:.2e}/{row['rho_contourlet']:.2e} "
          f"gamma {row['gamma']:.2e}  PSNR {psnr_text}  ({cpu:.0f} s)", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="middlebury/2005/Art")
    parser.add_argument("--data-dir", default=os.environ.get("SPARSESCAN_DATA"))
    parser.add_argument("--unknown", default="zero", help="how the scene treats unknown pixels (load_scene)")
    parser.add_argument("--ratio", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int, default=5000)
    parser.add_argument("--penalty-decay", type=float, default=DEFAULTS["penalty_decay"])
    parser.add_argument("--initial", choices=("samples", "l1-tv2"), default="samples",
                        help="the ADMM's start: [13]'s (the samples, zero elsewhere) or the l1-tv2 map")
    parser.add_argument("--psnr-every", type=int, default=50)
    parser.add_argument("--csv", default=None, help="write the per-iteration log to this CSV file")
    parser.add_argument("--check", action="store_true", help="compare the first 400 iterations with admm_wtct")
    args = parser.parse_args(argv)
    if not 1 <= args.iterations <= 1_000_000:
        parser.error("--iterations must be in [1, 1000000]")
    if not 1 <= args.psnr_every <= args.iterations:
        parser.error("--psnr-every must be in [1, --iterations]")
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
