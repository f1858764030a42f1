"""`sparsescan pack`, `sparsescan unpack` and `sparsescan timing`: the LiDAR system model."""

from __future__ import annotations

import dataclasses
import json

from typing import Any

import click
import numpy as np
import numpy.typing as npt

from ..files import write_output_bytes, written_output
from ..sampling.registry import SAMPLERS
from .common import (SamplerRequest, check_output_path, echo_json, frame_budget_or_fail, library_errors,
                     load_scene_or_fail, open_sequence, refuse_options_no_sampler_takes, sample_from_request,
                     sampler_options, sampler_request_options, scene_options, writing)

ORDER_CHOICES = ("stage-serpentine", "stage-raster", "as-measured", "streaming")


@click.command
@scene_options
@sampler_options
@click.option("--bits", type=int, default=8, show_default=True, help="Bits per stored sample n (1-16).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="The frame file (.ssf).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def pack(scene: str | None, data_dir: str | None, unknown: str, request: SamplerRequest, bits: int, output: str,
         as_json: bool) -> None:
    """Sample SCENE and write the frame to OUTPUT, an .ssf file: a 32-byte header, the sampler's
    parameters as JSON, the pattern bits, the n-bit code of every sample, and a CRC-32.

    The payload is exactly the memory the paper counts, G(xi, n, S) bits rounded up to whole bytes.
    The documentation site's page "The frame container (.ssf)" gives the layout byte by byte."""
    from ..container import check_frame_bits, pack_frame

    try:
        check_frame_bits(bits)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--bits") from None
    check_output_path(output, (".ssf",))
    loaded = load_scene_or_fail(scene, data_dir, unknown)
    acq = sample_from_request(loaded, request)
    try:
        data = pack_frame(acq, bits=bits)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None
    with writing(output):
        write_output_bytes(output, data)
    g = acq.memory_bits(bits)
    record = {"scene": loaded.name, "sampler": acq.sampler, "samples": acq.samples, "bits": bits,
              "pattern_kind": acq.pattern_kind, "pattern_bits": acq.pattern_bits, "memory_bits": g,
              "payload_bytes": (g + 7) // 8, "frame_bytes": len(data), "output": output}
    if as_json:
        echo_json(record)
        return
    click.echo(f"{output}: {len(data)} bytes = header + {(g + 7) // 8} payload bytes "
               f"(G = {acq.samples} x {bits} + {acq.pattern_bits} pattern bits = {g} bits) + CRC-32")


@click.command
@click.argument("frame", type=click.Path(dir_okay=False, exists=True))
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Write the samples to an .npz (indices, rows, cols, values, codes, ...).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def unpack(frame: str, output: str | None, as_json: bool) -> None:
    """Decode FRAME (.ssf); check it and optionally save its samples to OUTPUT (.npz)."""
    from ..container import FrameFormatError, read_frame

    check_output_path(output, (".npz",))
    try:
        decoded = read_frame(frame)
    except FrameFormatError as exc:
        raise click.ClickException(f"{frame}: {exc}") from None
    except OSError as exc:
        raise click.ClickException(f"cannot read {frame}: {exc}") from None
    if output:
        rows, cols = np.divmod(decoded.indices, decoded.shape[1])
        arrays: dict[str, npt.ArrayLike] = {
                  "indices": decoded.indices, "rows": rows, "cols": cols, "values": decoded.values,
                  "codes": decoded.codes, "shape": np.asarray(decoded.shape, dtype=np.int64),
                  "bits": np.int64(decoded.bits), "pilot_count": np.int64(decoded.pilot_count),
                  "sampler": np.str_(decoded.sampler), "pattern_kind": np.str_(decoded.pattern_kind),
                  "params_json": np.str_(json.dumps(decoded.params, sort_keys=True))}
        if decoded.pattern_code is not None:
            arrays["pattern_code"] = decoded.pattern_code
        with writing(output):
            with written_output(output) as scratch, open(scratch, "wb") as handle:
                # mypy also matches **arrays against savez's allow_pickle: bool; every key is an array's name
                np.savez(handle, **arrays)  # type: ignore[arg-type]
    record = {"frame": frame, "height": decoded.shape[0], "width": decoded.shape[1],
              "sampler": decoded.sampler, "ratio_target": decoded.ratio_target,
              "params": decoded.params, "pattern_kind": decoded.pattern_kind,
              "pattern_bits": decoded.pattern_bits, "samples": decoded.samples, "bits": decoded.bits,
              "no_returns": int(np.isnan(decoded.values).sum()), "payload_bits": decoded.payload_bits,
              "output": output}
    if as_json:
        echo_json(record)
        return
    click.echo(f"{frame}: {decoded.sampler} {decoded.shape[0]}x{decoded.shape[1]}, {decoded.samples} samples "
               f"of {decoded.bits} bits ({record['no_returns']} no-returns), pattern "
               f"{decoded.pattern_kind!r} of {decoded.pattern_bits} bits; CRC ok")
    if output:
        click.echo(f"samples: {output}")


@click.command
@scene_options
@sampler_options(multiple=True, ratio_default=0.1)
@click.option("--fps", type=float, default=30.0, show_default=True, help="Frame rate: the budget is T = 1/fps.")
@click.option("--order", type=click.Choice(ORDER_CHOICES), default="stage-serpentine", show_default=True,
              help="Scan order: stage by stage, raster or serpentine inside a stage, or as measured.")
@click.option("--point-to-point", is_flag=True,
              help="Stop and settle at every target (no measuring on the fly along a row).")
@click.option("--fov", default=None, help="Field of view HxV in degrees (default 60x45).")
@click.option("--settle-us", type=float, default=None, help="Settle time after a point-to-point move, in us (default 10).")
@click.option("--depth-range", default=None, help="NEAR,FAR in metres that normalised depth 0..1 maps to (default 0.5,100).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def timing(scene, data_dir, unknown, request, fps, order, point_to_point, fov, settle_us, depth_range, as_json):
    """Frame-time bounds (eq. 9-11) of each sampler on SCENE and whether they fit T = 1/fps (eq. 12).

    Default samplers: grid, random, oracle, knn, twostage. An option goes to each chosen sampler
    that takes it. With a temporal sampler (temporal, temporal-knn) SCENE is a sequence, as
    `stream` takes it: every sampler is timed on its second frame, and a temporal sampler is handed
    its first frame as `stream` hands it on (sampled by the same sampler, which falls back to k-NN
    there, packed at 8 bits, reconstructed by biharmonic), the layout's tables built (as in a
    long sequence)."""
    from ..timing import DEMONSTRATION_SAMPLERS, FIT_PARAMETERS, frame_timing, max_fps, scanner_change_to_fit

    budget = frame_budget_or_fail(fps)
    scanner = _scanner_from_options(point_to_point, fov, settle_us, depth_range)
    explicit = bool(request.samplers)
    if not explicit:
        request = dataclasses.replace(request, samplers=DEMONSTRATION_SAMPLERS)
    refuse_options_no_sampler_takes(request)
    temporal = [name for name in request.samplers if SAMPLERS[name].uses_previous]
    loaded, first_frame = _second_frame(scene, data_dir, unknown) if temporal else (None, None)
    if loaded is None:  # no temporal sampler, or a still scene: (None, None) together
        loaded = load_scene_or_fail(scene, data_dir, unknown)
    ratio = request.ratio
    rows, skipped = [], []
    for name in request.samplers:
        try:
            if name in temporal and first_frame is not None:
                acq = _temporal_acquisition(first_frame, loaded, request, name)
            else:
                acq = sample_from_request(loaded, request, name, strict=False)
                # A sampler that reads the previous frame only where it has one (knn-streaming's
                # carried tau) times a still scene as it is; one that plans from it would time
                # only its k-NN fallback, which is not the sampler.
                if name in temporal and acq.info.get("fallback"):
                    raise click.BadParameter(f"a temporal sampler needs a sequence: {name!r} plans from the previous "
                                             f"frame and on the still scene {scene!r} would time only its k-NN "
                                             f"fallback ({acq.info['fallback']})", param_hint="SCENE")
        except ImportError as exc:  # a sampler whose module this install lacks
            if explicit:
                raise click.ClickException(f"sampler {name!r} is not available: {exc}") from None
            skipped.append(name)
            continue
        result = frame_timing(acq, scanner, order=order)
        # Where the frame does not certainly fit, solve the model for the fast mirror that would.
        changes = [] if result.fits(budget) else [
            scanner_change_to_fit(acq, budget, scanner, order=order, parameter=parameter)
            for parameter in FIT_PARAMETERS]
        rows.append((name, acq, result, changes))
    if as_json:
        echo_json({"scene": loaded.name, "height": loaded.shape[0], "width": loaded.shape[1],
                   "sequence_frame": None if first_frame is None else 1,
                   "ratio": ratio, "fps": fps, "budget_s": budget, "order": order,
                   "scanner": _scanner_record(scanner), "skipped": skipped,
                   "samplers": [{"sampler": name, "samples": acq.samples, "verdict": result.verdict(budget),
                                 "fallback": acq.info.get("fallback") if name in temporal else None,
                                 "max_fps_sequential": max_fps(result),
                                 "max_fps_pipelined": max_fps(result, execution="pipelined"),
                                 "to_fit": [change.as_dict() for change in changes],
                                 **result.as_dict()} for name, acq, result, changes in rows]})
        return
    click.echo(f"{loaded.name} {loaded.shape[0]}x{loaded.shape[1]}, xi={ratio:g}, order {order}, "
               f"budget T = 1/{fps:g} = {1e3 * budget:.2f} ms")
    if first_frame is not None:
        click.echo("the sequence's frame 1, the temporal samplers' previous frame its frame 0 as stream hands it on")
    click.echo(f"{'sampler':<14}{'samples':>8}{'t_pos ms':>10}{'t_scan ms':>11}{'lower ms':>10}"
               f"{'upper ms':>10}{'travel deg':>12}{'max fps':>9}  {'bottleneck':<11}verdict")
    for name, acq, result, _ in rows:
        click.echo(f"{name:<14}{acq.samples:>8}{1e3 * result.t_pos_s:>10.2f}{1e3 * result.t_scan_s:>11.2f}"
                   f"{1e3 * result.lower_s:>10.2f}{1e3 * result.upper_s:>10.2f}"
                   f"{result.total_travel_deg:>12.0f}{max_fps(result):>9.1f}  {result.bottleneck:<11}"
                   f"{result.verdict(budget)}")
    for name, acq, _, _ in rows:
        if name in temporal and acq.info.get("fallback"):
            click.echo(f"{name} fell back to k-NN ({acq.info['fallback']}): nothing to bring forward")
    for name, _, _, changes in rows:
        if changes:
            click.echo(f"to fit {name} (sequential): " + "; or ".join(change.describe() for change in changes))
    if skipped:
        click.echo(f"skipped (not available in this install): {', '.join(skipped)}")
    click.echo("lower = pipelined (eq. 9-b), upper = sequential (eq. 9-c); t_pos is measured on this "
               "machine; eq. 12: lower >= sum of t_pos.")


def _second_frame(sequence, data_dir, unknown):
    """The sequence's frame 1 and its frame 0 (the scene a temporal sampler is timed on, and the
    frame it brings forward); (None, None) where ``sequence`` is no sequence (a still scene)."""
    try:
        _, frames = open_sequence(sequence, data_dir, unknown)
    except click.BadParameter:
        return None, None
    first = next(frames)
    with library_errors():
        second = next(frames, None)
    if second is None:
        raise click.BadParameter("a temporal sampler is timed on a sequence's second frame, with the first as its "
                                 "previous frame; this sequence has one frame", param_hint="SCENE")
    return second, first


def _temporal_acquisition(first, second, request, name):
    """The temporal sampler's frame 1 with frame 0 handed on as the frame loop hands it. Frame 1 is
    sampled twice and the second timed: the first builds the layout's tables, which a sequence
    builds once, and its t_pos would be theirs."""
    from ..pipeline import run_frame

    options = sampler_request_options(request, name, strict=False)
    rng = options.pop("rng")
    with library_errors():
        previous = run_frame(first, name, "biharmonic", sampler_options=options, rng=rng, scored=False).previous()
        runs = [run_frame(second, name, "biharmonic", sampler_options=options, rng=rng, previous=previous,
                          scored=False, index=1, bits=None) for _ in range(2)]
    return runs[-1].acquisition


def _scanner_from_options(point_to_point, fov, settle_us, depth_range):
    from ..timing import ScannerModel

    options: dict[str, Any] = {"fire_on_the_fly": not point_to_point}  # ScannerModel's keywords
    try:
        if fov is not None:
            options["fov_deg"] = _pair(fov, "x", "--fov", "HxV such as 60x45")
        if depth_range is not None:
            options["depth_range_m"] = _pair(depth_range, ",", "--depth-range", "NEAR,FAR such as 0.5,100")
        if settle_us is not None:
            options["settle_s"] = settle_us * 1e-6
        return ScannerModel(**options)
    except (ValueError, TypeError) as exc:
        raise click.BadParameter(str(exc)) from None


def _pair(text, separator, hint, example):
    try:
        first, second = (float(v) for v in text.lower().split(separator))
    except ValueError:
        raise click.BadParameter(f"expected {example}; got {text!r}", param_hint=hint) from None
    return first, second


def _scanner_record(scanner) -> dict:
    from dataclasses import asdict

    return {key: (list(value) if isinstance(value, tuple) else value) for key, value in asdict(scanner).items()}
