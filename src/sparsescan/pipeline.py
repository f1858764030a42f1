"""The frame loop as a library: :func:`run_frame` and :func:`stream`.

Each frame goes through the stages a real system runs (:data:`STAGES`): **sample** (the sampler
and the simulated sensor), **pack** (the ``.ssf`` frame, ``bits`` per sample), **unpack** (what
the receiver decodes) and **reconstruct** (from the decoded samples). Each stage's latency is
measured apart; their sum is the frame's total, which is what a frame budget ``1/fps`` is
compared with. Scoring against the truth is timed apart (``score_s``): a scanner has no ground
truth to compare with. With ``bits=None`` the container is skipped and the reconstruction is
made from the acquisition as measured (``sparsescan run``).

:func:`stream` runs :func:`run_frame` over frames in order and hands each frame's
:class:`~sparsescan.sampling.previous.PreviousFrame` -- its *decoded* reconstruction, the
scene's geometry, pose and time, and what the sampler measured -- to the next frame's sampler
(``entry.run(lidar, record, rng, previous)``); a sampler whose entry does not say
``uses_previous`` ignores it.

>>> from sparsescan.data import parse_source
>>> source = parse_source("synthetic/planes-moving?frames=3&shape=48x64")
>>> for result in stream(source.frames(), "grid", "biharmonic", sampler_options={"ratio": 0.2}):
...     print(result.index, result.total_s < 1, round(result.scores["psnr_db"]) > 15)
0 True True
1 True True
2 True True

Errors are library exceptions: a bad option is refused (``ValueError``/``TypeError`` naming it)
before the first frame; a stage that fails raises :class:`FrameError` (a ``ValueError``) naming
the stage.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from ._validate import RngLike
from .acquisition import Acquisition
from .container import pack_frame, unpack_frame
from .metrics import field_scores, score
from .options import OptionsRecord
from .reconstruct.reconstructor import Reconstructor
from .reconstruct.registry import reconstructor as reconstructor_entry
from .reconstruct.result import ReconstructionInfo
from .sampling.previous import PreviousFrame
from .sampling.registry import Sampler, sampler as sampler_entry
from .scene import Scene
from .sensor import SimulatedLidar

#: The stages of a frame's total, in pipeline order.
STAGES = ("sample", "pack", "unpack", "reconstruct")
#: The stages when the container is skipped (``bits=None``).
STAGES_WITHOUT_CONTAINER = ("sample", "reconstruct")


class FrameError(ValueError):
    """A stage of a frame failed: ``stage`` names it, ``index`` the frame; the message says why."""

    def __init__(self, message: str, *, stage: str, index: int) -> None:
        super().__init__(message)
        self.stage = stage
        self.index = index


@dataclass(frozen=True, eq=False)
class FrameResult:
    """One frame through the loop.

    Attributes
    ----------
    index:
        The frame's position in the stream (0 first).
    scene:
        The frame's ground truth (its geometry, pose and time).
    acquisition:
        What the sampler measured (sender side).
    decoded:
        What the receiver decoded from the packed frame (``acquisition`` itself with ``bits=None``).
    depth:
        The reconstruction from ``decoded``, normalised like ``scene.depth``.
    info:
        The reconstructor's report.
    latency:
        Seconds per stage run, in :data:`STAGES` order.
    frame_bytes:
        The packed frame's size in bytes (None with ``bits=None``).
    scores:
        :func:`sparsescan.metrics.score` of the reconstruction ({} when not scored).
    field:
        The field metrics (:func:`sparsescan.metrics.field_scores`, flat keys as ``sparsescan run``
        prints them) for a scene in metres, else {}.
    score_s:
        Seconds the scoring took (not part of the total).
    """

    index: int
    scene: Scene
    acquisition: Acquisition
    decoded: Acquisition
    depth: NDArray[np.float64]
    info: ReconstructionInfo
    latency: Mapping[str, float]
    frame_bytes: int | None
    scores: Mapping[str, Any] = field(default_factory=dict)
    field: Mapping[str, Any] = field(default_factory=dict)
    score_s: float = 0.0

    @property
    def stages(self) -> tuple[str, ...]:
        """The stages this frame ran, in order."""
        return tuple(self.latency)

    @property
    def total_s(self) -> float:
        """The frame's total: the sum of its stages' latencies (scoring excluded)."""
        return sum(self.latency.values())

    @property
    def fps(self) -> float:
        """The frame rate the total allows."""
        total = self.total_s
        return math.inf if total <= 0 else 1.0 / total

    @property
    def measured(self) -> NDArray[np.bool_]:
        """The pixels the receiver holds a returned sample of (``decoded``'s)."""
        return self.decoded.returned_mask

    def misses(self, budget_s: float) -> bool:
        """Whether the frame's total exceeds ``budget_s`` seconds."""
        return self.total_s > budget_s

    def previous(self) -> PreviousFrame:
        """What the next frame's sampler may know of this one: the decoded reconstruction, the
        scene's unit, geometry, pose and time, and this frame's acquisition."""
        depth = np.array(self.depth, dtype=np.float64)
        depth.setflags(write=False)
        return PreviousFrame(depth=depth, unit_scale=self.scene.unit_scale, unit_offset=self.scene.unit_offset,
                             geometry=self.scene.geometry, pose=self.scene.pose, timestamp=self.scene.timestamp,
                             acquisition=self.acquisition, index=self.index)

    def record(self) -> dict[str, Any]:
        """The frame as one flat record (``sparsescan stream --json`` prints it)."""
        record: dict[str, Any] = {
            "kind": "frame", "frame": self.index, "scene": self.scene.name, "samples": self.acquisition.samples,
            "frame_bytes": self.frame_bytes, **{f"{stage}_s": seconds for stage, seconds in self.latency.items()},
            "total_s": self.total_s, "fps": self.fps, "reconstructor": self.info.method, "score_s": self.score_s}
        if self.scores:
            record.update(psnr_db=self.scores["psnr_db"], rmse=self.scores["rmse"], unit=self.scores["unit"])
        record.update(self.field)
        return record


EntryT = TypeVar("EntryT", Sampler, Reconstructor)


@dataclass(frozen=True)
class _Method(Generic[EntryT]):
    """A sampler's or a reconstructor's entry with its checked options record (checked once per
    stream, run per frame)."""

    entry: EntryT
    record: OptionsRecord


def _sampler(sampler: str | Sampler, options: Mapping[str, Any] | OptionsRecord | None) -> _Method[Sampler]:
    entry = sampler if isinstance(sampler, Sampler) else sampler_entry(sampler)
    if isinstance(options, OptionsRecord):
        if not isinstance(options, entry.options):
            raise TypeError(f"sampler_options must be sampler {entry.name!r}'s {entry.options.__name__} or a "
                            f"mapping; got {type(options).__name__}")
        return _Method(entry, options)
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(f"sampler_options must be a mapping of keyword options; got {type(options).__name__}")
    return _Method(entry, entry.options_from(dict(options or {})))


def _reconstructor(method: str | Reconstructor, options: Mapping[str, Any] | None) -> _Method[Reconstructor]:
    entry = method if isinstance(method, Reconstructor) else reconstructor_entry(method)
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(f"reconstructor_options must be a mapping of keyword options; got {type(options).__name__}")
    return _Method(entry, entry.options_from(dict(options or {})))


def _check_bits(bits: int | None) -> int | None:
    if bits is None:
        return None
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or not 1 <= bits <= 16:
        raise ValueError(f"bits must be an integer in [1, 16] or None (no container); got {bits!r}")
    return int(bits)


def _check_flag(value: bool, *, name: str) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"{name} must be True or False; got {value!r}")
    return value


def _check_field(field_metrics: bool | None) -> bool | None:
    if field_metrics is not None and not isinstance(field_metrics, bool):
        raise TypeError(f"field_metrics must be True, False or None (for scenes in metres); got {field_metrics!r}")
    return field_metrics


def run_frame(scene: Scene, sampler: str | Sampler, reconstructor: str | Reconstructor = "biharmonic", *,
              sampler_options: Mapping[str, Any] | OptionsRecord | None = None,
              reconstructor_options: Mapping[str, Any] | None = None, rng: RngLike = None, bits: int | None = 8,
              previous: PreviousFrame | None = None, index: int = 0, scored: bool = True,
              field_metrics: bool | None = None,
              callback: Callable[[int, NDArray[np.float64], dict[str, Any]], Any] | None = None) -> FrameResult:
    """One frame: sample, pack, unpack, reconstruct, each timed; then score it (timed apart).

    Parameters
    ----------
    scene : Scene
        The frame's ground truth (the simulated LiDAR measures it).
    sampler : str or Sampler
        A registered sampler (``sparsescan.SAMPLERS``) or its entry.
    reconstructor : str or Reconstructor
        A registered reconstructor (default ``biharmonic``, the real-time one) or its entry.
    sampler_options : mapping or OptionsRecord, optional
        The sampler's options (``ratio``, ``k``, ...) or its checked record.
    reconstructor_options : mapping, optional
        The reconstructor's options.
    rng : numpy.random.Generator, int or None
        The sampler's randomness (a deterministic sampler ignores it).
    bits : int or None
        Bits per sample in the packed frame (1-16); None skips pack and unpack and reconstructs
        from the acquisition as measured.
    previous : PreviousFrame, optional
        The frame before, for a sampler whose entry says ``uses_previous``.
    index : int
        The frame's position in its stream.
    scored : bool
        Score the reconstruction against ``scene`` (False: ``scores`` and ``field`` stay empty).
    field_metrics : bool or None
        Also take the field metrics (KITTI depth completion's, over the pixels with a return);
        None: for a scene in metres.
    callback : callable, optional
        The reconstructor's progress callback ``(iteration, estimate, record)``.

    Returns
    -------
    FrameResult
        The stages, latencies, scores and what each stage produced.

    Raises
    ------
    TypeError
        When ``scene`` is no Scene, or an option is not a mapping.
    ValueError
        A bad option (naming it), or :class:`FrameError` when a stage fails.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sparsescan.Scene; got {type(scene).__name__}")
    if previous is not None and not isinstance(previous, PreviousFrame):
        raise TypeError(f"previous must be a PreviousFrame or None; got {type(previous).__name__}")
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"index must be an integer >= 0; got {index!r}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None; got {type(callback).__name__}")
    chosen = _sampler(sampler, sampler_options)
    solver = _reconstructor(reconstructor, reconstructor_options)
    return _run(scene, chosen, solver, rng=rng, bits=_check_bits(bits), previous=previous, index=int(index),
                scored=_check_flag(scored, name="scored"), field_metrics=_check_field(field_metrics),
                callback=callback)


def _run(scene: Scene, chosen: _Method[Sampler], solver: _Method[Reconstructor], *, rng: RngLike, bits: int | None,
         previous: PreviousFrame | None, index: int, scored: bool, field_metrics: bool | None,
         callback: Any) -> FrameResult:
    latency: dict[str, float] = {}
    entry = chosen.entry

    def failed(stage: str, label: str, exc: Exception) -> FrameError:
        # A sampler's errors name its option already; the other stages say which they are.
        return FrameError(f"{label}: {exc}" if label else str(exc), stage=stage, index=index)

    start = time.perf_counter()
    try:
        acquisition = entry.run(SimulatedLidar(scene), chosen.record, rng, previous)
    except (ValueError, TypeError, RuntimeError) as exc:
        raise failed("sample", "", exc) from exc
    latency["sample"] = time.perf_counter() - start
    decoded, frame_bytes = acquisition, None
    if bits is not None:
        start = time.perf_counter()
        try:
            packed = pack_frame(acquisition, bits=bits)
        except (ValueError, TypeError) as exc:
            raise failed("pack", "pack", exc) from exc
        latency["pack"] = time.perf_counter() - start
        start = time.perf_counter()
        # The receiver holds the previous decoded frame and the pose: a temporal plan is rebuilt there.
        decoded = unpack_frame(packed, previous=previous, pose=scene.pose, timestamp=scene.timestamp).to_acquisition()
        latency["unpack"] = time.perf_counter() - start
        frame_bytes = len(packed)
    start = time.perf_counter()
    try:
        depth, info = solver.entry.run(decoded, solver.record, callback)
    except (ValueError, TypeError) as exc:
        raise failed("reconstruct", solver.entry.name, exc) from exc
    latency["reconstruct"] = time.perf_counter() - start
    scores: dict[str, Any] = {}
    field_record: dict[str, Any] = {}
    start = time.perf_counter()
    if scored:
        scores = score(depth, scene)
        if field_metrics or (field_metrics is None and scene.unit == "m"):
            field_record = field_scores(depth, scene.with_unknown_policy("mask"))
    score_s = time.perf_counter() - start
    return FrameResult(index=index, scene=scene, acquisition=acquisition, decoded=decoded, depth=depth, info=info,
                       latency=latency, frame_bytes=frame_bytes, scores=scores, field=field_record, score_s=score_s)


def stream(frames: Iterable[Scene], sampler: str | Sampler, reconstructor: str | Reconstructor = "biharmonic", *,
           sampler_options: Mapping[str, Any] | OptionsRecord | None = None,
           reconstructor_options: Mapping[str, Any] | None = None, rng: RngLike = None, bits: int | None = 8,
           scored: bool = True, field_metrics: bool | None = False) -> Iterator[FrameResult]:
    """Run :func:`run_frame` over ``frames`` in order, each frame's result handed to the next
    frame's sampler as its :class:`~sparsescan.sampling.previous.PreviousFrame`.

    The options are checked once, before the first frame is read. ``rng`` goes to every frame as
    it is: an int seed gives each frame the same draws, a Generator is drawn on frame after frame.

    Parameters
    ----------
    frames : iterable of Scene
        The frames (``SceneSource.frames()``, or any scenes), read one at a time.
    sampler, reconstructor, sampler_options, reconstructor_options, rng, bits, scored
        As for :func:`run_frame`.
    field_metrics : bool or None
        As for :func:`run_frame`; off by default in the loop (the real-time record).

    Yields
    ------
    FrameResult
        One per frame, as soon as it is done.

    Raises
    ------
    TypeError, ValueError
        A bad option, before any frame; :class:`FrameError` when a frame's stage fails; a frame
        that is no Scene.
    """
    chosen = _sampler(sampler, sampler_options)
    solver = _reconstructor(reconstructor, reconstructor_options)
    bits = _check_bits(bits)
    field_metrics = _check_field(field_metrics)
    scored = _check_flag(scored, name="scored")
    if isinstance(frames, (Scene, str, bytes)) or not isinstance(frames, Iterable):
        raise TypeError(f"frames must be an iterable of Scene (e.g. SceneSource.frames()); got {type(frames).__name__}")
    return _stream(frames, chosen, solver, rng=rng, bits=bits, scored=scored, field_metrics=field_metrics)


def _stream(frames: Iterable[Scene], chosen: _Method[Sampler], solver: _Method[Reconstructor], *, rng: RngLike,
            bits: int | None, scored: bool, field_metrics: bool | None) -> Iterator[FrameResult]:
    previous = None
    for index, scene in enumerate(frames):
        if not isinstance(scene, Scene):
            raise TypeError(f"frame {index} must be a sparsescan.Scene; got {type(scene).__name__}")
        result = _run(scene, chosen, solver, rng=rng, bits=bits, previous=previous, index=index,
                      scored=scored, field_metrics=field_metrics, callback=None)
        previous = result.previous()
        yield result


def summarise(records: Sequence[Mapping[str, Any]], *, fps: float) -> dict[str, Any]:
    """Medians of each stage and of the total, the fps achieved over the stream, the misses of the
    budget ``1/fps`` and the mean PSNR, from the frames' :meth:`FrameResult.record`.

    Parameters
    ----------
    records : sequence of dict
        The frames' records, in order (at least one).
    fps : float
        The frame rate whose budget ``1/fps`` a frame's total must meet.

    Returns
    -------
    dict
        ``kind="summary"``, ``frames``, ``fps_target``, ``budget_s``, ``median_<stage>_s``,
        ``median_total_s``, ``max_total_s``, ``achieved_fps``, ``misses``, ``missed_frames``,
        ``mean_psnr_db`` (None when the frames were not scored).
    """
    if not (isinstance(fps, (int, float)) and not isinstance(fps, bool) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number; got {fps!r}")
    if not records:
        raise ValueError("records must hold at least one frame")
    budget = 1.0 / fps
    totals = [record["total_s"] for record in records]
    elapsed = sum(totals)
    stages = [stage for stage in STAGES if f"{stage}_s" in records[0]]
    scored = all("psnr_db" in record for record in records)
    return {"kind": "summary", "frames": len(records), "fps_target": fps, "budget_s": budget,
            **{f"median_{stage}_s": statistics.median(record[f"{stage}_s"] for record in records) for stage in stages},
            "median_total_s": statistics.median(totals), "max_total_s": max(totals),
            "achieved_fps": math.inf if elapsed <= 0 else len(records) / elapsed,
            "misses": sum(total > budget for total in totals),
            "missed_frames": [record["frame"] for record in records if record["total_s"] > budget],
            "mean_psnr_db": statistics.fmean(record["psnr_db"] for record in records) if scored else None}


__all__ = ["FrameError", "FrameResult", "STAGES", "STAGES_WITHOUT_CONTAINER", "run_frame", "stream", "summarise"]
