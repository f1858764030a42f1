"""`sparsescan run` (sample, reconstruct, score) and `sparsescan reconstruct` (samples from a file).

The samples file of ``reconstruct`` is an ``.npz`` archive, the layout ``sparsescan unpack -o``
writes:

- ``shape``: int array ``[H, W]``;
- ``indices``: 1-D integer array of flat indices ``row * W + col``, each in ``[0, H*W)``, no repeats;
- ``values``: 1-D float array of the same length, normalised depth in [0, 1], NaN for a no-return.

Other arrays (``rows``, ``cols``, ``codes``, ``sampler``, ...) may be present and are ignored,
except ``sampler``, which is reported.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import click

from .common import (FIGURE_SUFFIXES, ReconstructorRequest, SamplerRequest, check_output_path, check_points_target,
                     echo_json, library_errors, load_samples, load_scene_or_fail, points_record,
                     reconstruction_progress, reconstructor_options, run_reconstruction, sampler_options,
                     sampler_request_options, scene_options, write_points_or_fail, writing)
from .figures import save_heldout_figure, save_run_figure

if TYPE_CHECKING:
    from ..scene import Scene


_POINTS_HELP = ("Also write the reconstruction as a PLY point cloud in the sensor's frame, the measured "
                "points marked (property measured = 1); the scene must come from a point cloud "
                "(a range image or a camera plane, e.g. kitti/000000/range).")
#: Which pixels the field metrics of a held-out run count (a plain run's: the library's).
_FIELD_PIXELS_HELDOUT = "held-out returns only (never given to the reconstructor)"


@click.command
@scene_options
@sampler_options
@reconstructor_options
@click.option("--heldout", "heldout_share", type=float, default=None,
              help="Depth completion of a real scan (a scene in metres): withhold this share of the scan's "
                   "returns, drawn with --seed, reconstruct from the rest and score on the held-out returns "
                   "only. Takes no other sampler option.")
@click.option("--points", type=click.Path(dir_okay=False), default=None, help=_POINTS_HELP)
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Save a figure (PNG): truth | pattern | reconstruction | error map (with --heldout: "
                   "the input and held-out returns, the error on the held-out ones).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def run(scene: str | None, data_dir: str | None, unknown: str, request: SamplerRequest,
        reconstruction: ReconstructorRequest, heldout_share: float | None, points: str | None, output: str | None,
        as_json: bool) -> None:
    """Sample SCENE, reconstruct the dense depth and score it against the truth.

    SCENE is a path, a registry name such as middlebury/2005/Art, or the built-in synthetic scene
    when omitted. PSNR is on the normalised [0, 1] scale and RMSE in the scene's own unit, both
    over the pixels whose truth is known (all pixels under --unknown zero). A scene in metres (a
    LiDAR scan) also gets KITTI depth completion's field metrics -- RMSE and MAE in mm, iRMSE and
    iMAE in 1/km, the accuracies delta < 1.25^k -- over its pixels with a return.
    """
    from ..pipeline import run_frame

    check_output_path(output, FIGURE_SUFFIXES)
    loaded = load_scene_or_fail(scene, data_dir, unknown)
    if points:
        check_points_target(loaded, points)
    if heldout_share is not None:
        refuse_sampling_options_with_heldout(request, reconstruction)
        run_heldout(loaded, request.seed, reconstruction, heldout_share, points, output, as_json)
        return
    options = sampler_request_options(request, request.sampler)
    rng = options.pop("rng")
    with reconstruction_progress(reconstruction) as callback, library_errors():
        result = run_frame(loaded, request.sampler, reconstruction.method, sampler_options=options,
                           reconstructor_options=reconstruction.given, rng=rng, bits=None, callback=callback)
    acq, depth, info, scores = result.acquisition, result.depth, result.info, result.scores
    record = {"scene": loaded.name, "seed": request.seed, **acq.summary(), **info.summary(), **scores}
    if info.options.get("constraint_violation") is not None:
        record["constraint_violation"] = info.options["constraint_violation"]
    record.update(result.field)
    if output:
        with writing(output):
            save_run_figure(loaded, acq, depth, record, output)
        record["figure"] = output
    if points:
        record.update(points_record(write_points_or_fail(points, loaded, depth, result.measured)))
    if as_json:
        echo_json(record)
        return
    click.echo(f"{loaded.name}: {acq.sampler} at xi={acq.ratio_target:g} -> {acq.samples} samples "
               f"({acq.ratio_achieved:.4f} achieved; pilot {acq.pilot_samples}, "
               f"refinement {acq.refined_samples}, no-returns {record['no_returns']})")
    objective = "" if info.objective is None else f", objective {info.objective:.6g}"
    click.echo(f"{reconstruction.method}: PSNR {scores['psnr_db']:.2f} dB, RMSE {scores['rmse']:.4g} {scores['unit']} "
               f"over {scores['pixels_scored']} pixels (unknown={loaded.unknown_policy}); "
               f"{info.wall_s:.3f} s, {info.iterations} iterations{objective}")
    if loaded.unit == "m":
        click.echo(field_line(record))
    if output:
        click.echo(f"figure: {output}")
    if points:
        click.echo(points_line(record))


def refuse_sampling_options_with_heldout(request: SamplerRequest, reconstruction: ReconstructorRequest) -> None:
    """A held-out run measures the scan's own returns: a sampler or --ratio mean nothing there."""
    context = click.get_current_context()
    given = [flag for flag, param in (("--sampler", "sampler_names"),)
             if context.get_parameter_source(param) is not click.core.ParameterSource.DEFAULT]
    if request.ratio is not None:
        given.append("--ratio")
    if request.given:
        given.append("sampler options")
    if reconstruction.progress:
        given.append("--progress")
    if given:
        raise click.UsageError(f"--heldout completes the scan from its own returns; it takes no {', '.join(given)} "
                               "(it takes --seed, --reconstructor and its options, --points, -o, --json)")


def run_heldout(scene: Scene, seed: int, reconstruction: ReconstructorRequest, heldout_share: float,
                points: str | None, output: str | None, as_json: bool) -> None:
    """Depth completion of a real scan, scored on held-out returns (sparsescan.completion)."""
    from ..completion import complete_heldout

    if scene.unit != "m":
        raise click.ClickException(f"--heldout scores a real scan with the field metrics, which need depth in metres; "
                                   f"{scene.name} is in {scene.unit}")
    try:
        result = complete_heldout(scene, reconstructor=reconstruction.method, heldout_share=heldout_share, rng=seed,
                                  **reconstruction.given)
    except (ValueError, TypeError) as exc:
        raise click.ClickException(f"--heldout {heldout_share:g}: {exc}") from None
    depth, heldout = result.pop("depth"), result.pop("heldout")
    returns = result["input_returns"] + result["hidden_returns"] + result["heldout_returns"]
    record = {"seed": seed, **{key: value for key, value in result.items() if key != "pixels_scored"},
              "field_pixels_scored": result["pixels_scored"], "field_scored_on": _FIELD_PIXELS_HELDOUT}
    returned_scene = scene.with_unknown_policy("mask")
    if output:
        with writing(output):
            save_heldout_figure(returned_scene, heldout, depth, record, output)
        record["figure"] = output
    if points:
        record.update(points_record(write_points_or_fail(points, scene, depth, returned_scene.valid & ~heldout)))
    if as_json:
        echo_json(record)
        return
    click.echo(f"{scene.name}: depth completion from {1 - heldout_share:.0%} of the scan's {returns} returns "
               f"({result['input_returns']} input, {result['hidden_returns']} hidden, {result['heldout_returns']} held out, "
               f"seed {seed})")
    click.echo(f"{reconstruction.method}: {result['reconstruct_s']:.3f} s, {result['iterations']} iterations")
    click.echo(field_line(record))
    if output:
        click.echo(f"figure: {output}")
    if points:
        click.echo(points_line(record))


def field_line(record: dict) -> str:
    from ..metrics import ESTIMATE_FLOOR_M

    floor_mm = 1000.0 * ESTIMATE_FLOOR_M
    deltas = ", ".join(f"delta<1.25{'' if power == 1 else f'^{power}'} {100 * record[f'delta{power}']:.1f} %"
                       for power in (1, 2, 3))
    return (f"field metrics over {record['field_pixels_scored']} {record['field_scored_on']}: "
            f"RMSE {record['rmse_mm']:.0f} mm, MAE {record['mae_mm']:.0f} mm, iRMSE {record['irmse_per_km']:.3g} 1/km, "
            f"iMAE {record['imae_per_km']:.3g} 1/km, {deltas}; PSNR {record['psnr_db']:.2f} dB (normalised)"
            + (f"; {record['floored_pixels']} estimates below {floor_mm:g} mm raised to it for the inverse "
               f"metrics and accuracies" if record["floored_pixels"] else ""))


def points_line(record: dict) -> str:
    return (f"points: {record['points']} ({record['points_written']} points in the sensor's frame, "
            f"{record['points_measured']} measured)")


@click.command("reconstruct")
@click.argument("samples", type=click.Path(dir_okay=False, exists=True))
@reconstructor_options
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="Where to write the dense depth: DEPTH.png or DEPTH.npy.")
@click.option("--png-bits", type=click.Choice(["8", "16"]), default="8", show_default=True,
              help="Bit depth of a PNG output (8: the Middlebury scale value / 255).")
@click.option("--scene", "scene_name", default=None,
              help="The scene the samples were taken of (a name or path, as for `run`): its geometry "
                   "turns the reconstruction back into points for --points.")
@click.option("--data-dir", type=click.Path(file_okay=False), default=None,
              help="Data directory of --scene (default: $SPARSESCAN_DATA).")
@click.option("--points", type=click.Path(dir_okay=False), default=None, help=_POINTS_HELP + " Needs --scene.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def reconstruct_command(samples: str, reconstruction: ReconstructorRequest, output: str, png_bits: str,
                        scene_name: str | None, data_dir: str | None, points: str | None, as_json: bool) -> None:
    """Reconstruct dense depth from SAMPLES.npz (shape, indices, values; the layout
    `sparsescan unpack -o` writes) and save it to OUTPUT (.png or .npy)."""
    check_output_path(output, (".png", ".npy"))
    if points and scene_name is None:
        raise click.UsageError("--points needs --scene NAME: a samples file holds no geometry to make points from")
    scene = None
    if scene_name is not None:
        scene = load_scene_or_fail(scene_name, data_dir, "mask")
        if points:
            check_points_target(scene, points)
    acq = load_samples(samples)
    if scene is not None and scene.shape != acq.shape:
        raise click.ClickException(f"{samples} holds samples of a {acq.shape[0]}x{acq.shape[1]} image; --scene "
                                   f"{scene_name} is {scene.shape[0]}x{scene.shape[1]}")
    from ..data.depth_out import write_depth_map

    start = time.perf_counter()
    depth, info = run_reconstruction(acq, reconstruction)
    with library_errors(f"cannot write {output}: "):
        written = write_depth_map(output, depth, png_bits=int(png_bits))
    record = {"samples_file": samples, "height": acq.shape[0], "width": acq.shape[1], "samples": acq.samples,
              "no_returns": int((~acq.returned).sum()), "sampler": acq.sampler, **info.summary(),
              "output": output, "output_format": written, "total_s": time.perf_counter() - start}
    if points and scene is not None:  # --points was refused above without --scene
        record.update(points_record(write_points_or_fail(points, scene, depth, acq.returned_mask)))
    if as_json:
        echo_json(record)
        return
    objective = "" if info.objective is None else f", objective {info.objective:.6g}"
    click.echo(f"{samples}: {acq.samples} samples on {acq.shape[0]}x{acq.shape[1]} "
               f"({record['no_returns']} no-returns) -> {reconstruction.method} in {info.wall_s:.3f} s, "
               f"{info.iterations} iterations{objective}")
    click.echo(f"depth: {output} ({written})")
    if points:
        click.echo(points_line(record))
