"""Two-stage sampling of [13] (Liu, Chan, Nguyen, IEEE TIP 2015), the paper's Fig. 4(b).

1. Pilot: a part of the budget (half by default), uniformly at random over the field of view, or,
   in the "w/ RGB" variant, by gradient sampling (eq. 5-8) on the gradient of the colour view,
   which a camera beside the LiDAR sees without measuring any depth.
2. An intermediate reconstruction x^(1) of the dense depth from the pilot samples
   (ADMM WT+CT [13] by default; any method of :func:`sparsescan.reconstruct.reconstruct`).
3. Refinement: gradient sampling (eq. 5-8) of the rest of the budget on |grad x^(1)|, among the
   pixels not measured yet: p_j = min(tau a_j, 1) with sum_j p_j equal to the rest of the budget.

Every depth value comes through ``lidar.measure`` (stages "pilot" then "refinement"), so the
sensor's t_pos of the refinement stage is the measured time of steps 2 and 3: the intermediate
reconstruction is what makes this sampler miss a LiDAR's timing constraint (eq. 11-14). The
pattern is irregular, so it is stored as the N-bit map of eq. 15.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._validate import RngLike, make_rng
from ..acquisition import Acquisition
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import ALPHA, RATIO
from .kernel.draw import select_representatives
from .kernel.gradient import gradient_magnitude
from .kernel.pipeline import selection_count
from .sampler import SamplerResult, declares

if TYPE_CHECKING:
    from ..reconstruct.result import ReconstructionInfo

__all__ = ["GUIDES", "TwoStageOptions", "twostage_rgb_sampler", "twostage_sampler"]

GUIDES = ("random", "rgb")

#: ITU-R BT.601 luma weights (MATLAB's rgb2gray): the colour view's gradient is taken on luma.
_LUMA = np.array([0.2989, 0.5870, 0.1140])


def _reconstructor_names() -> tuple[str, ...]:
    from ..reconstruct.registry import METHODS

    return METHODS


@dataclass(frozen=True)
class TwoStageOptions(OptionsRecord):
    """The options of two-stage sampling [13], either guide (:data:`twostage_sampler`,
    :data:`twostage_rgb_sampler`)."""

    ratio: float = option(**RATIO)
    alpha: float = option(0.5, **ALPHA)
    reconstructor: str = option("admm-wtct", check="choice", choices=_reconstructor_names(),
                                cli="--intermediate-reconstructor",
                                help="Intermediate reconstruction x^(1) of two-stage sampling [13].")
    reconstructor_options: Mapping[str, Any] | None = option(None, check="mapping", optional=True, cli=False,
                                                   help="Keyword options of the intermediate reconstructor.")


@declares("twostage", TwoStageOptions, pattern_kind="full", memory_model="irregular", randomised=True,
          label="[13] two-stage", help="Two-stage sampling [13]: random pilot, reconstruction, gradient refinement.")
def twostage_sampler(lidar: SimulatedLidar, options: TwoStageOptions, rng: RngLike) -> SamplerResult:
    """Two-stage sampling [13] with a uniformly random pilot (see :func:`_two_stage`)."""
    return _two_stage(lidar, options, rng, "random")


@declares("twostage-rgb", TwoStageOptions, pattern_kind="full", memory_model="irregular", randomised=True,
          label="[13] w/ RGB", help="Two-stage sampling [13] with the pilot placed on the colour view's gradient.")
def twostage_rgb_sampler(lidar: SimulatedLidar, options: TwoStageOptions, rng: RngLike) -> SamplerResult:
    """Two-stage sampling [13] with the pilot on the colour view's gradient (see :func:`_two_stage`)."""
    return _two_stage(lidar, options, rng, "rgb")


def _two_stage(lidar: SimulatedLidar, options: TwoStageOptions, rng: RngLike, guide: str) -> SamplerResult:
    """Two-stage sampling [13] with a budget of ``ratio`` (xi, in (0, 1)) of the pixels.

    ``alpha`` (in (0, 1)) of the floor(xi N + 0.5) samples go to the pilot stage:
    ``guide="random"`` draws exactly that many pixels uniformly; ``guide="rgb"`` draws them by
    gradient sampling on the colour view (Bernoulli, so their number is random with that mean).
    The rest of the budget goes to the refinement stage, drawn by Bernoulli(p_j) on the gradient
    of the ``reconstructor``'s estimate from the pilot samples (``reconstructor_options`` are its
    keyword options), among the pixels not yet measured. The pattern code is the N-bit map.
    """
    ratio, alpha, reconstructor = options.ratio, options.alpha, options.reconstructor
    reconstructor_options = options.reconstructor_options or {}
    if guide == "rgb" and lidar.color is None:
        raise ValueError("sampler 'twostage-rgb' places the pilot along the colour view's gradient, but this scene "
                         "has no colour view; load one with its colour image or use sampler 'twostage'")
    gen = make_rng(rng)
    lidar.reset_clock()

    size = lidar.size
    budget = selection_count(ratio, size)
    pilot_target = int(math.floor(alpha * budget + 0.5))
    info: dict[str, Any] = {"reconstructor": reconstructor}
    if guide == "random":
        pilot = np.sort(gen.choice(size, size=pilot_target, replace=False))
    else:
        color = lidar.color
        assert color is not None  # guide='rgb' without a colour view was refused above
        colour_gradient = gradient_magnitude(_luma(color)).ravel()
        selected, tau, used = select_representatives(colour_gradient, pilot_target, draw="random",
                                                     seed=_draw_seed(gen))
        pilot = np.flatnonzero(selected)
        info.update(pilot_tau=tau, pilot_tau_iterations=used)
    lidar.measure(pilot, stage="pilot")

    refine_target = min(max(budget - pilot.size, 0), size - pilot.size)
    refinement = np.zeros(0, dtype=np.int64)
    if refine_target > 0:
        estimate, estimate_info = _intermediate(lidar, pilot.size / size,
                                                reconstructor, dict(reconstructor_options))
        unmeasured = np.flatnonzero(~lidar.measured_mask.ravel())
        gradient = gradient_magnitude(estimate).ravel()[unmeasured]
        selected, tau, used = select_representatives(gradient, refine_target, draw="random",
                                                     seed=_draw_seed(gen))
        refinement = unmeasured[selected]
        info.update(tau=tau, tau_iterations=used, intermediate_iterations=estimate_info.iterations,
                    intermediate_objective=estimate_info.objective, intermediate_s=estimate_info.wall_s)
    lidar.measure(refinement, stage="refinement")
    info.update(pilot_target=pilot_target, refinement_target=int(refine_target))
    return SamplerResult(ratio, pattern_code=lidar.measured_mask.ravel().copy(),
                         params={"guide": guide, "reconstructor_options": dict(reconstructor_options)}, info=info)


def _intermediate(lidar: SimulatedLidar, pilot_ratio: float, reconstructor: str,
                  options: Mapping[str, Any]) -> tuple[NDArray[np.float64], ReconstructionInfo]:
    """x^(1): the dense estimate from the pilot samples alone."""
    if not np.isfinite(lidar.measured_values).any():
        raise ValueError("two-stage sampling: no pilot sample returned an echo, so there is nothing to "
                         "reconstruct the refinement's gradient from; raise ratio or alpha")
    acquisition = Acquisition.measured_by(lidar, sampler="twostage-pilot", ratio_target=pilot_ratio)
    from ..reconstruct import reconstruct

    return reconstruct(acquisition, method=reconstructor, **options)


def _luma(color: np.ndarray) -> np.ndarray:
    """The colour view as gray in [0, 1]: BT.601 luma of RGB, integer images scaled by their range."""
    image = np.asarray(color)
    scale = float(np.iinfo(image.dtype).max) if np.issubdtype(image.dtype, np.integer) else 1.0
    image = image.astype(np.float64) / scale
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] >= 3:
        return image[:, :, :3] @ _LUMA
    raise ValueError(f"the colour view must be (H, W) gray or (H, W, 3) RGB; got shape {image.shape}")


def _draw_seed(gen: np.random.Generator) -> int:
    """A seed for the SplitMix64 stream of the gradient-sampling draw, taken from ``rng``."""
    return int(gen.integers(0, 2**63, dtype=np.int64))
