"""Eq. 12 with measured numbers: each sampler's frame time against the frame budget."""

from __future__ import annotations

from dataclasses import dataclass

from .._validate import check_choice, check_positive_real
from .frame_time import FrameTiming, frame_timing
from .scan_orders import ORDERS
from .scanner import ScannerModel


@dataclass(frozen=True)
class SamplerTiming:
    """One row of the eq. 12 demonstration: a sampler's frame time against the budget."""

    sampler: str
    samples: int
    ratio_achieved: float
    timing: FrameTiming
    budget_s: float

    @property
    def verdict(self) -> str:
        return self.timing.verdict(self.budget_s)

    def as_dict(self) -> dict:
        return {"sampler": self.sampler, "samples": self.samples,
                "ratio_achieved": self.ratio_achieved, "budget_s": self.budget_s,
                "verdict": self.verdict, **self.timing.as_dict()}


#: The samplers of the eq. 12 demonstration, in the paper's order of argument.
DEMONSTRATION_SAMPLERS = ("grid", "random", "oracle", "knn", "twostage")


def timing_by_sampler(scene, *, samplers=DEMONSTRATION_SAMPLERS, ratio: float = 0.1,
                      fps: float = 30.0, scanner: ScannerModel | None = None,
                      order: str = "stage-serpentine", rng=0,
                      sampler_options: dict | None = None, previous=None) -> tuple[SamplerTiming, ...]:
    """Eq. 12 with measured numbers: each sampler's frame-time bounds against T = 1 / fps.

    Each sampler runs on ``scene`` through the sensor (so its ``t_pos`` is measured on this
    machine); its acquisition is then timed on ``scanner``. ``sampler_options`` maps a sampler
    name to extra keyword arguments for :func:`sparsescan.sample` (e.g. ``{"knn": {"k": 8}}``).
    ``previous`` (a :class:`~sparsescan.sampling.previous.PreviousFrame`) is handed to the
    temporal samplers, whose plan is then one sweep (its planning time is the sweep's ``t_pos``);
    without it they time the k-NN frame they fall back to.
    """
    from ..sampling import sample
    from ..sampling.registry import sampler as sampler_entry
    from ..sensor import SimulatedLidar

    fps = check_positive_real(fps, name="fps")
    check_choice(order, name="order", choices=ORDERS)
    samplers = tuple(samplers)
    if not samplers:
        raise ValueError("samplers must name at least one sampler")
    options = dict(sampler_options or {})
    budget = 1.0 / fps
    rows = []
    for name in samplers:
        entry = sampler_entry(name)
        if entry.uses_previous:
            record = entry.options_from({"ratio": ratio, **options.get(name, {})})
            acquisition = entry.run(SimulatedLidar(scene), record, rng, previous)
        else:
            acquisition = sample(scene, name, ratio=ratio, rng=rng, **options.get(name, {}))
        timing = frame_timing(acquisition, scanner, order=order)
        rows.append(SamplerTiming(sampler=name, samples=acquisition.samples,
                                  ratio_achieved=acquisition.ratio_achieved, timing=timing,
                                  budget_s=budget))
    return tuple(rows)


__all__ = ["DEMONSTRATION_SAMPLERS", "SamplerTiming", "timing_by_sampler"]
