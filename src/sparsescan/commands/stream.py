"""`sparsescan stream`: a sequence of frames end to end, each sampled, packed into an ``.ssf`` frame,
unpacked, reconstructed and scored, with each stage's latency against the frame budget 1/fps.

The frame total is what a real system would run per frame: sample (the sampler and the simulated
sensor), pack, unpack and reconstruct. Loading the truth and scoring against it are reported
apart: a scanner has no ground truth to load or compare with. A frame whose total exceeds 1/fps
is a miss; misses are counted and listed, never dropped.

The loop itself is the library's (:func:`sparsescan.pipeline.stream`) and the sequence a typed
source (:func:`sparsescan.data.source.parse_sequence`); this command parses, calls and formats.
"""

from __future__ import annotations

import logging

import click

from .common import (FIGURE_SUFFIXES, check_output_path, echo_json, frame_budget_or_fail, library_errors,
                     open_sequence, reconstructor_options, sampler_options, sampler_request_options,
                     write_points_or_fail, writing)


@click.command(context_settings={"default_map": {"reconstructor_method": "biharmonic"}})
@click.argument("sequence", required=False)
@click.option("--data-dir", type=click.Path(file_okay=False), default=None,
              help="Data directory (default: $SPARSESCAN_DATA).")
@click.option("--unknown", type=click.Choice(["mask", "zero"]), default="mask", show_default=True,
              help="Unknown ground-truth pixels: masked out of the score, or kept as the value 0.")
@sampler_options(ratio_default=0.1)
@reconstructor_options
@click.option("--fps", type=float, default=30.0, show_default=True, help="Frame rate: the budget is 1/fps per frame.")
@click.option("--bits", type=click.IntRange(1, 16), default=8, show_default=True,
              help="Bits per sample in the .ssf frame.")
@click.option("--bar/--no-bar", default=True, show_default=True, help="A progress bar of the frames on stderr.")
@click.option("--json", "as_json", is_flag=True, help="One JSON line per frame, then one summary line.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Save a plot (PNG) of each stage's latency and the PSNR per frame.")
@click.option("--points", type=click.Path(dir_okay=False), default=None,
              help="Write the last frame's reconstruction as a PLY point cloud (scenes with geometry only).")
def stream(sequence, data_dir, unknown, request, reconstruction, fps, bits, bar, as_json, output, points):
    """Stream SEQUENCE frame by frame: sample, pack (.ssf), unpack, reconstruct, score.

    SEQUENCE is a folder of depth maps or point clouds (.png, .pfm, .npy, .bin, .ply, .pcd; taken
    in name order) or any other sequence a scene family reads (a drive folder, the moving
    synthetic scene ...?frames=N&seed=S); the default is the built-in moving scene, 60 frames. Per frame: each stage's
    latency, the frame total (sample + pack + unpack + reconstruct; loading and scoring the truth
    are not part of it), the fps it allows and the PSNR. A frame whose total exceeds 1/fps is a
    miss. The reconstructor defaults to biharmonic here (the real-time one).
    """
    from ..pipeline import stream as run_stream
    from ..pipeline import summarise

    budget = frame_budget_or_fail(fps)
    check_output_path(output, FIGURE_SUFFIXES)
    check_output_path(points, (".ply",), option="--points")
    options = sampler_request_options(request, request.sampler)  # every option checked before the first frame
    rng = options.pop("rng")
    count, scenes = open_sequence(sequence, data_dir, unknown)
    records = []
    last = None
    progress = None
    if bar:
        from tqdm import tqdm

        progress = tqdm(total=count, desc="stream", unit="frame", leave=False)
    try:
        with library_errors():
            for result in run_stream(scenes, request.sampler, reconstruction.method, sampler_options=options,
                                     reconstructor_options=reconstruction.given, rng=rng, bits=bits):
                record = result.record()
                record["miss"] = result.misses(budget)
                records.append(record)
                last = result
                if as_json:
                    echo_json(record)
                if progress is not None:
                    # the postfix first: update() redraws the bar, so a postfix set after it shows one frame late
                    progress.set_postfix(total_ms=f"{1e3 * record['total_s']:.1f}",
                                         misses=sum(r["miss"] for r in records), refresh=False)
                    progress.update(1)
    finally:
        if progress is not None:
            progress.close()
    summary = {**summarise(records, fps=fps), "sampler": request.sampler, "ratio": request.ratio,
               "reconstructor": reconstruction.method}
    if points and last is not None:
        summary["points"] = write_points_or_fail(points, last.scene, last.depth, last.measured).points
        summary["points_file"] = points
    if output:
        with writing(output):
            save_stream_plot(records, budget, output, title=f"{request.sampler} xi={request.ratio:g}, "
                                                           f"{reconstruction.method}")
        summary["figure"] = output
    if as_json:
        echo_json(summary)
        return
    _echo_table(records, summary, budget)


def _echo_table(records: list, summary: dict, budget: float) -> None:
    from ..pipeline import STAGES

    click.echo(f"{'frame':>5}{'samples':>8}" + "".join(f"{stage + ' ms':>15}" for stage in STAGES)
               + f"{'total ms':>10}{'fps':>8}{'PSNR dB':>9}")
    for r in records:
        click.echo(f"{r['frame']:>5}{r['samples']:>8}" + "".join(f"{1e3 * r[stage + '_s']:>15.2f}" for stage in STAGES)
                   + f"{1e3 * r['total_s']:>10.2f}{r['fps']:>8.1f}{r['psnr_db']:>9.2f}"
                   + ("  MISS" if r["miss"] else ""))
    medians = "".join(f"{1e3 * summary[f'median_{stage}_s']:>15.2f}" for stage in STAGES)
    click.echo(f"{'median':>13}{medians}{1e3 * summary['median_total_s']:>10.2f}")
    click.echo(f"{summary['frames']} frames of {summary['sampler']} at xi={summary['ratio']:g} with "
               f"{summary['reconstructor']}: {summary['achieved_fps']:.1f} fps achieved "
               f"(budget {1e3 * budget:.2f} ms = {summary['fps_target']:g} fps), mean PSNR "
               f"{summary['mean_psnr_db']:.2f} dB, {summary['misses']} miss(es)"
               + (f": frames {', '.join(map(str, summary['missed_frames']))}" if summary["misses"] else ""))
    if "points" in summary:
        click.echo(f"points: {summary['points']} written to {summary['points_file']}")
    if "figure" in summary:
        click.echo(f"figure: {summary['figure']}")


def save_stream_plot(records: list, budget: float, path, *, title: str) -> None:
    import matplotlib

    from ..pipeline import STAGES

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    frames = np.array([r["frame"] for r in records])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    base = np.zeros(frames.size)
    for stage in STAGES:
        latency = 1e3 * np.array([r[f"{stage}_s"] for r in records])
        top.bar(frames, latency, bottom=base, label=stage, width=0.85)
        base += latency
    top.axhline(1e3 * budget, color="k", linestyle="--", linewidth=1, label=f"budget {1e3 * budget:.1f} ms")
    missed = np.array([r["miss"] for r in records])
    if missed.any():
        top.scatter(frames[missed], base[missed] * 1.03, marker="v", color="red", zorder=3, label="miss")
    top.set_ylabel("latency (ms)")
    top.set_title(f"{title}: latency per stage")
    top.legend(loc="upper right", fontsize=8, ncol=3)
    bottom.plot(frames, [r["psnr_db"] for r in records], marker=".", color="tab:purple")
    bottom.set_ylabel("PSNR (dB)")
    bottom.set_xlabel("frame")
    from ..files import written_output

    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=110)
    plt.close(fig)
