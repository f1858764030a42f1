"""`sparsescan stream`: a sequence of frames end to end, each sampled, packed into an ``.ssf`` frame,
unpacked, reconstructed and scored, with each stage's latency against the frame budget 1/fps.

The frame total is what a real system would run per frame: sample (the sampler and the simulated
sensor), pack, unpack and reconstruct. Loading the truth and scoring against it are reported
apart: a scanner has no ground truth to load or compare with. A frame whose total exceeds 1/fps
is a miss; misses are counted and listed, never dropped.
"""

from __future__ import annotations

import logging
import math
import statistics
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import parse_qs

import click

from ..limits import MAX_FRAMES  # the most frames a sequence may have, checked before any frame is made
from .common import (FIGURE_SUFFIXES, check_output_path, echo_json, load_scene_or_fail, reconstructor_options,
                     run_reconstruction, sample_from_request, sampler_request_options)
from .common import frame_budget_or_fail, sampler_options

logger = logging.getLogger(__name__)

#: The built-in moving scene, and the synthetic names that are sequences (they take frame=).
DEFAULT_SEQUENCE = "synthetic/planes-moving?frames=60&seed=0"
_SEQUENCE_PREFIXES = ("synthetic/planes-moving",)
#: Depth-map and point-cloud files a folder sequence takes, in name order (a point cloud becomes
#: a range image with its geometry, so --points can write it back as points).
_FRAME_SUFFIXES = (".png", ".pfm", ".npy", ".bin", ".ply", ".pcd")
#: The stages of a frame's total, in pipeline order.
STAGES = ("sample", "pack", "unpack", "reconstruct")


def sequence_frames(source: str | None, data_dir, unknown) -> tuple[int, Iterator]:
    """The number of frames of ``source`` and an iterator over its scenes (loaded lazily)."""
    source = DEFAULT_SEQUENCE if source is None else source
    lowered = source.strip().lower()
    if lowered.startswith(_SEQUENCE_PREFIXES):
        query = source.partition("?")[2]
        options = parse_qs(query, keep_blank_values=True)
        if "frame" in options:
            raise click.BadParameter("a sequence name takes frames=, not frame=: every frame is streamed",
                                     param_hint="SEQUENCE")
        text = options.get("frames", ["60"])[-1]
        try:
            count = int(text)
        except ValueError:
            raise click.BadParameter(f"frames must be an integer; got {text!r}", param_hint="SEQUENCE") from None
        if not 1 <= count <= MAX_FRAMES:
            raise click.BadParameter(f"frames must be in [1, {MAX_FRAMES}]; got {count}", param_hint="SEQUENCE")
        joiner = "&" if query else "?"
        names = [f"{source}{joiner}frame={k}" for k in range(count)]
        # The first frame is made now so that a bad option fails before the stream starts.
        first = load_scene_or_fail(names[0], data_dir, unknown)
        return count, _lazy(first, names[1:], data_dir, unknown)
    folder = Path(source)
    if not folder.is_dir():
        raise click.BadParameter(f"{source!r} is neither a folder of depth maps nor a sequence name "
                                 f"({', '.join(_SEQUENCE_PREFIXES)}?frames=N&seed=S)", param_hint="SEQUENCE")
    files = list_frame_files(folder)
    if not files:
        raise click.BadParameter(f"folder {source!r} holds no depth map ({', '.join(_FRAME_SUFFIXES)})",
                                 param_hint="SEQUENCE")
    if len(files) > MAX_FRAMES:
        raise click.BadParameter(f"folder {source!r} holds {len(files)} frames; at most {MAX_FRAMES}",
                                 param_hint="SEQUENCE")
    first = load_scene_or_fail(str(files[0]), data_dir, unknown)
    return len(files), _lazy(first, [str(path) for path in files[1:]], data_dir, unknown)


def list_frame_files(folder: Path) -> list[Path]:
    """The depth maps of a folder sequence in name order (:func:`sparsescan.files.folder_entries`);
    each entry skipped as no regular file (a pipe, a device, a link loop, ...) is one warning line
    naming it and why; files of another extension are listed at -v."""
    from ..files import FileRefusedError, folder_entries, shown

    try:
        listing = folder_entries(folder, suffixes=_FRAME_SUFFIXES, what="sequence folder", max_entries=4 * MAX_FRAMES)
    except FileRefusedError as exc:
        raise click.BadParameter(str(exc), param_hint="SEQUENCE") from None
    for path, reason in listing.skipped:
        logger.warning("%s: skipped %s: %s", shown(folder), shown(path.name), reason)
    if listing.others:
        logger.info("%s: skipped %d file(s) of another extension than %s", shown(folder), len(listing.others),
                    ", ".join(_FRAME_SUFFIXES))
    return list(listing.files)


def _lazy(first, names, data_dir, unknown) -> Iterator:
    yield first
    for name in names:
        yield load_scene_or_fail(name, data_dir, unknown)


def run_frame(scene, request, reconstruction, *, bits: int) -> tuple[dict, object, object]:
    """One frame through the pipeline; returns its record, the decoded acquisition and the depth."""
    from ..container import pack_frame, unpack_frame
    from ..metrics import score

    latency = {}
    start = time.perf_counter()
    acquisition = sample_from_request(scene, request)
    latency["sample"] = time.perf_counter() - start
    start = time.perf_counter()
    try:
        frame_bytes = pack_frame(acquisition, bits=bits)
    except (ValueError, TypeError) as exc:
        raise click.ClickException(f"pack: {exc}") from None
    latency["pack"] = time.perf_counter() - start
    start = time.perf_counter()
    decoded = unpack_frame(frame_bytes).to_acquisition()
    latency["unpack"] = time.perf_counter() - start
    start = time.perf_counter()
    depth, info = run_reconstruction(decoded, reconstruction)
    latency["reconstruct"] = time.perf_counter() - start
    start = time.perf_counter()
    scores = score(depth, scene)
    score_s = time.perf_counter() - start
    total = sum(latency.values())
    record = {"kind": "frame", "scene": scene.name, "samples": acquisition.samples,
              "frame_bytes": len(frame_bytes), **{f"{stage}_s": latency[stage] for stage in STAGES},
              "total_s": total, "fps": math.inf if total <= 0 else 1.0 / total,
              "psnr_db": scores["psnr_db"], "rmse": scores["rmse"], "unit": scores["unit"], "score_s": score_s,
              "reconstructor": info.method}
    return record, decoded, depth


@click.command(short_help="Run a sequence frame by frame: sample, pack, unpack, reconstruct, score.", context_settings={"default_map": {"reconstructor_method": "biharmonic"}})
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
    in name order) or a moving synthetic scene such as synthetic/planes-moving?frames=60&seed=0
    (the default). Per frame: each stage's
    latency, the frame total (sample + pack + unpack + reconstruct; loading and scoring the truth
    are not part of it), the fps it allows and the PSNR. A frame whose total exceeds 1/fps is a
    miss. The reconstructor defaults to biharmonic here (the real-time one).
    """
    budget = frame_budget_or_fail(fps)
    check_output_path(output, FIGURE_SUFFIXES)
    check_output_path(points, (".ply",), option="--points")
    sampler_request_options(request, request.sampler)  # every option checked before the first frame
    count, scenes = sequence_frames(sequence, data_dir, unknown)
    records = []
    last = None
    progress = None
    if bar:
        from tqdm import tqdm

        progress = tqdm(total=count, desc="stream", unit="frame", leave=False)
    try:
        for number, scene in enumerate(scenes):
            record, decoded, depth = run_frame(scene, request, reconstruction, bits=bits)
            record["frame"] = number
            record["miss"] = record["total_s"] > budget
            records.append(record)
            last = (scene, decoded, depth)
            if as_json:
                echo_json(record)
            if progress is not None:
                progress.update(1)
                progress.set_postfix(total_ms=f"{1e3 * record['total_s']:.1f}",
                                     misses=sum(r["miss"] for r in records), refresh=False)
    finally:
        if progress is not None:
            progress.close()
    summary = summarise(records, fps=fps, sampler=request.sampler, ratio=request.ratio,
                        reconstructor=reconstruction.method)
    if points and last is not None:
        summary["points"] = _write_points(points, *last)
        summary["points_file"] = points
    if output:
        try:
            save_stream_plot(records, budget, output, title=f"{request.sampler} xi={request.ratio:g}, "
                                                           f"{reconstruction.method}")
        except OSError as exc:
            raise click.ClickException(f"cannot write {output}: {exc}") from None
        summary["figure"] = output
    if as_json:
        echo_json(summary)
        return
    _echo_table(records, summary, budget)


def summarise(records: list, *, fps: float, sampler: str, ratio, reconstructor: str) -> dict:
    """Medians of each stage and of the total, achieved fps over the stream, misses, mean PSNR."""
    totals = [r["total_s"] for r in records]
    elapsed = sum(totals)
    misses = [r["frame"] for r in records if r["miss"]]
    return {"kind": "summary", "frames": len(records), "sampler": sampler, "ratio": ratio,
            "reconstructor": reconstructor, "fps_target": fps, "budget_s": 1.0 / fps,
            **{f"median_{stage}_s": statistics.median(r[f"{stage}_s"] for r in records) for stage in STAGES},
            "median_total_s": statistics.median(totals), "max_total_s": max(totals),
            "achieved_fps": math.inf if elapsed <= 0 else len(records) / elapsed,
            "misses": len(misses), "missed_frames": misses,
            "mean_psnr_db": statistics.fmean(r["psnr_db"] for r in records)}


def _write_points(path, scene, decoded, depth) -> int:
    import numpy as np

    from ..data import write_scene_points

    measured = decoded.mask & np.isfinite(decoded.sparse_image())
    try:
        return write_scene_points(path, scene, depth, measured=measured)
    except (ValueError, TypeError) as exc:
        raise click.ClickException(f"--points: {exc}") from None
    except OSError as exc:
        raise click.ClickException(f"cannot write {path}: {exc}") from None


def _echo_table(records: list, summary: dict, budget: float) -> None:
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
