"""Quality metrics. PSNR and MSE work on depth normalised to [0, 1] with an explicit peak; RMSE
and MAE are in the scene's original unit. The pixel set is explicit: ``mask`` selects the pixels
that count (e.g. ``scene.valid``); None counts every pixel. The field metrics of KITTI depth
completion (millimetres, 1/km, threshold accuracies) are :func:`field_metrics`."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import check_positive_real

if TYPE_CHECKING:
    from .scene import Scene


def _pair(estimate: ArrayLike, truth: ArrayLike,
          mask: ArrayLike | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    est = np.asarray(estimate, dtype=np.float64)
    ref = np.asarray(truth, dtype=np.float64)
    if est.shape != ref.shape:
        raise ValueError(f"estimate shape {est.shape} differs from truth shape {ref.shape}")
    if mask is None:
        keep = np.ones(ref.shape, dtype=bool)
    else:
        keep = np.asarray(mask, dtype=bool)
        if keep.shape != ref.shape:
            raise ValueError(f"mask shape {keep.shape} differs from truth shape {ref.shape}")
    if not keep.any():
        raise ValueError("mask selects no pixel")
    e, r = est[keep], ref[keep]
    if not np.all(np.isfinite(r)):
        raise ValueError("truth has NaN/inf inside the mask; pass mask=scene.valid to leave unknown pixels out")
    if not np.all(np.isfinite(e)):
        raise ValueError("estimate has NaN/inf inside the mask")
    return e, r


def mse(estimate: ArrayLike, truth: ArrayLike, *, mask: ArrayLike | None = None) -> float:
    """Mean squared error over the pixels in ``mask``.

    Parameters
    ----------
    estimate : array_like
        The reconstruction, same shape as ``truth``.
    truth : array_like
        The reference depth map.
    mask : array_like of bool, optional
        The pixels that count (e.g. ``scene.valid``); None counts every pixel.

    Returns
    -------
    float
        mean((estimate - truth)^2) over the counted pixels.

    Raises
    ------
    ValueError
        When the shapes differ, the mask selects no pixel, or a counted pixel is NaN/inf.
    """
    e, r = _pair(estimate, truth, mask)
    return float(np.mean((e - r) ** 2))


def psnr(estimate: ArrayLike, truth: ArrayLike, *, peak: float = 1.0, mask: ArrayLike | None = None) -> float:
    """10 log10(peak^2 / MSE) in dB; inf for a perfect estimate.

    Parameters
    ----------
    estimate : array_like
        The reconstruction, same shape as ``truth``.
    truth : array_like
        The reference depth map.
    peak : float
        The largest value the depth can take (1 on normalised depth); > 0.
    mask : array_like of bool, optional
        The pixels that count (e.g. ``scene.valid``); None counts every pixel.

    Returns
    -------
    float
        The PSNR in dB (``math.inf`` when the estimate is exact).

    Raises
    ------
    ValueError
        When the shapes differ, the mask selects no pixel, or a counted pixel is NaN/inf.
    """
    peak = check_positive_real(peak, name="peak")
    error = mse(estimate, truth, mask=mask)
    if error == 0.0:
        return math.inf
    return 10.0 * math.log10(peak * peak / error)


def rmse(estimate: ArrayLike, truth: ArrayLike, *, mask: ArrayLike | None = None, scale: float = 1.0) -> float:
    """Root-mean-square error, multiplied by ``scale`` (e.g. scene.unit_scale for the original unit).

    Parameters
    ----------
    estimate : array_like
        The reconstruction, same shape as ``truth``.
    truth : array_like
        The reference depth map.
    mask : array_like of bool, optional
        The pixels that count (e.g. ``scene.valid``); None counts every pixel.
    scale : float
        Factor applied to the result (the unit of the original data).

    Returns
    -------
    float
        sqrt(MSE) * scale.

    Raises
    ------
    ValueError
        When the shapes differ, the mask selects no pixel, or a counted pixel is NaN/inf.
    """
    return float(math.sqrt(mse(estimate, truth, mask=mask))) * scale


def mae(estimate: ArrayLike, truth: ArrayLike, *, mask: ArrayLike | None = None, scale: float = 1.0) -> float:
    """Mean absolute error, multiplied by ``scale``.

    Parameters
    ----------
    estimate : array_like
        The reconstruction, same shape as ``truth``.
    truth : array_like
        The reference depth map.
    mask : array_like of bool, optional
        The pixels that count (e.g. ``scene.valid``); None counts every pixel.
    scale : float
        Factor applied to the result (the unit of the original data).

    Returns
    -------
    float
        mean(|estimate - truth|) * scale.

    Raises
    ------
    ValueError
        When the shapes differ, the mask selects no pixel, or a counted pixel is NaN/inf.
    """
    e, r = _pair(estimate, truth, mask)
    return float(np.mean(np.abs(e - r))) * scale


def score(estimate: ArrayLike, scene: Scene) -> dict[str, Any]:
    """PSNR on [0, 1] and RMSE/MAE in the original unit over the scene's valid pixels.

    Parameters
    ----------
    estimate : array_like
        The reconstruction, normalised like ``scene.depth``.
    scene : Scene
        The ground truth; its ``valid`` mask selects the pixels, its unit scales RMSE and MAE.

    Returns
    -------
    dict
        ``psnr_db``, ``rmse``, ``mae``, ``unit``, ``unknown_policy`` and ``pixels_scored``.
    """
    mask = scene.valid
    return {
        "psnr_db": psnr(estimate, scene.depth, mask=mask),
        "rmse": rmse(estimate, scene.depth, mask=mask, scale=scene.unit_scale),
        "mae": mae(estimate, scene.depth, mask=mask, scale=scene.unit_scale),
        "unit": scene.unit,
        "unknown_policy": scene.unknown_policy,
        "pixels_scored": int(mask.sum()),
    }


# --------------------------------------------------------------------------------------------
# field metrics (depth in metres), as KITTI depth completion reports them

#: Thresholds of the accuracies delta < 1.25^k.
DELTA_POWERS = (1, 2, 3)
#: Estimates below this (metres) are raised to it for the inverse metrics and the accuracies,
#: which divide by the estimate.
ESTIMATE_FLOOR_M = 1e-3


def field_metrics(estimate_m: ArrayLike, truth_m: ArrayLike, *, mask: ArrayLike | None = None,
                  floor_m: float = ESTIMATE_FLOOR_M) -> dict[str, float]:
    """KITTI depth completion's metrics of one image, depth in metres.

    Pixels counted: those in ``mask`` (None: all), which must have finite, positive truth -- the
    devkit counts every pixel with ground truth, so pass the ground truth's validity (or the
    held-out returns) as the mask. Over those N pixels, with e = estimate and d = truth in metres:

    - ``rmse_mm`` = 1000 sqrt(mean((e - d)^2)), ``mae_mm`` = 1000 mean(|e - d|);
    - ``irmse_per_km`` = sqrt(mean((1000/d - 1000/e)^2)), ``imae_per_km`` = mean(|1000/d - 1000/e|)
      (inverse depth in 1/km);
    - ``delta1``..``delta3``: the share of pixels with max(e/d, d/e) < 1.25^k.

    The inverse metrics and the accuracies use max(e, ``floor_m``); how many pixels were raised is
    ``floored_pixels``. The devkit averages these per image: :func:`mean_per_image`.

    Parameters
    ----------
    estimate_m : array_like
        The estimated depth in metres.
    truth_m : array_like
        The true depth in metres, same shape.
    mask : array_like of bool, optional
        The pixels counted (None: all); each must have finite truth > 0.
    floor_m : float
        The smallest estimate used by the inverse metrics and the accuracies (> 0).

    Returns
    -------
    dict
        ``rmse_mm``, ``mae_mm``, ``irmse_per_km``, ``imae_per_km``, ``delta1``..``delta3``,
        ``pixels_scored`` and ``floored_pixels``.

    Raises
    ------
    ValueError
        When a counted pixel's truth is not > 0, or as :func:`mse` does.
    """
    floor_m = check_positive_real(floor_m, name="floor_m")
    e, d = _pair(estimate_m, truth_m, mask)
    if (d <= 0).any():
        raise ValueError("truth must be > 0 (metres) on every counted pixel; leave no-return pixels out of the mask")
    error = e - d
    positive = np.maximum(e, floor_m)
    inverse_error = 1000.0 / d - 1000.0 / positive
    ratio = np.maximum(positive / d, d / positive)
    record: dict[str, float] = {
        "rmse_mm": 1000.0 * float(np.sqrt(np.mean(error ** 2))),
        "mae_mm": 1000.0 * float(np.mean(np.abs(error))),
        "irmse_per_km": float(np.sqrt(np.mean(inverse_error ** 2))),
        "imae_per_km": float(np.mean(np.abs(inverse_error))),
    }
    for power in DELTA_POWERS:
        record[f"delta{power}"] = float(np.mean(ratio < 1.25 ** power))
    record["pixels_scored"] = int(d.size)
    record["floored_pixels"] = int(np.count_nonzero(e < floor_m))
    return record


def mean_per_image(records: Iterable[Mapping[str, float]]) -> dict[str, float]:
    """The devkit's summary over images: the mean of each per-image metric of
    :func:`field_metrics` (not pooled over pixels); ``images`` counts them.

    Parameters
    ----------
    records : iterable of mapping
        Per-image records of :func:`field_metrics`.

    Returns
    -------
    dict
        The mean of each metric, ``images`` (how many) and ``pixels_scored`` (their total).

    Raises
    ------
    ValueError
        When ``records`` is empty.
    """
    images = list(records)
    if not images:
        raise ValueError("records must hold at least one per-image metrics record")
    keys = [key for key in images[0] if key not in ("pixels_scored", "floored_pixels")]
    summary = {key: float(np.mean([record[key] for record in images])) for key in keys}
    summary["images"] = len(images)
    summary["pixels_scored"] = int(sum(record["pixels_scored"] for record in images))
    return summary


def field_score(estimate: ArrayLike, scene: Scene, *, mask: ArrayLike | None = None) -> dict[str, float]:
    """PSNR on [0, 1] beside the field metrics in metres for a scene whose unit is metres.

    ``estimate`` is normalised like ``scene.depth``; ``mask`` (default ``scene.valid``) selects the
    pixels, each of which must have known truth.

    Parameters
    ----------
    estimate : array_like
        The reconstruction, normalised like ``scene.depth``.
    scene : Scene
        The ground truth, in metres (``unit="m"``).
    mask : array_like of bool, optional
        The pixels counted; default ``scene.valid``.

    Returns
    -------
    dict
        ``psnr_db`` and the records of :func:`field_metrics`.

    Raises
    ------
    ValueError
        When the scene is not in metres or ``mask`` selects pixels without known truth.
    """
    if scene.unit != "m":
        raise ValueError(f"field metrics need a scene in metres; this one is in {scene.unit!r}")
    keep = scene.valid if mask is None else np.asarray(mask, dtype=bool)
    if keep.shape != scene.shape or (keep & ~scene.valid).any():
        raise ValueError("mask must have the scene's shape and select only pixels with known truth")
    record = {"psnr_db": psnr(estimate, scene.depth, mask=keep)}
    record.update(field_metrics(scene.to_original(estimate), scene.to_original(np.nan_to_num(scene.depth)),
                                mask=keep))
    return record


#: Which pixels the field metrics count by default: the scan's returns.
FIELD_PIXELS = "pixels with a return (known truth)"


def field_scores(estimate: ArrayLike, scene: Scene, *, mask: ArrayLike | None = None,
                 scored_on: str = FIELD_PIXELS) -> dict[str, Any]:
    """The field metrics of :func:`field_score` as the flat keys a frame's or a trial's record
    stores (its PSNR left out: the record carries its own).

    Parameters
    ----------
    estimate : array_like
        The reconstruction, normalised like ``scene.depth``.
    scene : Scene
        The truth, in metres.
    mask : array_like of bool, optional
        The pixels counted (default: the scene's known ones).
    scored_on : str
        Which pixels those are, in words (the record's ``field_scored_on``).

    Returns
    -------
    dict
        ``rmse_mm``, ``mae_mm``, ``irmse_per_km``, ``imae_per_km``, ``delta1..3``,
        ``floored_pixels``, ``field_pixels_scored``, ``field_scored_on``.

    Raises
    ------
    ValueError
        As :func:`field_score`.
    """
    result = field_score(estimate, scene, mask=mask)
    record: dict[str, Any] = {key: value for key, value in result.items() if key not in ("psnr_db", "pixels_scored")}
    return {**record, "field_pixels_scored": result["pixels_scored"], "field_scored_on": scored_on}


# --------------------------------------------------------------------------------------------
# scoring as KITTI's depth-completion devkit does


#: The value KITTI's devkit gives a pixel it cannot fill (its "invalid" depth), and scores as is.
DEVKIT_INVALID_M = -1.0


def devkit_fill(estimate_m: ArrayLike) -> NDArray[np.float64]:
    """The devkit's hole filling of a prediction (``DepthImage::interpolateBackground`` of its
    ``io_depth.h``), depth in metres.

    A pixel is empty where the estimate is NaN or <= 0 (a PNG value of 0). Each row: a run of
    empty pixels with a value on both sides takes the nearer (smaller) of the two -- despite the
    function's name, the depth devkit keeps the ``min`` of its disparity ancestor, where the
    smaller disparity was the background; a run at the row's start or end takes the row's first
    or last value. Then each column: the rows above its first and below its last value take
    that value. A row left wholly empty between two rows with values stays invalid, as in the
    devkit: :data:`DEVKIT_INVALID_M` (-1 m), the depth the devkit then scores there (its
    RMSE and MAE count |d + 1 m|; :func:`field_metrics` floors it for the inverse metrics,
    where the devkit takes 1 / -1 m).

    Parameters
    ----------
    estimate_m : array_like
        (H, W) estimated depth in metres; NaN or <= 0 = no value.

    Returns
    -------
    numpy.ndarray
        float64 (H, W): the estimate's values kept, every other pixel filled or
        :data:`DEVKIT_INVALID_M` (everywhere, when no pixel has a value).

    Raises
    ------
    ValueError
        When ``estimate_m`` is not a non-empty 2-D array.
    """
    depth = np.array(estimate_m, dtype=np.float64)
    if depth.ndim != 2 or depth.size == 0:
        raise ValueError(f"estimate_m must be a non-empty 2-D array (H, W); got shape {depth.shape}")
    with np.errstate(invalid="ignore"):
        known = np.isfinite(depth) & (depth > 0)
    depth[~known] = np.nan
    height, width = depth.shape
    columns = np.arange(width)
    left = np.maximum.accumulate(np.where(known, columns, -1), axis=1)
    right = np.minimum.accumulate(np.where(known, columns, width)[:, ::-1], axis=1)[:, ::-1]
    rows = np.arange(height)[:, None]
    left_value = np.where(left >= 0, depth[rows, np.clip(left, 0, width - 1)], np.nan)
    right_value = np.where(right < width, depth[rows, np.clip(right, 0, width - 1)], np.nan)
    # fmin: between two values the nearer one; at a row's end the one value there is.
    filled = np.where(known, depth, np.fmin(left_value, right_value))
    row_known: NDArray[np.bool_] = np.asarray(known.any(axis=1))
    if not row_known.any():
        return np.full_like(depth, DEVKIT_INVALID_M)
    # After the row pass a row is either full or wholly empty, so the column pass copies rows.
    index = np.arange(height)
    first, last = int(np.argmax(row_known)), height - 1 - int(np.argmax(row_known[::-1]))
    source = np.clip(index, first, last)
    filled = filled[source]
    filled[(index >= first) & (index <= last) & ~row_known] = DEVKIT_INVALID_M
    return filled


def devkit_score(estimate_m: ArrayLike, truth_m: ArrayLike, *, floor_m: float = ESTIMATE_FLOOR_M) -> dict[str, Any]:
    """One image scored as KITTI's depth-completion devkit scores it, beside the unfilled variant.

    The devkit counts every pixel of the ground truth (finite, > 0) and fills the prediction's
    holes first (:func:`devkit_fill`), so a method that leaves pixels empty is scored on the
    devkit's fill there; the unfilled variant counts only the ground-truth pixels the estimate
    has a value at. Both are :func:`field_metrics` records.

    Parameters
    ----------
    estimate_m : array_like
        (H, W) estimated depth in metres; NaN or <= 0 = no value.
    truth_m : array_like
        (H, W) ground truth in metres; NaN or <= 0 = no ground truth.
    floor_m : float
        As :func:`field_metrics`.

    Returns
    -------
    dict
        The filled metrics (``rmse_mm``, ``mae_mm``, ``irmse_per_km``, ``imae_per_km``,
        ``delta1``..``delta3``, ``pixels_scored``, ``floored_pixels``), ``density`` (the share
        of pixels the estimate has a value at) and ``unfilled`` (the same metrics over the
        ground-truth pixels with a value; None when there is none).

    Raises
    ------
    ValueError
        When the shapes differ, the ground truth has no pixel, or the estimate has no value.
    """
    estimate = np.asarray(estimate_m, dtype=np.float64)
    truth = np.asarray(truth_m, dtype=np.float64)
    if estimate.shape != truth.shape or estimate.ndim != 2:
        raise ValueError(f"estimate_m {estimate.shape} and truth_m {truth.shape} must be 2-D of one shape")
    with np.errstate(invalid="ignore"):
        scored = np.isfinite(truth) & (truth > 0)
        has_value = np.isfinite(estimate) & (estimate > 0)
    if not scored.any():
        raise ValueError("truth_m has no pixel with ground truth (finite, > 0)")
    if not has_value.any():
        raise ValueError("estimate_m has no pixel with a value (finite, > 0): nothing to fill the holes from")
    record: dict[str, Any] = dict(field_metrics(devkit_fill(estimate), np.where(scored, truth, 1.0), mask=scored,
                                                floor_m=floor_m))
    record["density"] = float(has_value.mean())
    both = scored & has_value
    record["unfilled"] = (field_metrics(estimate, np.where(scored, truth, 1.0), mask=both, floor_m=floor_m)
                          if both.any() else None)
    return record
