"""One trial: load the scene, sample it, reconstruct, score. A pure function of (config, seed).

Workers import this module by name, so a trial runs the same on a local process, a Dask worker on
another machine, or in the calling process. Scenes are cached per process: a worker that runs many
trials of one image reads its PNG once.
"""

from __future__ import annotations

import functools
import importlib
import math
import platform
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # loaded lazily at run time (workers import this module first)
    from ..acquisition import Acquisition
    from ..scene import Scene

#: Columns every trial function returns (the store keeps them as typed columns).
RESULT_FIELDS = (
    "height", "width", "valid_fraction", "samples", "ratio_achieved", "memory_bits", "memory_ratio",
    "pattern_bits", "t_pos_s", "sample_s", "reconstruct_s", "iterations", "converged", "psnr", "rmse",
)


@functools.lru_cache(maxsize=16)
def _cached_scene(source: str, unknown: str, crop: tuple | None):
    from ..data import crop_scene, load_scene

    scene = load_scene(source, unknown=unknown)
    if crop is not None and len(crop) == 2:
        height, width = crop
        rows, cols = scene.shape
        if height > rows or width > cols:
            raise ValueError(f"crop (height, width) = {crop} is larger than scene {source!r} of shape {scene.shape}")
        crop = ((rows - height) // 2, (cols - width) // 2, height, width)
    return crop_scene(scene, crop) if crop is not None else scene


def load_trial_scene(config: dict[str, Any]) -> Scene:
    """The config's scene under its unknown-pixel policy and crop (cached in this process).

    Parameters
    ----------
    config
        A trial's configuration (``scene``, ``unknown``, ``crop``).

    Returns
    -------
    Scene
        The scene, cropped.

    Raises
    ------
    ValueError
        A crop larger than the scene, or a scene that cannot be loaded.
    """
    crop = tuple(config["crop"]) if config.get("crop") is not None else None
    return _cached_scene(config["scene"], config["unknown"], crop)


def sample_for(config: dict[str, Any], scene: Scene, seed: int) -> Acquisition:
    """The Acquisition a config asks for; the budget enters the sampler's options as its registry
    entry says (``ratio``, or for the additive k-NN mode of Fig. 8 the extra fraction above the
    pilot grid).

    Parameters
    ----------
    config
        A trial's configuration (``sampler``, ``params``, ``ratio``).
    scene
        Its scene (:func:`load_trial_scene`).
    seed
        The seed of a sampler that draws at random.

    Returns
    -------
    Acquisition
        The samples.
    """
    from .. import sample
    from ..sampling.registry import sampler

    options = sampler(config["sampler"]).with_budget(config["ratio"], config["sampler_params"])
    return sample(scene, config["sampler"], rng=seed, **options)


def run_trial(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """Run one trial and return its flat record (the inputs are added by the harness).

    PSNR and RMSE are on the normalised [0, 1] scale (peak 1). Under ``unknown="mask"`` they count
    only pixels with known truth; under ``unknown="zero"`` every pixel, unknown ones as depth 0.

    Parameters
    ----------
    config
        One trial's configuration, as :meth:`ExperimentSpec.config_for` makes it (scene, crop,
        unknown, sampler and options, budget, reconstructor and options).
    seed
        The seed of the samplers that draw at random.

    Returns
    -------
    dict
        The measured fields (:data:`RESULT_FIELDS`: size, samples, achieved ratio, memory, times,
        iterations, PSNR, RMSE) and, for a scene in metres, the field metrics.

    Raises
    ------
    ValueError
        A configuration the scene, the sampler or the reconstructor refuses.
    """
    from ..metrics import psnr, rmse

    scene = load_trial_scene(config)
    started = time.perf_counter()
    acquisition = sample_for(config, scene, seed)
    sample_s = time.perf_counter() - started
    record = {
        "height": scene.shape[0],
        "width": scene.shape[1],
        "valid_fraction": float(scene.valid.mean()),
        "samples": acquisition.samples,
        "ratio_achieved": acquisition.ratio_achieved,
        "memory_bits": acquisition.memory_bits(config["bits"]),
        "memory_ratio": acquisition.memory_bits(config["bits"]) / (config["bits"] * acquisition.size),
        "pattern_bits": acquisition.pattern_bits,
        "t_pos_s": acquisition.t_pos_s,
        "sample_s": sample_s,
        "reconstruct_s": None,
        "iterations": None,
        "converged": None,
        "psnr": None,
        "rmse": None,
        # The sampler's own diagnostics (tau, eta, which engine ran, ...): kept beside the result
        # because the engine (native or numpy) changes t_pos though not the pattern.
        "sampler_info": {key: value for key, value in acquisition.info.items()
                         if isinstance(value, (bool, int, str)) or value is None
                         or (isinstance(value, float) and math.isfinite(value))},
    }
    if config["reconstructor"] != "none":
        from ..reconstruct import reconstruct

        depth, info = reconstruct(acquisition, method=config["reconstructor"], **config["reconstructor_options"])
        truth = np.nan_to_num(scene.depth, nan=0.0)
        mask = scene.valid if config["unknown"] == "mask" else None
        score = psnr(depth, truth, peak=1.0, mask=mask)
        record.update(
            reconstruct_s=float(info.wall_s),
            iterations=int(info.iterations),
            converged=bool(info.converged),
            psnr=float(score),  # inf for a perfect reconstruction, kept as such
            rmse=float(rmse(depth, truth, mask=mask)),
        )
        if scene.unit == "m":  # a real scan: KITTI's field metrics over its returns (kept in the store's extra)
            from ..metrics import field_scores

            record.update(field_scores(depth, scene.with_unknown_policy("mask")))
    return record


def resolve_trial(path: str) -> Callable[..., Any]:
    """The trial function named "module:function".

    Parameters
    ----------
    path
        ``"package.module:function"``.

    Returns
    -------
    callable
        ``function(config, seed) -> dict``.

    Raises
    ------
    ValueError
        The module cannot be imported or has no such function.
    """
    module_name, _, function_name = path.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"trial {path!r}: cannot import module {module_name!r} ({exc})") from None
    function = getattr(module, function_name, None)
    if not callable(function):
        raise ValueError(f"trial {path!r}: module {module_name!r} has no function {function_name!r}")
    return function


def execute(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """What an executor runs: the config's trial function, timed, with where it ran.

    Parameters
    ----------
    config
        A trial's configuration; its ``trial`` ("module:function") names the function to run.
    seed
        The trial's seed.

    Returns
    -------
    dict
        The trial function's record plus ``wall_s``, ``cpu_s`` (this process's CPU time: what
        the trial costs whatever else shares the machine), ``host`` and ``finished_unix``.
    """
    function = resolve_trial(config["trial"])
    started, cpu_started = time.perf_counter(), time.process_time()
    record = function(config, seed)
    if not isinstance(record, dict):
        raise TypeError(f"trial {config['trial']!r} must return a dict; got {type(record).__name__}")
    record = dict(record)
    record["wall_s"] = time.perf_counter() - started
    record["cpu_s"] = time.process_time() - cpu_started
    record["host"] = platform.node()
    record["finished_unix"] = time.time()
    return record
