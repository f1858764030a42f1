"""Options and helpers shared by the CLI commands.

The sampler and reconstructor options are generated from the registries
(``sparsescan.sampling.registry``, ``sparsescan.reconstruct.registry``): one ``--option`` per
field of any options record, its type and choices from the field's declaration. An option the
chosen sampler or reconstructor does not take, given explicitly, is refused with a one-line error.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import itertools
import json
import math
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import click
import numpy as np
import numpy.typing as npt

from ..deprecation import DEPRECATIONS
from ..reconstruct.registry import RECONSTRUCTORS
from ..sampling.registry import SAMPLERS

if TYPE_CHECKING:  # loaded when a command runs, so that `--help` stays quick
    from ..acquisition import Acquisition
    from ..data.points_out import WrittenPoints
    from ..reconstruct.result import ReconstructionInfo
    from ..scene import Scene

#: A click command's function, before or after click's decorators.
Command = Callable[..., Any]

_SAMPLER_PREFIX = "sampler_option_"
_RECONSTRUCTOR_PREFIX = "reconstructor_option_"


def scene_options(func: Command) -> Command:
    """SCENE argument plus --data-dir and --unknown."""
    func = click.option("--unknown", type=click.Choice(["mask", "zero"]), default="mask", show_default=True,
                        help="Unknown ground-truth pixels: masked out, or kept as the value 0 "
                             "(as a MATLAB pipeline reading the PNG would).")(func)
    func = click.option("--data-dir", type=click.Path(file_okay=False), default=None,
                        help="Data directory (default: $SPARSESCAN_DATA).")(func)
    func = click.argument("scene", required=False)(func)
    return func


# --- generating options from a registry --------------------------------------------------------

def _flag(item: dataclasses.Field) -> str:
    cli = item.metadata.get("cli", True)
    return cli if isinstance(cli, str) else "--" + item.name.replace("_", "-")


def _click_type(item: dataclasses.Field):
    check = item.metadata["check"]
    if check == "choice":
        return click.Choice([str(choice) for choice in item.metadata["choices"]])
    if check in ("fraction", "positive", "nonnegative"):
        return float
    if check in ("positive_int", "nonnegative_int"):
        return click.IntRange(min=1 if check == "positive_int" else 0)
    return str


def _from_cli(item: dataclasses.Field, value):
    """A click value back in the field's own type (choices such as k are ints)."""
    if value is None or item.metadata["check"] != "choice":
        return value
    for choice in item.metadata["choices"]:
        if str(choice) == value:
            return choice
    return value


@dataclass(frozen=True)
class _GeneratedOption:
    name: str          # the record field
    flag: str          # --the-flag
    param: str         # the click parameter name
    field: dataclasses.Field
    owners: tuple      # the entries that take it


def _generated(registry: dict, prefix: str, *, skip=()) -> tuple[_GeneratedOption, ...]:
    found: dict[str, list] = {}
    for entry in registry.values():
        for item in dataclasses.fields(entry.options):
            if item.metadata.get("cli", True) is False or item.name in skip:
                continue
            found.setdefault(item.name, []).append((entry.name, item))
    return tuple(_GeneratedOption(name, _flag(items[0][1]), prefix + name, items[0][1],
                                  tuple(owner for owner, _ in items)) for name, items in found.items())


def _click_option(option: _GeneratedOption):
    item = option.field
    default = item.default if item.default is not dataclasses.MISSING else None
    shown = "" if default is None else f" [default: {default}]"
    owners = ", ".join(option.owners)
    text = f"{item.metadata['help']}{shown} ({owners})"
    if item.metadata["check"] == "flag":
        flag = option.flag
        return click.option(f"{flag}/--no-{flag[2:]}", option.param, default=None, help=text)
    return click.option(option.flag, option.param, type=_click_type(item), default=None, help=text)


#: The option the CLI's --ratio fills is each sampler's ``ratio_option``; those fields get no flag.
_RATIO_FIELDS = frozenset(entry.ratio_option for entry in SAMPLERS.values())
SAMPLER_OPTIONS = _generated(SAMPLERS, _SAMPLER_PREFIX, skip=_RATIO_FIELDS)
RECONSTRUCTOR_OPTIONS = _generated(RECONSTRUCTORS, _RECONSTRUCTOR_PREFIX)


def _deprecated_flags(options: Sequence[_GeneratedOption], prefix: str) -> tuple[tuple[str, _GeneratedOption], ...]:
    """(old name, the new name's option) for each deprecation (:mod:`sparsescan.deprecation`)
    whose new name is one of ``options``: the hidden flags that still work until its release."""
    by_name = {option.name: option for option in options}
    return tuple((entry.old, by_name[entry.new]) for entry in DEPRECATIONS.values() if entry.new in by_name)


def _deprecated_click_options(options: Sequence[_GeneratedOption], prefix: str) -> list:
    return [click.option("--" + old.replace("_", "-"), prefix + "deprecated_" + old, hidden=True, default=None,
                         type=_click_type(new.field))
            for old, new in _deprecated_flags(options, prefix)]


def _given(kwargs: dict, options: Sequence[_GeneratedOption], prefix: str) -> dict:
    """Pop the generated options (and their deprecated flags, renamed with a warning line) from
    click's kwargs; keep those given (not None)."""
    for old, new in _deprecated_flags(options, prefix):
        value = kwargs.pop(prefix + "deprecated_" + old)
        if value is not None:
            flag = "--" + old.replace("_", "-")
            click.echo("warning: " + DEPRECATIONS[old].message(flag, new.flag), err=True)
            if kwargs.get(new.param) is not None:
                raise click.UsageError(f"give {new.flag} only; {flag} is its deprecated alias")
            kwargs[new.param] = value
    given = {}
    for option in options:
        value = kwargs.pop(option.param)
        if value is not None:
            given[option.name] = _from_cli(option.field, value)
    return given


def _refuse_not_taken(given: dict, entry, what: str, options, *, also=()) -> None:
    flags = {option.name: option.flag for option in options}
    stray = [flags[name] for name in given if name not in entry.option_names]
    if stray:
        takes = list(also) + sorted(flags[name] for name in entry.option_names if name in flags)
        verb = "is not an option" if len(stray) == 1 else "are not options"
        raise click.UsageError(f"{', '.join(stray)} {verb} of {what} {entry.name!r}; it takes "
                               f"{', '.join(takes) or 'no options'}")


# --- samplers ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class SamplerRequest:
    """What the command line asked of the sampler(s): names, --ratio, --seed, the options given."""

    samplers: tuple[str, ...]
    ratio: float | None
    seed: int
    given: dict

    @property
    def sampler(self) -> str:
        return self.samplers[0]


def sampler_options(func: Command | None = None, *, multiple: bool = False,
                    ratio_default: float | None = None) -> Any:
    """--sampler, --ratio, --seed and every sampler option of the registry; the command receives
    one ``request`` (a :class:`SamplerRequest`)."""
    def decorate(command):
        @functools.wraps(command)
        def wrapper(*args, **kwargs):
            samplers = kwargs.pop("sampler_names")
            samplers = tuple(samplers) if multiple else (samplers,)
            ratio, seed = kwargs.pop("sampler_ratio"), kwargs.pop("sampler_seed")
            given = _given(kwargs, SAMPLER_OPTIONS, _SAMPLER_PREFIX)
            request = SamplerRequest(samplers, ratio, 0 if seed is None else seed, given)
            return command(*args, request=request, **kwargs)

        names = tuple(SAMPLERS)
        generated = [_click_option(option) for option in SAMPLER_OPTIONS]
        deprecated = _deprecated_click_options(SAMPLER_OPTIONS, _SAMPLER_PREFIX)
        if multiple:
            choose = click.option("--sampler", "sampler_names", type=click.Choice(names), multiple=True,
                                  help="Sampler(s); repeat the option. " + _sampler_help())
        else:
            choose = click.option("--sampler", "sampler_names", type=click.Choice(names), default="knn",
                                  show_default=True, help=_sampler_help())
        ratio_help = ("Sampling ratio xi in (0, 1) (knn-additive: the pilot grid's xi0)."
                      + ("" if ratio_default is None else f" [default: {ratio_default}]"))
        common = [choose,
                  click.option("--ratio", "sampler_ratio", type=float, default=ratio_default, help=ratio_help),
                  click.option("--seed", "sampler_seed", type=click.IntRange(min=0), default=None,
                               help="Seed of the samplers that draw at random (every sampler takes it; "
                                    "the grid draws nothing) [default: 0].")]
        for option in reversed(common + generated + deprecated):
            wrapper = option(wrapper)
        return wrapper

    return decorate(func) if func is not None else decorate


def _sampler_help() -> str:
    return "; ".join(f"{name}: {entry.help.rstrip('.')}" for name, entry in SAMPLERS.items()) + "."


def sampler_request_options(request: SamplerRequest, name: str, *, strict: bool = True) -> dict:
    """The keyword options of ``sample`` for sampler ``name``: --ratio in the sampler's ratio
    option plus the options given. With ``strict`` an option it does not take is refused; without
    (several samplers at once) it goes only to those that take it."""
    entry = SAMPLERS[name]
    given = dict(request.given)
    if strict:
        _refuse_not_taken(given, entry, "sampler", SAMPLER_OPTIONS, also=("--ratio", "--seed"))
    options = {key: value for key, value in given.items() if key in entry.option_names}
    if request.ratio is None:
        raise click.UsageError("--ratio is required: the sampling ratio xi in (0, 1)")
    options[entry.ratio_option] = request.ratio
    flags = {option.name: option.flag for option in SAMPLER_OPTIONS}
    missing = [flags.get(item.name, "--" + item.name) for item in dataclasses.fields(entry.options)
               if item.default is dataclasses.MISSING and item.name not in options]
    if missing:
        raise click.UsageError(f"sampler {name!r} needs {', '.join(missing)}")
    check_against_record(entry, options)
    return {**options, "rng": request.seed}


def check_against_record(entry: Any, options: dict) -> None:
    """The options checked by the method's record now, before any scene is loaded or frame
    sampled: a bad value is one error line, not a failure after a progress bar has started."""
    try:
        entry.options_from(options)
    except (ValueError, TypeError) as exc:
        raise click.ClickException(str(exc)) from None


def sample_from_request(scene: Scene, request: SamplerRequest, name: str | None = None, *,
                        strict: bool = True) -> Acquisition:
    """Run the requested sampler on ``scene``; library errors become one-line click errors."""
    from ..sampling import sample

    name = request.sampler if name is None else name
    options = sampler_request_options(request, name, strict=strict)
    try:
        return sample(scene, name, **options)
    except (ValueError, TypeError, RuntimeError) as exc:
        raise click.ClickException(str(exc)) from None


def refuse_options_no_sampler_takes(request: SamplerRequest) -> None:
    """With several samplers, an option none of them takes is still a mistake worth saying."""
    entries = [SAMPLERS[name] for name in request.samplers]
    flags = {option.name: option.flag for option in SAMPLER_OPTIONS}
    stray = [flags[name] for name in request.given if not any(name in entry.option_names for entry in entries)]
    if stray:
        raise click.UsageError(f"{', '.join(stray)} is not an option of any sampler chosen "
                               f"({', '.join(request.samplers)})")


# --- reconstructors ----------------------------------------------------------------------------

@dataclass(frozen=True)
class ReconstructorRequest:
    method: str
    given: dict
    progress: bool


def reconstructor_options(command: Command) -> Command:
    """--reconstructor, every reconstructor option of the registry and --progress; the command
    receives one ``reconstruction`` (a :class:`ReconstructorRequest`)."""
    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        method, progress = kwargs.pop("reconstructor_method"), kwargs.pop("reconstructor_progress")
        given = _given(kwargs, RECONSTRUCTOR_OPTIONS, _RECONSTRUCTOR_PREFIX)
        _refuse_not_taken(given, RECONSTRUCTORS[method], "reconstructor", RECONSTRUCTOR_OPTIONS)
        check_against_record(RECONSTRUCTORS[method], given)
        return command(*args, reconstruction=ReconstructorRequest(method, given, progress), **kwargs)

    help_text = "; ".join(f"{name}: {entry.description.rstrip('.')}" for name, entry in RECONSTRUCTORS.items()) + "."
    options = [click.option("--reconstructor", "reconstructor_method", type=click.Choice(tuple(RECONSTRUCTORS)),
                            default="l1-tv2", show_default=True, help=help_text)]
    options += [_click_option(option) for option in RECONSTRUCTOR_OPTIONS]
    options += _deprecated_click_options(RECONSTRUCTOR_OPTIONS, _RECONSTRUCTOR_PREFIX)
    options.append(click.option("--progress", "reconstructor_progress", is_flag=True,
                                help="Draw a progress bar on stderr."))
    for option in reversed(options):
        wrapper = option(wrapper)
    return wrapper


@contextlib.contextmanager
def reconstruction_progress(reconstruction: ReconstructorRequest) -> Iterator[Callable[..., None] | None]:
    """The reconstructor's progress callback drawing a bar on stderr (``--progress``), or None."""
    entry = RECONSTRUCTORS[reconstruction.method]
    if not (reconstruction.progress and entry.iterative):
        yield None
        return
    from tqdm import tqdm

    # The record holds the real default: what the solver runs is what the bar counts to.
    total = getattr(entry.options_from(reconstruction.given), "max_iterations") if entry.total_iterations else None
    bar = tqdm(total=total, desc=reconstruction.method, unit="it", leave=False)

    def callback(iteration, estimate, record):
        bar.update(iteration - bar.n)
        if record.get("objective") is not None:
            bar.set_postfix(objective=f"{record['objective']:.4g}", refresh=False)

    try:
        yield callback
    finally:
        bar.close()


def run_reconstruction(acquisition: Acquisition, reconstruction: ReconstructorRequest
                       ) -> tuple[npt.NDArray[np.float64], ReconstructionInfo]:
    """reconstruct() with the CLI's options; library errors become click errors."""
    from ..reconstruct import reconstruct

    method = reconstruction.method
    with reconstruction_progress(reconstruction) as callback, library_errors(f"{method}: "):
        return reconstruct(acquisition, method=method, callback=callback, **reconstruction.given)


@contextlib.contextmanager
def library_errors(prefix: str = "") -> Iterator[None]:
    """The library's errors (ValueError, TypeError, RuntimeError, OSError) as one-line click errors."""
    try:
        yield
    except click.ClickException:
        raise
    except (ValueError, TypeError, RuntimeError, OSError) as exc:
        raise click.ClickException(f"{prefix}{exc}") from None


# --- input and output files ----------------------------------------------------------------------

@contextlib.contextmanager
def writing(path: str) -> Iterator[None]:
    """Writing ``path``: an OSError (a full disk, a folder gone) as the one-line click error
    ``cannot write PATH: why``; any other error passes."""
    try:
        yield
    except OSError as exc:
        raise click.ClickException(f"cannot write {path}: {exc}") from None


#: The figure formats a ``-o`` figure may have (matplotlib writes each).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def check_output_path(path: str | None, suffixes: Sequence[str], *, option: str = "-o/--output") -> None:
    """Refuse, before any work, an output :func:`sparsescan.files.check_output` refuses (a wrong
    extension, a missing folder, a link, a folder, a pipe, a device): one-line usage errors,
    nothing written."""
    if path is None:
        return
    from ..files import FileRefusedError, check_output

    try:
        check_output(path, what="the output", suffixes=suffixes)
    except FileRefusedError as exc:
        raise click.BadParameter(str(exc), param_hint=option) from None


def frame_budget_or_fail(fps: float) -> float:
    """The frame budget 1/fps (:func:`sparsescan.timing.frame_budget_s`); a bad --fps is one line."""
    from ..timing import frame_budget_s

    try:
        return frame_budget_s(fps)
    except (ValueError, TypeError) as exc:
        raise click.BadParameter(str(exc), param_hint="--fps") from None


def load_samples(path: str | os.PathLike[str]) -> Acquisition:
    """The Acquisition of a samples ``.npz`` (:mod:`sparsescan.samples_file`); errors as one line."""
    from ..samples_file import SamplesFileError, read_samples

    try:
        return read_samples(path)
    except SamplesFileError as exc:
        raise click.ClickException(str(exc)) from None


def load_scene_or_fail(scene: str | None, data_dir: str | None, unknown: str) -> Scene:
    """The scene a command names; errors as one line."""
    from ..data import load_scene

    try:
        return load_scene(scene, data_dir=data_dir, unknown=unknown)
    except (ValueError, FileNotFoundError, OSError, TypeError) as exc:
        raise click.ClickException(str(exc)) from None


def open_sequence(sequence: str | None, data_dir: str | None, unknown: str) -> tuple[int, Iterator[Scene]]:
    """The number of frames of the sequence ``stream`` names (its default when None) and its
    frames, loaded as they are reached; the first is loaded now, so that a bad source fails before
    the stream starts."""
    from ..data.resolve import finish_scene
    from ..data.source import parse_sequence

    try:
        source = parse_sequence(sequence)
        count = source.frame_count(data_dir=data_dir)
    except (ValueError, TypeError, OSError) as exc:
        raise click.BadParameter(str(exc), param_hint="SEQUENCE") from None
    frames = (finish_scene(scene, unknown=unknown) for scene in source.frames(data_dir=data_dir))
    with library_errors():
        first = next(frames)
    return count, itertools.chain((first,), frames)


def check_points_target(scene: Scene, path: str) -> None:
    """Refuse --points before any work when the scene has no way back to points or the file is no
    .ply, a link, a pipe or a device (:func:`check_output_path`)."""
    check_output_path(path, (".ply",), option="--points")
    if scene.geometry is None:
        raise click.ClickException(f"--points needs a scene made from a point cloud (a range image or a camera "
                                   f"plane, such as kitti/000000/range); {scene.name} has no geometry")


def write_points_or_fail(path: str, scene: Scene, depth: npt.NDArray[np.float64],
                         measured: npt.NDArray[np.bool_]) -> WrittenPoints:
    """``--points``: the library's point-cloud writer; its errors as one line."""
    from ..data.points_out import write_scene_points

    try:
        with writing(path):
            return write_scene_points(path, scene, depth, measured=measured)
    except (ValueError, TypeError) as exc:
        raise click.ClickException(f"--points: {exc}") from None


def points_record(written: WrittenPoints) -> dict[str, Any]:
    """The record fields of ``--points``."""
    return {"points": str(written.path), "points_written": written.points, "points_measured": written.measured}


def to_jsonable(value: object) -> object:
    """``value`` with numpy scalars as Python numbers and non-finite floats as JSON can hold them."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def echo_json(record: dict) -> None:
    click.echo(json.dumps(to_jsonable(record), sort_keys=True))
