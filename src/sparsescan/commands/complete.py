"""`sparsescan complete`: KITTI depth completion of one sparse depth PNG, scored as the devkit does."""

from __future__ import annotations

import dataclasses
import time

import click
import numpy as np

from .common import ReconstructorRequest, check_output_path, echo_json, reconstructor_options

_METRICS = ("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "delta1", "delta2", "delta3")


def _metrics_line(record: dict) -> str:
    return (f"RMSE {record['rmse_mm']:.0f} mm, MAE {record['mae_mm']:.0f} mm, iRMSE {record['irmse_per_km']:.3g} 1/km, "
            f"iMAE {record['imae_per_km']:.3g} 1/km, delta<1.25 {100 * record['delta1']:.1f} %")


@click.command("complete")
@click.argument("sparse", type=click.Path(dir_okay=False, exists=True))
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="Where to write the dense depth, as a KITTI depth PNG (uint16, metres = value / 256).")
@reconstructor_options
@click.option("--truth", type=click.Path(dir_okay=False, exists=True), default=None,
              help="The ground-truth depth PNG: score the result as KITTI's devkit does.")
@click.option("--image", type=click.Path(dir_okay=False, exists=True), default=None,
              help="The colour view (8-bit RGB PNG of the same size), for methods that use one.")
@click.option("--visibility/--no-visibility", default=True, show_default=True,
              help="Drop the returns hidden behind a nearer surface in the camera's view before completing.")
@click.option("--above-top", type=click.Choice(("extend", "method")), default="extend", show_default=True,
              help="Above each column's topmost return: extend its depth up to the top edge, or leave it to the method.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def complete(sparse: str, output: str, reconstruction: ReconstructorRequest, truth: str | None, image: str | None,
             visibility: bool, above_top: str, as_json: bool) -> None:
    """Complete SPARSE (a KITTI depth PNG: uint16, metres = value / 256, 0 = no return) with the
    chosen reconstructor and write the dense map to OUTPUT in the same format.

    With --truth, the result is scored on every ground-truth pixel after the devkit's hole
    filling (a method that leaves pixels empty gets the devkit's fill there: the nearer of each
    gap's two ends in its row), and,
    beside it, on the ground-truth pixels the result has a value at (unfilled).
    """
    from ..completion import finish_scan, prepare_scan, sparse_depth_scene
    from ..data.errors import DataError
    from ..data.kitti_depth_png import read_color_png, read_depth_png_m, write_depth_png
    from ..metrics import devkit_score
    from .common import run_reconstruction

    check_output_path(output, (".png",))
    start = time.perf_counter()
    try:
        sparse_m = read_depth_png_m(sparse, what="sparse depth")
        truth_m = read_depth_png_m(truth, what="ground truth") if truth else None
        color = read_color_png(image, shape=sparse_m.shape) if image else None
    except DataError as exc:
        raise click.ClickException(str(exc)) from None
    if truth_m is not None and not np.isfinite(truth_m).any():
        raise click.BadParameter(f"{truth} has no ground-truth pixel (every value is 0): nothing to score on",
                                 param_hint="--truth")
    if truth_m is not None and truth_m.shape != sparse_m.shape:
        raise click.BadParameter(f"the ground truth is {truth_m.shape[1]}x{truth_m.shape[0]}; SPARSE is "
                                 f"{sparse_m.shape[1]}x{sparse_m.shape[0]}", param_hint="--truth")
    try:
        scan = prepare_scan(sparse_depth_scene(sparse_m, color=color, name=sparse), visibility=visibility)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="SPARSE") from None
    scene = scan.scene
    given = scan.options_for(reconstruction.method, reconstruction.given)
    depth, info = run_reconstruction(scan.acquisition, dataclasses.replace(reconstruction, given=given))
    dense_m = scene.to_original(finish_scan(depth, scan, above_top=above_top))
    try:
        written = write_depth_png(output, dense_m)
    except (OSError, ValueError) as exc:  # ValueError: a link or device put at OUTPUT meanwhile (sparsescan.files)
        raise click.ClickException(f"cannot write {output}: {exc}") from None
    record: dict = {"sparse": sparse, "height": scene.shape[0], "width": scene.shape[1],
                    "returns": int(scene.valid.sum()) + scan.hidden_returns, "hidden_returns": scan.hidden_returns,
                    "fill_share": float(np.isfinite(sparse_m).mean()), "visibility": visibility,
                    "above_top": above_top, **info.summary(), "output": output}
    if truth_m is not None:
        try:
            # The devkit scores the file, so the result is scored as written (1/256 m steps).
            score = devkit_score(read_depth_png_m(written, what="result"), truth_m)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--truth") from None
        record["metrics"] = {key: score[key] for key in (*_METRICS, "pixels_scored", "density")}
        record["metrics_unfilled"] = score["unfilled"]
    record["total_s"] = time.perf_counter() - start
    if as_json:
        echo_json(record)
        return
    click.echo(f"{sparse}: {record['returns']} returns on {scene.shape[1]}x{scene.shape[0]} "
               f"({100 * record['fill_share']:.2f} %), {scan.hidden_returns} hidden -> {info.method} in "
               f"{info.wall_s:.3f} s; {output}")
    if truth_m is not None:
        metrics = record["metrics"]
        click.echo(f"devkit (holes filled), {metrics['pixels_scored']} ground-truth pixels: {_metrics_line(metrics)}")
        unfilled = record["metrics_unfilled"]
        if unfilled is not None:
            click.echo(f"unfilled, {unfilled['pixels_scored']} pixels with a value "
                       f"({100 * metrics['density']:.1f} % dense): {_metrics_line(unfilled)}")
