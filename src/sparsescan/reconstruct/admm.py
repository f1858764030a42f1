"""ADMM reconstruction with wavelet + contourlet sparsity and total variation [13]: the API.

This module checks the options and holds the toolbox defaults; the iteration itself is
:mod:`sparsescan.reconstruct.admm_solver`, the sparsity terms and the multiscale driver
:mod:`sparsescan.reconstruct.admm_multiscale`, the shrinkage :mod:`sparsescan.reconstruct.proximal`.

[13] (Liu, Chan, Nguyen, IEEE TIP 2015) reconstructs the dense depth x from b = S x by

    minimise  1/2 ||S r - b||^2 + lambda1 ||W1 u1||_1 + lambda2 ||W2 u2||_1 + beta ||v||_1
    subject to r = x,  u1 = Phi1 x (wavelet),  u2 = Phi2 x (contourlet),  v = D x,

where W1, W2 are 0 on the lowpass coefficients and 1 elsewhere and D are periodic forward
differences (anisotropic TV). With multipliers w, y1, y2, z and penalties mu, rho1, rho2, gamma,
one iteration is (each subproblem solved exactly):

    x  = F^-1[ F(mu r - w + sum_l Phi_l^#(rho_l u_l - y_l) + D^T(gamma v - z))
               / (mu + sum_l rho_l + gamma |F D|^2) ]
    u_l = soft(Phi_l x + y_l / rho_l, lambda_l W_l / rho_l)
    r  = (S^T b + w + mu x) / (S^T S + mu)
    v  = soft(D x + z / gamma, beta / gamma)
    w -= mu (r - x);  y_l -= rho_l (u_l - Phi_l x);  z -= gamma (v - D x)

and each penalty is multiplied by 0.95 when its primal residual grew by 1.2x or more since the
previous iteration (the schedule of the authors' toolbox); the loop stops when
||x_k - x_{k-1}|| / ||x_k|| <= tol (after the first iteration) or after max_iterations. The
toolbox compares the TV residual as a norm on the first iteration and as a squared norm later;
here every residual is a norm throughout.

The x-step. It is diagonal in the Fourier domain when every Phi_l is a Parseval frame
(Phi_l^T Phi_l = I) and D is periodic. The wavelet here is exactly Parseval (see
:mod:`sparsescan.operators.wavelet`), so Phi_1^# = Phi_1^T and its x-step is exact. The
contourlet with 9-7 fan filters is only nearly tight; for it Phi_2^# is its exact left inverse
Phi_2^+ (Phi_2^+ Phi_2 = I), as in the authors' toolbox. The x-step then minimises exactly the
augmented Lagrangian in which the contourlet coupling is measured in the image domain,
rho2/2 ||x - Phi_2^+(u2 - y2/rho2)||^2, instead of rho2/2 ||Phi_2 x - u2 + y2/rho2||^2; the two
agree up to a constant when Phi_2 is Parseval (then Phi_2^+ = Phi_2^T). The objective reported
is always the true one, 1/2 ||S x - b||^2 + lambda1 ||W1 Phi1 x||_1 + lambda2 ||W2 Phi2 x||_1 +
beta ||D x||_1. ``contourlet_step="adjoint"`` uses Phi_2^T instead, keeping the
coefficient-domain coupling but pretending Phi_2^T Phi_2 = I in the x-step; tests run both. On
our ContourletSD (zero-padded, 9-7 fans) ||Phi_2^T Phi_2 x - x|| / ||x|| is about 0.3 for noise,
yet both readings reach objectives within 0.1 % of each other on the test scenes.
``fan_filters="ideal"`` (not the paper's) makes the contourlet a Parseval frame; then inverse =
adjoint and the x-step is the exact coefficient-domain ADMM step, a reference for the other two.

Multiscale [13]: solve at 1/4 and 1/2 of the size, then at full size, each level warm-started by
the bilinear upsampling of the previous one (the toolbox: bicubic), with fresh multipliers and
penalties as in the toolbox; ``max_iterations`` applies to each scale (the toolbox's outer loop
passes 150).
Coarse data: ``coarse_data="block-mean"`` (default) marks a coarse pixel sampled when any pixel of
its f x f block is, with the mean of those samples; ``"nearest"`` keeps one pixel per block, the
toolbox's ``imresize(..., 'nearest')``, which drops the samples off that sub-grid. Only the warm
start differs: the last level solves the same full-resolution problem either way, and block-mean
uses every sample (a grid pattern can miss a decimation sub-grid almost entirely).

No-return samples (NaN) are not in S: they are left out of the data term.

Warm start. ``warm_start="biharmonic"`` starts from the ``biharmonic`` fill of the same samples
(without its harmonic fill of sparse tiles, ``holes="off"``: 12 ms CPU on a 1216 x 352 frame)
instead of [13]'s b; the problem, and so its minimiser, is the same (the tests converge both
starts to the same objective). An ``initial`` array does the same for any start.

On a camera plane (issue 21; ``completion.CAMERA_PLANE_DEFAULTS``, which ``complete_depth``,
``complete_heldout`` and ``sparsescan complete`` apply unless told otherwise). A KITTI scan
fills 4 % of a 1216 x 352 frame; there [13]'s 400 iterations took 7.7 s (admm-wt) and 22.8 s
(admm-wtct) a frame (drive 0009 frames 8 and 9, load 1.6-1.9) and had not converged: the
objective falls for thousands of iterations (frame 8: 3.2303 at 400, 3.2110 at 1000, 3.2054 at
3000), after a transient in which x leaves the samples and comes back (from [13]'s start the
objective rises from 31 to 45 in six iterations). The camera-plane setting is the biharmonic
start, the data split's penalty mu at 3.0 (300x the toolbox's) and the others at 10x (gamma
1.0, rho 1e-2), and a cap of 12 (admm-wt) / 4 (admm-wtct) iterations: a stiff r = x keeps the
iterate on the samples, so it descends from the start instead of leaving it; 279-289 / 324-333
ms a frame in the same runs (``benchmarks/bench_completion.py``). It is an early stop, and it says
so: ``info.converged`` is False, and the objective it returns is 40-42 % (admm-wt) / 44-47 %
(admm-wtct) above that of a 3000 / 1500-iteration run of [13]'s setting, where the toolbox's
400 iterations end within 0.8 % of it (``benchmarks/bench_admm_camera_plane.py``). The minimum
is not the more accurate map here: on frame 8 the long runs score RMSE 2653 / 2556 mm against
2447 / 2456 for the camera-plane setting, and on frames 8 and 9 the setting beats the toolbox's 400
iterations in RMSE, MAE, iRMSE and iMAE (2597 / 646 mm against 2888 / 716 for admm-wt, 2607 /
649 against 2785 / 700 for admm-wtct), as on the held-out object frame; most of that is the
biharmonic start, which the few iterations smooth. With every penalty at 10x instead, the MAE
rose above the toolbox's (object frame: 574 against 526 mm for admm-wt), the iterate drifting
off the samples before the data multiplier pulled it back.

Known gap. At low rates we score below the paper's Table III and below linear interpolation of the
same samples (150 iterations unless said; unknown="zero", rng 0): Art, 4-NN square, xi = 0.1: 29.15
dB (29.25 at 400 and at 1000 iterations) against 33.11 in Table III and 30.87 for ``linear``; Art
grid 0.1: 27.52 (linear 29.61, paper 28.95); Moebius knn 0.1: 30.87 (linear 31.74, paper 31.88);
Moebius grid 0.1: 29.00 (paper 28.72; Table III prints the same Grid and [13] rows for Moebius and
Rocks). At 0.2 we beat linear on knn (Art 34.62 against 33.58, 34.79 at 400 iterations; Moebius
35.25 against 34.42) but not on the grid (Art 29.79 against 31.17, Moebius 29.89 against 31.51).
Read against the toolbox's ADMM_outer.m / ADMM_inner.m and the ContourletSD sources, none of the
candidate causes differs from what is here, and none closes the gap when measured (Art knn 0.1): W1
and W2 are 1 everywhere but the lowpass, with no per-level weights; b is in [0, 1]; the TV
shrinkage is element-wise (anisotropic); the output is x, with no hard data step (putting the
samples back into x: 29.16); db2 with 2 levels and DFB levels (5, 6); the outer loop only
warm-starts from the coarser level, with 'nearest' coarse data (multiscale with
coarse_data="nearest": 29.26; initial=linear: 29.29); pyramid cutoff pi/3, transition pi/7,
decimation by 2 (Pyr_mode 2); the toolbox's squared TV residual in the penalty schedule: 29.20. Nor
do other weights or transforms: lambda2 x0 / x10 / x50: 28.22 / 29.85 / 29.35; lambda1 x0 / x10:
29.12 / 28.80; beta x0.25 / x4: 28.78 / 28.94; a zero-padded contourlet: 28.50; MATLAB's wavedec2 /
waverec2 with symmetric extension in place of our periodic, Parseval wavelet: 29.18; isotropic TV
(not the toolbox's): 29.15. Measured about the cause: the objective is higher at the truth (5.59,
TV 4.73) than at our minimiser (4.40, TV 3.71). At about 10 % samples the l1 + TV model prefers
isolated spikes at the samples on thin structures (Art's brushes) to the connected lines that
interpolation recovers. Resolution shifts the absolute numbers but not the ordering (Art decimated
by 2: 25.82, linear 26.87; pixel-doubled: 32.55, linear 34.00). The paper does not say what size it
ran at, and the toolbox's pyramid stops with an error unless the decimation divides the image size,
which 463 x 370 does not. The unknown (zero) pixels cost both methods about 1 dB (PSNR over valid
pixels only: 30.04 ADMM, 31.83 linear), and Table III averages 32 trials where these are one draw.

The cap is not the gap (``benchmarks/admm_convergence.py``, Art 370 x 463, 4-NN square, xi = 0.1,
rng 0, single scale): the penalties settle after about 50 iterations (mu 7.7e-3, rho 8.6e-4 /
9.5e-4, gamma 7.0e-2) and never decay again; the relative change first meets tol = 1e-5 at
iteration 1207; from 400 to 5000 iterations the objective falls 4.38820 -> 4.38426 (0.09 %) and
the PSNR stays at 29.25 dB. Fixed penalties (penalty_decay=1) trace the same path (29.25 dB at
400 and at 3000). Started from the l1-tv2 map of the same samples (31.20 dB, objective 5.058), the
ADMM leaves it for a lower objective (4.3844 after 2000 iterations) at 29.25 dB again. The model,
with these weights, prefers the worse map: the objective at the truth is 5.588.
"""


from __future__ import annotations

import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dataclasses import dataclass

from .._validate import check_choice, check_positive_int, check_positive_real
from ..limits import MAX_SOLVER_ITERATIONS, MAX_WAVELET_LEVELS
from ..acquisition import Acquisition
from ..options import OptionsRecord, option
from ..operators.wavelet import Wavelet2D
from .admm_multiscale import MIN_COARSE_SIDE, MULTISCALE_FACTORS, run, sample_images, sparsity_terms
from .admm_solver import ADMMSolver, SparsityTerm, objective
from .reconstructor import Reconstructor
from .result import Callback, ReconstructionInfo

__all__ = ["admm_wtct", "admm_wt", "admm_objective", "ADMMSolver", "SparsityTerm", "DEFAULTS", "WARM_STARTS",
           "MULTISCALE_FACTORS", "MIN_COARSE_SIDE", "AdmmWTOptions", "AdmmWTCTOptions", "ADMM_WT", "ADMM_WTCT"]

COARSE_DATA = ("block-mean", "nearest")
#: Where the iteration starts: [13]'s b (the samples, zero elsewhere), or the ``biharmonic``
#: reconstruction of the same samples (module docstring, "Warm start").
WARM_STARTS = ("samples", "biharmonic")
CONTOURLET_STEPS = ("inverse", "adjoint")
FAN_FILTERS = ("9-7", "ideal")

#: The authors' toolbox defaults (ADMM_inner.m): regularisation weights, initial penalties,
#: their schedule, and the stopping rule.
DEFAULTS: dict[str, float] = {
    "lambda1": 4e-5,
    "lambda2": 2e-4,
    "beta": 2e-3,
    "rho1": 1e-3,
    "rho2": 1e-3,
    "mu": 0.01,
    "gamma": 0.1,
    "penalty_decay": 0.95,
    "residual_growth": 1.2,
    "tol": 1e-5,
    "max_iterations": 400,
}


@dataclass(frozen=True)
class AdmmWTOptions(OptionsRecord):
    """The options of :func:`admm_wt` (``"admm-wt"``): its signature's defaults are these."""

    lambda1: float = option(DEFAULTS["lambda1"], check="positive", help="Weight of the wavelet term.")
    beta: float = option(DEFAULTS["beta"], check="positive", help="Weight of the TV term.")
    rho1: float = option(DEFAULTS["rho1"], check="positive", help="Penalty of the wavelet split.")
    mu: float = option(DEFAULTS["mu"], check="positive", help="Penalty of the TV split.")
    gamma: float = option(DEFAULTS["gamma"], check="positive", help="Penalty of the data split.")
    penalty_decay: float = option(DEFAULTS["penalty_decay"], check="positive", help="Penalty update factor.")
    residual_growth: float = option(DEFAULTS["residual_growth"], check="positive",
                                    help="Residual growth that triggers the penalty update.")
    tol: float = option(DEFAULTS["tol"], check="fraction", help="Relative-change stopping tolerance.")
    max_iterations: int = option(int(DEFAULTS["max_iterations"]), check="positive_int", maximum=MAX_SOLVER_ITERATIONS,
                                 help="Iteration cap per scale.")
    wavelet: str = option("db2", check="text", help="PyWavelets wavelet name.")
    wavelet_levels: int = option(2, check="positive_int", maximum=MAX_WAVELET_LEVELS, help="Wavelet levels.")
    multiscale: bool = option(False, check="flag", help="Coarse-to-fine driver (1/4, 1/2, 1).")
    coarse_data: str = option("block-mean", check="text", help="How the coarse scales see the data.")
    warm_start: str = option("samples", check="choice", choices=WARM_STARTS,
                             help="Start from the samples ([13]) or from the biharmonic fill of them.")
    initial: object = option(None, optional=True, cli=False, help="Starting depth (H, W); None: as warm_start says.")


@dataclass(frozen=True)
class AdmmWTCTOptions(AdmmWTOptions):
    """The options of :func:`admm_wtct` (``"admm-wtct"``): those of ADMM-WT and the contourlet's."""

    lambda2: float = option(DEFAULTS["lambda2"], check="positive", help="Weight of the contourlet term.")
    rho2: float = option(DEFAULTS["rho2"], check="positive", help="Penalty of the contourlet split.")
    dfb_levels: object = option((5, 6), cli=False, help="Directional filter bank levels per scale, coarse to fine.")
    fan_filters: str = option("9-7", check="text", help="Fan filters of the DFB: 9-7 or ideal.")
    contourlet_step: str = option("inverse", check="text", help="How the contourlet sub-problem is solved.")


_WT, _WTCT = AdmmWTOptions, AdmmWTCTOptions  # the signatures' defaults, read from the records


# -- public functions ----------------------------------------------------------------------------

def admm_wtct(acquisition: Acquisition, *, callback: Callback | None = None, lambda1: float = _WTCT.lambda1,
              lambda2: float = _WTCT.lambda2, beta: float = _WTCT.beta, rho1: float = _WTCT.rho1,
              rho2: float = _WTCT.rho2, mu: float = _WTCT.mu, gamma: float = _WTCT.gamma,
              penalty_decay: float = _WTCT.penalty_decay, residual_growth: float = _WTCT.residual_growth,
              tol: float = _WTCT.tol, max_iterations: int = _WTCT.max_iterations, wavelet: str = _WTCT.wavelet,
              wavelet_levels: int = _WTCT.wavelet_levels, dfb_levels: Iterable[int] = _WTCT.dfb_levels,  # type: ignore[assignment]
              fan_filters: str = _WTCT.fan_filters, contourlet_step: str = _WTCT.contourlet_step,
              multiscale: bool = _WTCT.multiscale, coarse_data: str = _WTCT.coarse_data,
              warm_start: str = _WTCT.warm_start, initial: ArrayLike | None = None) -> tuple[NDArray[np.float64], ReconstructionInfo]:
    """ADMM with wavelet + contourlet + TV regularisation [13] ("ADMM+WT+CT").

    Defaults are those of the authors' toolbox.

    Parameters
    ----------
    acquisition : Acquisition
        The samples to reconstruct from.
    callback : callable, optional
        ``callback(iteration, estimate, record)`` after every iteration; returning True stops
        the solver.
    lambda1, lambda2, beta : float
        Weights (>= 0) of the wavelet, contourlet and TV terms.
    rho1, rho2, mu, gamma : float
        Initial penalties (> 0) of u1 = Phi1 x, u2 = Phi2 x, r = x and v = D x.
    penalty_decay : float
        In (0, 1]: a penalty is multiplied by it whenever its residual grows by
        ``residual_growth`` or more.
    residual_growth : float
        The growth (>= 1) that decays a penalty.
    tol : float
        Relative-change tolerance (> 0).
    max_iterations : int
        Iterations per scale (>= 1).
    wavelet, wavelet_levels : str, int
        The orthonormal DWT (a PyWavelets name) and its levels.
    dfb_levels : sequence of int
        Directional levels of the ContourletSD transform, coarse to fine.
    fan_filters : {"9-7", "ideal"}
        The paper's 9-7 fans, or the ideal ones (a Parseval frame: the x-step is exact ADMM).
    contourlet_step : {"inverse", "adjoint"}
        What the x-step applies to the contourlet term (module docstring).
    multiscale : bool
        The 1/4, 1/2, 1 warm-started form.
    coarse_data : {"block-mean", "nearest"}
        How the samples are carried to a coarse scale.
    warm_start : {"samples", "biharmonic"}
        The start: [13]'s (the samples, zero elsewhere) or the ``biharmonic`` reconstruction of
        the same samples (its time counts in ``info.wall_s``); the same problem either way. Not
        with ``multiscale`` or ``initial``.
    initial : array_like, optional
        An (H, W) start in place of ``warm_start``'s; not with ``multiscale``.

    Returns
    -------
    depth : numpy.ndarray
        float64 (H, W) clipped to [0, 1].
    info : ReconstructionInfo
        Iterations over all scales, the objective at the returned map, wall time, whether the
        last scale met ``tol``, per-iteration history.

    Raises
    ------
    ValueError
        An option outside what is allowed (naming it).
    TypeError
        A callback that is not callable, or an option of the wrong type.
    """
    check_choice(contourlet_step, name="contourlet_step", choices=CONTOURLET_STEPS)
    check_choice(fan_filters, name="fan_filters", choices=FAN_FILTERS)
    dfb_levels = _check_dfb_levels(dfb_levels)
    options = _common_options(lambda1=lambda1, beta=beta, rho1=rho1, mu=mu, gamma=gamma,
                              penalty_decay=penalty_decay, residual_growth=residual_growth, tol=tol,
                              max_iterations=max_iterations, wavelet=wavelet, wavelet_levels=wavelet_levels,
                              multiscale=multiscale, coarse_data=coarse_data, warm_start=warm_start)
    options.update(lambda2=check_positive_real(lambda2, name="lambda2", allow_zero=True),
                   rho2=check_positive_real(rho2, name="rho2"), dfb_levels=dfb_levels,
                   fan_filters=fan_filters, contourlet_step=contourlet_step)
    return run("admm-wtct", acquisition, options, callback=callback, initial=initial)


def admm_wt(acquisition: Acquisition, *, callback: Callback | None = None, lambda1: float = _WT.lambda1,
            beta: float = _WT.beta, rho1: float = _WT.rho1, mu: float = _WT.mu, gamma: float = _WT.gamma,
            penalty_decay: float = _WT.penalty_decay, residual_growth: float = _WT.residual_growth,
            tol: float = _WT.tol, max_iterations: int = _WT.max_iterations, wavelet: str = _WT.wavelet,
            wavelet_levels: int = _WT.wavelet_levels, multiscale: bool = _WT.multiscale,
            coarse_data: str = _WT.coarse_data, warm_start: str = _WT.warm_start,
            initial: ArrayLike | None = None) -> tuple[NDArray[np.float64], ReconstructionInfo]:
    """ADMM with wavelet + TV regularisation ("ADMM-WT", the reconstruction of the paper's Fig. 8).

    The problem and options of :func:`admm_wtct` without the contourlet term (the toolbox's
    ADMM_WT.m); returns ``(depth, info)`` the same way.

    Parameters
    ----------
    acquisition : Acquisition
        The samples to reconstruct from.
    callback : callable, optional
        As for :func:`admm_wtct`.
    lambda1, beta, rho1, mu, gamma, penalty_decay, residual_growth, tol, max_iterations : float or int
        As for :func:`admm_wtct`.
    wavelet, wavelet_levels, multiscale, coarse_data, warm_start, initial
        As for :func:`admm_wtct`.

    Returns
    -------
    depth : numpy.ndarray
        float64 (H, W) clipped to [0, 1].
    info : ReconstructionInfo
        As for :func:`admm_wtct`.
    """
    options = _common_options(lambda1=lambda1, beta=beta, rho1=rho1, mu=mu, gamma=gamma,
                              penalty_decay=penalty_decay, residual_growth=residual_growth, tol=tol,
                              max_iterations=max_iterations, wavelet=wavelet, wavelet_levels=wavelet_levels,
                              multiscale=multiscale, coarse_data=coarse_data, warm_start=warm_start)
    return run("admm-wt", acquisition, options, callback=callback, initial=initial)


ADMM_WT = Reconstructor("admm-wt", admm_wt, AdmmWTOptions, "ADMM with wavelet + TV regularisation (the paper's Fig. 8).",
                        iterative=True)
ADMM_WTCT = Reconstructor("admm-wtct", admm_wtct, AdmmWTCTOptions,
                          "ADMM with wavelet + contourlet + TV regularisation [13].", iterative=True)


def admm_objective(acquisition: Acquisition, estimate: ArrayLike, *, method: str = "admm-wtct",
                   lambda1: float = _WTCT.lambda1, lambda2: float = _WTCT.lambda2, beta: float = _WTCT.beta,
                   wavelet: str = _WTCT.wavelet, wavelet_levels: int = _WTCT.wavelet_levels,
                   dfb_levels: Iterable[int] = _WTCT.dfb_levels,  # type: ignore[assignment]
                   fan_filters: str = _WTCT.fan_filters) -> float:
    """The objective ``method`` ("admm-wtct" or "admm-wt") minimises, evaluated at ``estimate``:
    1/2 ||S x - b||^2 + lambda1 ||W1 Phi1 x||_1 [+ lambda2 ||W2 Phi2 x||_1] + beta ||D x||_1,
    over the returned samples. Lets any depth map (an interpolation, the truth) be scored on the
    same scale as ``info.objective``.

    Parameters
    ----------
    acquisition : Acquisition
        The samples (S and b).
    estimate : array_like
        A finite (H, W) depth map.
    method : {"admm-wtct", "admm-wt"}
        Which objective.
    lambda1, lambda2, beta : float
        The term weights (>= 0), as for :func:`admm_wtct`.
    wavelet, wavelet_levels, dfb_levels, fan_filters
        The transforms, as for :func:`admm_wtct`.

    Returns
    -------
    float
        The objective at ``estimate``.

    Raises
    ------
    ValueError
        A bad option, or an ``estimate`` of the wrong shape or not finite.
    """
    check_choice(method, name="method", choices=("admm-wtct", "admm-wt"))
    check_choice(fan_filters, name="fan_filters", choices=FAN_FILTERS)
    options: dict[str, Any] = {"lambda1": check_positive_real(lambda1, name="lambda1", allow_zero=True),
               "lambda2": check_positive_real(lambda2, name="lambda2", allow_zero=True),
               "beta": check_positive_real(beta, name="beta", allow_zero=True),
               "wavelet": wavelet, "wavelet_levels": check_positive_int(wavelet_levels, name="wavelet_levels",
                                                                                  maximum=MAX_WAVELET_LEVELS),
               "dfb_levels": _check_dfb_levels(dfb_levels), "fan_filters": fan_filters,
               "contourlet_step": "inverse",
               "rho1": 1.0, "rho2": 1.0}
    mask, data = sample_images(acquisition)
    x = np.asarray(estimate, dtype=np.float64)
    if x.shape != mask.shape or not np.all(np.isfinite(x)):
        raise ValueError(f"estimate must be a finite array of the acquisition's shape {mask.shape}; "
                         f"got shape {x.shape}")
    terms = sparsity_terms(method, mask.shape, options)
    return objective(x, mask, data, terms, options["beta"])


def _common_options(*, lambda1: float, beta: float, rho1: float, mu: float, gamma: float, penalty_decay: float,
                    residual_growth: float, tol: float, max_iterations: int, wavelet: str, wavelet_levels: int,
                    multiscale: bool, coarse_data: str, warm_start: str) -> dict[str, Any]:
    penalty_decay = check_positive_real(penalty_decay, name="penalty_decay")
    if penalty_decay > 1.0:
        raise ValueError(f"penalty_decay must be in (0, 1]; got {penalty_decay!r}")
    residual_growth = check_positive_real(residual_growth, name="residual_growth")
    if residual_growth < 1.0:
        raise ValueError(f"residual_growth must be a real number >= 1; got {residual_growth!r}")
    if not isinstance(multiscale, (bool, np.bool_)):
        raise TypeError(f"multiscale must be True or False; got {multiscale!r}")
    check_choice(coarse_data, name="coarse_data", choices=COARSE_DATA)
    check_choice(warm_start, name="warm_start", choices=WARM_STARTS)
    if warm_start != "samples" and multiscale:
        raise ValueError(f"warm_start={warm_start!r} cannot be combined with multiscale=True: the multiscale "
                         "form warm-starts each scale from the coarser one")
    levels = check_positive_int(wavelet_levels, name="wavelet_levels", maximum=MAX_WAVELET_LEVELS)
    Wavelet2D((2 ** levels, 2 ** levels), wavelet=wavelet, levels=levels)  # validates the name
    return {
        "lambda1": check_positive_real(lambda1, name="lambda1", allow_zero=True),
        "beta": check_positive_real(beta, name="beta", allow_zero=True),
        "rho1": check_positive_real(rho1, name="rho1"),
        "mu": check_positive_real(mu, name="mu"),
        "gamma": check_positive_real(gamma, name="gamma"),
        "penalty_decay": penalty_decay,
        "residual_growth": residual_growth,
        "tol": check_positive_real(tol, name="tol"),
        "max_iterations": check_positive_int(max_iterations, name="max_iterations", maximum=MAX_SOLVER_ITERATIONS),
        "wavelet": wavelet,
        "wavelet_levels": levels,
        "multiscale": bool(multiscale),
        "coarse_data": coarse_data,
        "warm_start": warm_start,
    }


def _check_dfb_levels(dfb_levels: object) -> tuple[int, ...]:
    try:
        levels: tuple[object, ...] = tuple(dfb_levels)  # type: ignore[arg-type]  # not iterable: TypeError
    except TypeError:
        raise TypeError(f"dfb_levels must be a sequence of non-negative integers; got {dfb_levels!r}") from None
    ints = tuple(int(v) for v in levels if isinstance(v, numbers.Integral) and not isinstance(v, bool))
    if not levels or len(ints) != len(levels) or min(ints) < 0:
        raise ValueError(f"dfb_levels must be a non-empty sequence of non-negative integers; got {dfb_levels!r}")
    return ints
