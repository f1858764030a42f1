"""`sparsescan sample` and `sparsescan budget`."""

from __future__ import annotations

import click

from ..sampling.registry import SAMPLERS

from .common import (FIGURE_SUFFIXES, SamplerRequest, check_output_path, echo_json, load_scene_or_fail,
                     sample_from_request, sampler_options, scene_options, writing)
from .figures import save_pattern_figure


@click.command
@scene_options
@sampler_options
@click.option("--bits", type=int, default=8, show_default=True, help="Bits per sample n for the memory figure.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Save a figure (PNG).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def sample(scene: str | None, data_dir: str | None, unknown: str, request: SamplerRequest, bits: int,
           output: str | None, as_json: bool) -> None:
    """Sample SCENE (a path, a registry name such as middlebury/2006/Aloe, or the built-in
    synthetic scene when omitted) and report the acquisition."""
    from ..budget import check_bits

    try:
        check_bits(bits)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--bits") from None
    check_output_path(output, FIGURE_SUFFIXES)
    loaded = load_scene_or_fail(scene, data_dir, unknown)
    acq = sample_from_request(loaded, request)
    record = {"scene": loaded.name, "unknown_policy": loaded.unknown_policy, **acq.summary(bits)}
    if output:
        with writing(output):
            save_pattern_figure(loaded, acq, output)
        record["figure"] = output
    if as_json:
        echo_json(record)
        return
    click.echo(f"{loaded.name}: {acq.sampler} at xi={acq.ratio_target:g} -> {acq.samples} samples "
               f"({acq.ratio_achieved:.4f} achieved; pilot {acq.pilot_samples}, refinement {acq.refined_samples})")
    click.echo(f"memory: {acq.memory_bits(bits)} bits ({bits} bits/sample + {acq.pattern_bits} pattern bits); "
               f"t_pos = {1e3 * acq.t_pos_s:.3f} ms")
    if output:
        click.echo(f"figure: {output}")


#: The rows of Table IV, in the paper's order.
TABLE_IV_SAMPLERS = ("grid", "oracle", "twostage", "knn")


@click.command
@click.option("--chi", default="0.05,0.10,0.15,0.20,0.25", show_default=True,
              help="Comma-separated target compression ratios chi = C / (n N).")
@click.option("--bits", type=int, default=8, show_default=True, help="Bits per sample n.")
@click.option("--alpha", type=float, default=0.5, show_default=True,
              help="Pilot share of the k-NN sampler: at least 1/(1+k), as the sampler requires (eq. 29).")
@click.option("--k", "k", type=click.Choice(["4", "8"]), default="4", show_default=True,
              help="The k-NN sampler's k, which bounds alpha (eq. 29).")
@click.option("--size", default=None, help="Image size HxW: also print the memory in bits.")
@click.option("--sampler", "samplers", type=click.Choice(tuple(SAMPLERS)), multiple=True,
              help="Sampler(s) to show; repeat the option. Default: Table IV's grid, oracle, twostage, knn.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def budget(chi: str, bits: int, alpha: float, k: str, size: str | None, samplers: tuple[str, ...],
           as_json: bool) -> None:
    """The largest sampling ratio xi each sampler affords at each chi (Table IV)."""
    from ..budget import budget as method_budget, format_percent
    from ..limits import check_image_size

    items = chi.split(",")
    if not chi.replace(",", "").strip():
        raise click.BadParameter("give at least one compression ratio, such as 0.1 or 0.05,0.25",
                                 param_hint="--chi")
    empty = [str(number) for number, item in enumerate(items, 1) if not item.strip()]
    if empty:
        raise click.BadParameter(f"item {', '.join(empty)} of {len(items)} is empty; give comma-separated numbers "
                                 "such as 0.05,0.25", param_hint="--chi")
    try:
        chis = [float(c) for c in items]
    except ValueError:
        raise click.BadParameter(f"expected comma-separated numbers; got {chi!r}", param_hint="--chi") from None
    pixels = None
    if size is not None:
        try:
            height, width = (int(v) for v in size.lower().split("x"))
        except ValueError:
            raise click.BadParameter(f"expected HxW such as 370x463; got {size!r}", param_hint="--size") from None
        try:
            height, width = check_image_size(height, width)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--size") from None
        pixels = height * width
    methods = samplers or TABLE_IV_SAMPLERS
    rows = []
    try:
        for method in methods:
            cells = [method_budget(method, chi=c, bits=bits, alpha=alpha, k=int(k), size=pixels) for c in chis]
            rows.append((method, SAMPLERS[method].label, cells))
    except (ValueError, TypeError) as exc:
        raise click.ClickException(str(exc)) from None
    if as_json:
        echo_json({"bits": bits, "alpha": alpha, "k": int(k), "chi": chis, "size": size, "methods": {
            m: [{"chi": b.chi, "ratio": b.ratio, "memory_bits": b.memory_bits, "capacity_bits": b.capacity_bits}
                for b in cells] for m, _, cells in rows}})
        return
    header = f"{'method':<18}" + "".join(f"{format_percent(c, 1):>10}" for c in chis)
    click.echo(f"Sampling ratio xi for a target compression ratio chi (n={bits}, alpha={alpha:g})")
    click.echo(header)
    for _, label, cells in rows:
        click.echo(f"{label:<18}" + "".join(f"{format_percent(b.ratio):>10}" for b in cells))
    if pixels is not None:
        click.echo(f"\nMemory G in bits at that xi for {height}x{width} = {pixels} pixels "
                   "(capacity C = chi n N)")
        click.echo(f"{'capacity C':<18}" + "".join(f"{chi_c * bits * pixels:>10.0f}" for chi_c in chis))
        for _, label, cells in rows:
            click.echo(f"{label:<18}" + "".join(
                f"{'N/A' if b.memory_bits is None else format(b.memory_bits, '.0f'):>10}" for b in cells))
