"""Sequences benchmark: real LiDAR sequences through the library's frame loop, every sampler side
by side, frame by frame.

    python benchmarks/bench_sequences.py [--quick] [--ablation] [--timing] [--streaming-tau] [--figure PNG]
                                         [--data-dir DIR] [--json OUT]

1. The shared KITTI raw drive (frames 0-19, 65 x 502 range images in one layout) and the Ouster
   recording (3 frames, 128 x 1024), each streamed by ``sparsescan.pipeline.stream`` (sample,
   pack 8 bits, unpack, reconstruct; the previous decoded frame handed on) with grid, knn,
   knn-streaming (carrying its solved tau), temporal, temporal-knn and the oracle, at
   xi = 0.05, 0.1, 0.2, reconstructed by linear and biharmonic. Per frame: RMSE in mm, side by
   side; per sampler: mean RMSE and MAE in mm, PSNR, samples spent (as a share of xi N), passes
   of the scan, planner time (the sample stage, median) and whole-frame time (sample + pack +
   unpack + reconstruct, median), and against knn: mean RMSE ratio and frames won (frames 1-19:
   frame 0 has no previous frame, every temporal sampler is k-NN there).
2. ``--ablation``: the temporal planner's hardness (error, bilinear-error, gradient,
   error+gradient), floor share (0.2, 0.3, 0.5), rounds (1-3) and border rule
   (``borders="undecided"``), and the prediction fed to Alg. 1 (temporal-knn), with biharmonic,
   on the drive and (without ``--quick``) on the Ouster recording.
3. ``--streaming-tau``: the budget knn-streaming spends with tau estimated while streaming, with
   the previous frame's tau_end carried, and with its solved tau carried.
4. Bringing forward alone, median of 50 runs, on a drive frame and an Ouster frame; and the whole
   frame warm (frame 1 run 9 times with frame 0 as its previous frame), k-NN against temporal
   (and temporal with the former default hardness, "error");
   ``--timing`` prints only these (no RMSE tables).
5. ``--figure PNG``: one drive frame (frame 10, xi = 0.1): truth, the k-NN pattern, the temporal
   pattern and both reconstructions (biharmonic).

One core (thread counts pinned before numpy loads). ``--quick``: the drive only, xi = 0.1 and 0.2,
biharmonic only. Every number the README quotes comes from this script.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from sparsescan.data import parse_source  # noqa: E402
from sparsescan.metrics import mae  # noqa: E402
from sparsescan.pipeline import stream  # noqa: E402
from sparsescan.sampling.bring_forward import bring_forward, relative_pose  # noqa: E402
from sparsescan.sampling.registry import SAMPLERS  # noqa: E402
from sparsescan.sensor import SimulatedLidar  # noqa: E402

DRIVE = "kitti/raw/2011_09_26/2011_09_26_drive_0009_sync"
OUSTER = "ouster/OS-1-128_v2.3.0_1024x10_lb_n3.pcap"
RATIOS = (0.05, 0.1, 0.2)
RECONSTRUCTORS = ("linear", "biharmonic")
#: (column label, sampler, options beyond the ratio)
SAMPLER_COLUMNS = (("grid", "grid", {}), ("knn", "knn", {}), ("knn-stream", "knn-streaming", {"carry_tau": True}),
                   ("temporal", "temporal", {}), ("temp-knn", "temporal-knn", {}), ("oracle", "oracle", {}))
ABLATION = (("err.5 r1", "temporal", {"hardness": "error", "floor_share": 0.5, "rounds": 1}),
            ("err.5 r2", "temporal", {"hardness": "error", "floor_share": 0.5, "rounds": 2}),
            ("err.3 r1", "temporal", {"hardness": "error", "floor_share": 0.3, "rounds": 1}),
            ("err.3 r2", "temporal", {"hardness": "error", "floor_share": 0.3, "rounds": 2}),
            ("err.3 r3", "temporal", {"hardness": "error", "floor_share": 0.3, "rounds": 3}),
            ("err.3 und", "temporal", {"hardness": "error", "floor_share": 0.3, "borders": "undecided"}),
            ("err.2 r2", "temporal", {"hardness": "error", "floor_share": 0.2, "rounds": 2}),
            ("bilin.3", "temporal", {"floor_share": 0.3, "hardness": "bilinear-error"}),
            ("grad.3", "temporal", {"floor_share": 0.3, "hardness": "gradient"}),
            ("err+grad.3", "temporal", {"floor_share": 0.3, "hardness": "error+gradient"}),
            ("e+g.5 r2", "temporal", {"floor_share": 0.5, "hardness": "error+gradient"}),
            ("e+g.3 r1", "temporal", {"floor_share": 0.3, "hardness": "error+gradient", "rounds": 1}),
            ("e+g.3 r3", "temporal", {"floor_share": 0.3, "hardness": "error+gradient", "rounds": 3}),
            ("e+g.3 und", "temporal", {"floor_share": 0.3, "hardness": "error+gradient", "borders": "undecided"}),
            ("temp-knn", "temporal-knn", {}), ("knn", "knn", {}))


def passes(acquisition) -> int:
    """Passes of the scan over the frame: 1 + the times the measured row falls back by more than
    a quarter of the frame (a two-pass sampler returns to the top for its refinement)."""
    rows = acquisition.indices // acquisition.shape[1]
    return 1 + int(np.count_nonzero(np.diff(rows) < -acquisition.shape[0] / 4))


def run_sequence(frames, sampler, options, ratio, method):
    rows = []
    for result in stream(frames, sampler, method, sampler_options={"ratio": ratio, **options}, rng=0):
        scene, depth = result.scene, result.depth
        rows.append({"frame": result.index, "rmse_mm": 1000.0 * result.scores["rmse"],
                     "mae_mm": 1000.0 * mae(depth, scene.depth, mask=scene.valid, scale=scene.unit_scale),
                     "psnr_db": result.scores["psnr_db"], "samples": result.acquisition.samples,
                     "spent": result.acquisition.samples / (ratio * scene.depth.size),
                     "passes": passes(result.acquisition), "sample_s": result.latency["sample"],
                     "total_s": result.total_s, "fallback": result.acquisition.info.get("fallback")})
    return rows


def side_by_side(title, columns, results, *, baseline="knn"):
    labels = [label for label, _, _ in columns]
    print(f"\n{title}")
    print("frame " + " ".join(f"{label:>10}" for label in labels))
    frames = len(next(iter(results.values())))
    for i in range(frames):
        print(f"{i:5d} " + " ".join(f"{results[label][i]['rmse_mm']:10.0f}" for label in labels))
    later = slice(1, None)  # frame 0 has no previous frame

    def mean(label, key):
        return statistics.fmean(row[key] for row in results[label][later])

    def median(label, key):
        return statistics.median(row[key] for row in results[label][later])

    print("mean  " + " ".join(f"{mean(label, 'rmse_mm'):10.0f}" for label in labels) + "   RMSE mm, frames 1-")
    print("MAE   " + " ".join(f"{mean(label, 'mae_mm'):10.0f}" for label in labels) + "   mm")
    print("PSNR  " + " ".join(f"{mean(label, 'psnr_db'):10.2f}" for label in labels) + "   dB")
    print("spent " + " ".join(f"{mean(label, 'spent'):10.4f}" for label in labels) + "   samples / (xi N)")
    print("passes" + " ".join(f"{median(label, 'passes'):10.0f}" for label in labels))
    print("plan  " + " ".join(f"{1e3 * median(label, 'sample_s'):10.2f}" for label in labels)
          + "   ms, sample stage (median)")
    print("frame " + " ".join(f"{1e3 * median(label, 'total_s'):10.2f}" for label in labels)
          + "   ms, sample+pack+unpack+reconstruct (median)")
    if baseline in results:
        base = [row["rmse_mm"] for row in results[baseline][later]]
        ratios, wins = [], []
        for label in labels:
            mine = [row["rmse_mm"] for row in results[label][later]]
            ratios.append(statistics.fmean(mine) / statistics.fmean(base))
            wins.append(sum(m < b for m, b in zip(mine, base)))
        print(f"/{baseline:4s}" + " ".join(f"{r:10.3f}" for r in ratios) + "   mean RMSE ratio")
        print("wins  " + " ".join(f"{w:7d}/{frames - 1:2d}" for w in wins) + f"   frames with RMSE below {baseline}'s")


def bring_forward_median(frames, repeats=50):
    before, now = frames[0], frames[1]
    range_m = before.depth * before.unit_scale
    no_return = ~np.isfinite(range_m)
    filled = np.where(no_return, 1.0, range_m)
    relative = relative_pose(before.pose, now.pose)
    bring_forward(filled, no_return, before.geometry, relative)  # the layout's tables, once
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        bring_forward(filled, no_return, before.geometry, relative)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


#: (label, sampler, options beyond the ratio) timed warm; the former default hardness beside the
#: default, so that what the default's gradient costs is read in one run, at one load.
WARM_FRAME_COLUMNS = (("knn", "knn", {}), ("temporal", "temporal", {}),
                      ("temp/error", "temporal", {"hardness": "error"}))


def warm_frame_times(frames, sampler, ratio, repeats=9, options=None):
    """Median seconds per stage and in all of frame 1 run again and again with frame 0 as its
    previous frame (the layout's tables and every allocation warm, as in a long sequence)."""
    from sparsescan.pipeline import run_frame

    chosen = {"ratio": ratio, **(options or {})}
    previous = run_frame(frames[0], sampler, "biharmonic", sampler_options=chosen, rng=0).previous()
    runs = [run_frame(frames[1], sampler, "biharmonic", sampler_options=chosen, rng=0, previous=previous)
            for _ in range(repeats)]
    stages = {stage: statistics.median(run.latency[stage] for run in runs) for stage in runs[0].latency}
    return stages, statistics.median(run.total_s for run in runs)


def streaming_tau(frames, ratio):
    entry = SAMPLERS["knn-streaming"]
    spent = {"running": [], "tau_end carried": [], "solved tau carried": []}
    tau_end = None
    for i, scene in enumerate(frames):
        running = entry.run(SimulatedLidar(scene), entry.options_from({"ratio": ratio}), 0, None)
        carried_end = entry.run(SimulatedLidar(scene), entry.options_from({"ratio": ratio, "tau": tau_end}), 0, None)
        tau_end = carried_end.info["tau_end"]
        if i:
            spent["running"].append(running.ratio_achieved)
            spent["tau_end carried"].append(carried_end.ratio_achieved)
    for result in stream(frames, "knn-streaming", "biharmonic", sampler_options={"ratio": ratio, "carry_tau": True},
                         rng=0, scored=False):
        if result.index:
            spent["solved tau carried"].append(result.acquisition.ratio_achieved)
    return {name: (statistics.fmean(v), min(v), max(v)) for name, v in spent.items()}


def figure(frames, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = {name: list(stream(frames[:11], name, "biharmonic", sampler_options={"ratio": 0.1}, rng=0))[-1]
               for name in ("knn", "temporal")}
    scene = results["knn"].scene
    truth = scene.depth * scene.unit_scale
    panels = [("truth (m)", truth, None)]
    for name in ("knn", "temporal"):
        mask = np.zeros(scene.depth.size, dtype=bool)
        mask[results[name].acquisition.indices] = True
        panels.append((f"{name} pattern", mask.reshape(scene.shape), "gray_r"))
    for name in ("knn", "temporal"):
        result = results[name]
        panels.append((f"{name} + biharmonic, RMSE {1000 * result.scores['rmse']:.0f} mm",
                       result.depth * scene.unit_scale, None))
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 1.6 * len(panels)))
    finite = truth[np.isfinite(truth)]
    for ax, (title, image, cmap) in zip(axes, panels):
        if cmap is None:
            ax.imshow(image, cmap="viridis", vmin=0, vmax=float(np.percentile(finite, 98)), aspect="auto",
                      interpolation="nearest")
        else:
            ax.imshow(image, cmap=cmap, aspect="auto", interpolation="nearest")
        ax.set_title(title, fontsize=9)
        ax.set_axis_off()
    fig.suptitle(f"KITTI raw drive 0009, frame 10, xi = 0.1 (65 x 502 range image)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"\nfigure written to {path}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="The drive only, xi = 0.1 and 0.2, biharmonic.")
    parser.add_argument("--ablation", action="store_true", help="The temporal planner's ablation.")
    parser.add_argument("--timing", action="store_true",
                        help="Only the times: bringing forward and the warm whole frame, no RMSE tables.")
    parser.add_argument("--streaming-tau", action="store_true", help="knn-streaming's spent budget by tau.")
    parser.add_argument("--figure", default=None, help="Write the one-frame figure to this PNG.")
    parser.add_argument("--data-dir", default=os.environ.get("SPARSESCAN_DATA", "../shared/data"))
    parser.add_argument("--json", default=None, help="Also write every row to this JSON file.")
    args = parser.parse_args(argv)
    data = Path(args.data_dir)
    if not (data / DRIVE).is_dir():
        print(f"the KITTI raw drive is not in {data}", file=sys.stderr)
        return 2
    drive = list(parse_source(str(data / DRIVE)).frames())
    sequences = {"KITTI drive 0009 (65 x 502)": drive}
    if not args.quick and (data / OUSTER).is_file():
        try:
            sequences["Ouster OS-1-128 (128 x 1024)"] = list(parse_source(str(data / OUSTER)).frames())
        except ValueError as exc:  # the optional ouster-sdk missing
            print(f"Ouster recording skipped: {exc}")
    ratios = (0.1, 0.2) if args.quick else RATIOS
    methods = ("biharmonic",) if args.quick else RECONSTRUCTORS
    dump = []
    for label, frames in sequences.items():
        print(f"\nbring forward, {label}: {1e3 * bring_forward_median(frames):.2f} ms (median of 50, one core)")
        for ratio in (0.1, 0.2):
            for column, sampler, options in WARM_FRAME_COLUMNS:
                stages, total = warm_frame_times(frames, sampler, ratio, options=options)
                print(f"  warm frame, {column:10s} xi = {ratio:g}: {1e3 * total:6.1f} ms ("
                      + ", ".join(f"{stage} {1e3 * seconds:.1f}" for stage, seconds in stages.items())
                      + "; medians of 9 repeats of frame 1, biharmonic)")
    if args.timing:
        return 0
    for label, frames in sequences.items():
        for ratio in ratios:
            for method in methods:
                results = {column: run_sequence(frames, sampler, options, ratio, method)
                           for column, sampler, options in SAMPLER_COLUMNS}
                side_by_side(f"{label}, xi = {ratio:g}, {method}: RMSE mm per frame", SAMPLER_COLUMNS, results)
                dump.append({"sequence": label, "ratio": ratio, "reconstructor": method, "rows": results})
    if args.ablation:  # on every sequence read: a choice the held-out recording contradicts is not made
        for label, frames in sequences.items():
            for ratio in (0.1, 0.2):
                results = {column: run_sequence(frames, sampler, options, ratio, "biharmonic")
                           for column, sampler, options in ABLATION}
                side_by_side(f"ablation, {label}, xi = {ratio:g}, biharmonic (hardness, floor share)",
                             ABLATION, results)
                dump.append({"sequence": f"ablation, {label}", "ratio": ratio, "reconstructor": "biharmonic",
                             "rows": results})
    if args.streaming_tau:
        print("\nknn-streaming on the drive, frames 1-19: samples / N (mean, min, max)")
        for ratio in (0.1, 0.2):
            for name, (mean_, low, high) in streaming_tau(drive, ratio).items():
                print(f"  xi = {ratio:g}  {name:20s} {mean_:.4f}  ({low:.4f} .. {high:.4f})")
    if args.figure:
        figure(drive, args.figure)
    if args.json:
        Path(args.json).write_text(json.dumps(dump, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
