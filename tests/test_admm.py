"""ADMM WT+CT / WT [13]: exact sub-steps, convergence, quality, NaN handling, callback, multiscale."""

import numpy as np
import pytest

from sparsescan.acquisition import Acquisition
from sparsescan.data import synthetic
from sparsescan.metrics import psnr
from sparsescan.operators.differences import PeriodicGradient
from sparsescan.operators.wavelet import Wavelet2D
from sparsescan.reconstruct import reconstruct
from sparsescan.reconstruct import admm
from sparsescan.reconstruct.admm import ADMMSolver, SparsityTerm, admm_objective, admm_wt, admm_wtct
from sparsescan.reconstruct.admm_multiscale import coarsen, upsample
from sparsescan.reconstruct.admm_solver import FourierSolver, shrink_step


def acquisition_of(truth, ratio, *, seed=0, nan_at=()):
    """Uniform random samples of ``truth`` drawn here, so the tests do not depend on a sampler."""
    size = truth.size
    indices = np.sort(np.random.default_rng(seed).choice(size, int(round(ratio * size)), replace=False))
    values = truth.ravel()[indices].astype(float)
    values[list(nan_at)] = np.nan
    return Acquisition(shape=truth.shape, indices=indices, values=values, stages=(), sampler="test",
                       ratio_target=ratio)


def planes(shape, seed):
    return np.nan_to_num(synthetic.piecewise_planar(shape, seed=seed).depth)


def contourlet_or_skip():
    return pytest.importorskip("sparsescan.operators.contourlet")


# --- exact sub-steps -----------------------------------------------------------------------------

@pytest.mark.parametrize("shape", [(12, 17), (17, 12), (16, 16), (1, 9)])
def test_fourier_solver_solves_the_x_step_system(shape):
    difference = PeriodicGradient(shape)
    solver = FourierSolver(difference)
    rhs = np.random.default_rng(0).standard_normal(shape)
    x = solver.solve(rhs, 0.012, 0.1)
    residual = 0.012 * x + 0.1 * difference.adjoint(difference.forward(x)) - rhs
    assert np.max(np.abs(residual)) < 1e-12


def test_fourier_solver_puts_the_cheap_axis_first():
    # 463 is prime, 370 = 2 * 5 * 37: the real transform should run along the 370 axis.
    assert FourierSolver(PeriodicGradient((370, 463))).axes == (1, 0)
    assert FourierSolver(PeriodicGradient((463, 370))).axes == (0, 1)


def test_shrink_step_matches_the_textbook_updates():
    gen = np.random.default_rng(1)
    analysed, multiplier = gen.standard_normal(50), gen.standard_normal(50)
    penalty, threshold, low = 0.3, 0.7, slice(0, 5)
    u, scaled = np.empty(50), multiplier / penalty
    residual = shrink_step(analysed, u, scaled, threshold, low, np.empty(50))
    shifted = analysed + multiplier / penalty
    expected = np.sign(shifted) * np.maximum(np.abs(shifted) - threshold, 0.0)
    expected[low] = shifted[low]
    np.testing.assert_allclose(u, expected, atol=1e-14)
    np.testing.assert_allclose(penalty * scaled, multiplier - penalty * (expected - analysed), atol=1e-13)
    assert residual == pytest.approx(np.linalg.norm(expected - analysed), rel=1e-12)


def _reference_admm_wt(mask, b, iterations, *, lam=4e-5, beta=2e-3):
    """ADMM-WT written out plainly: unscaled multipliers, full-size FFT, the toolbox's schedule."""
    shape = mask.shape
    wavelet, difference = Wavelet2D(shape), PeriodicGradient(shape)
    low = wavelet.lowpass_slice
    rho, mu, gamma = 1e-3, 0.01, 0.1
    gram = difference.gram_symbol(half=False)
    x = np.where(mask, b, 0.0)
    r, u, v = x.copy(), wavelet.forward(x), difference.forward(x)
    w, y, z = np.zeros(shape), np.zeros_like(u), np.zeros_like(v)
    old = [0.0, 0.0, 0.0]
    history = []
    for _ in range(iterations):
        rhs = mu * r - w + wavelet.adjoint(rho * u - y) + difference.adjoint(gamma * v - z)
        x = np.real(np.fft.ifft2(np.fft.fft2(rhs) / (mu + rho + gamma * gram)))
        wx, dx = wavelet.forward(x), difference.forward(x)
        s = wx + y / rho
        u = np.sign(s) * np.maximum(np.abs(s) - lam / rho, 0.0)
        u[low] = s[low]
        r = (mask * b + w + mu * x) / (mask + mu)
        t = dx + z / gamma
        v = np.sign(t) * np.maximum(np.abs(t) - beta / gamma, 0.0)
        w = w - mu * (r - x)
        y = y - rho * (u - wx)
        z = z - gamma * (v - dx)
        new = [np.linalg.norm(r - x), np.linalg.norm(u - wx), np.linalg.norm(v - dx)]
        mu *= 0.95 if new[0] >= 1.2 * old[0] else 1.0
        rho *= 0.95 if new[1] >= 1.2 * old[1] else 1.0
        gamma *= 0.95 if new[2] >= 1.2 * old[2] else 1.0
        old = new
        history.append((mu, rho, gamma))
    return x, history


def test_solver_matches_a_plain_reference_implementation():
    truth = planes((24, 36), seed=6)
    acq = acquisition_of(truth, 0.3)
    mask = acq.mask
    b = np.zeros(truth.size)
    b[acq.indices] = acq.values
    reference, penalties = _reference_admm_wt(mask, b.reshape(truth.shape), 60)
    depth, info = admm_wt(acq, max_iterations=60, tol=1e-300)
    assert info.iterations == 60
    np.testing.assert_allclose(depth, np.clip(reference, 0.0, 1.0), atol=1e-10)
    ours = [(h["mu"], h["rho_wavelet"], h["gamma"]) for h in info.history]
    np.testing.assert_allclose(ours, penalties, rtol=1e-12)
    assert len({p for p in penalties}) > 3  # the schedule did act during these iterations


def _random_state(solver, gen):
    solver.r = gen.standard_normal(solver.shape)
    solver.w = gen.standard_normal(solver.shape) * 0.01
    solver.u = [gen.standard_normal(c.shape) for c in solver.coefficients]
    solver.y = [gen.standard_normal(c.shape) * 0.001 for c in solver.coefficients]
    solver.v = gen.standard_normal(solver.v.shape)
    solver.z = gen.standard_normal(solver.v.shape) * 0.01


def _x_step_gradient(solver, before, x, *, adjoints, image_domain=()):
    """Gradient at x of the x-subproblem of the augmented Lagrangian, from the state ``before``.

    A term named in ``image_domain`` is coupled as rho/2 ||x - Phi^+(u - y/rho)||^2 (Phi^+ its
    x-step synthesis); any other as rho/2 ||Phi x - u + y/rho||^2, with ``adjoints[name]`` = Phi^T.
    """
    r, w, u, y, v, z, mu, gamma, penalties = before
    difference = solver.difference
    gradient = mu * (x - r) + w + gamma * difference.adjoint(difference.forward(x) - v) + difference.adjoint(z)
    for term, u_l, y_l, rho in zip(solver.terms, u, y, penalties):
        if term.name in image_domain:
            gradient += rho * (x - term.synthesis(u_l - y_l / rho))
        else:
            gradient += adjoints[term.name](rho * (term.analysis(x) - u_l) + y_l)
    return gradient


def _snapshot(solver):
    return (solver.r.copy(), solver.w.copy(), [a.copy() for a in solver.u], [a.copy() for a in solver.y],
            solver.v.copy(), solver.z.copy(), solver.mu, solver.gamma, [t.penalty for t in solver.terms])


def _solver(shape, terms, seed=0):
    gen = np.random.default_rng(seed)
    mask = gen.random(shape) < 0.3
    return ADMMSolver(mask, gen.random(shape), terms, beta=2e-3, mu=0.01, gamma=0.1, penalty_decay=0.95,
                      residual_growth=1.2), gen


@pytest.mark.parametrize("second", ["sym4 wavelet", "ideal-fan contourlet"])
def test_x_step_is_exact_with_parseval_transforms(second):
    shape = (32, 32)
    first = Wavelet2D(shape, wavelet="db2")
    if second == "sym4 wavelet":
        other = Wavelet2D(shape, wavelet="sym4", levels=3)
    else:
        other = contourlet_or_skip().ContourletSD(shape, dfb_levels=(2, 3), fan_filters="ideal")
    terms = [SparsityTerm("wavelet", first, first.adjoint, 4e-5, 1e-3, first.lowpass_slice),
             SparsityTerm("second", other, other.adjoint, 2e-4, 2e-3, other.lowpass_slice)]
    solver, gen = _solver(shape, terms)
    _random_state(solver, gen)
    before = _snapshot(solver)
    solver.step()
    gradient = _x_step_gradient(solver, before, solver.x,
                                adjoints={"wavelet": first.adjoint, "second": other.adjoint})
    assert np.max(np.abs(gradient)) < 1e-12


def test_x_step_with_the_contourlet_inverse_is_exact_for_the_image_domain_coupling():
    contourlet_module = contourlet_or_skip()
    shape = (32, 32)
    wavelet = Wavelet2D(shape)
    contourlet = contourlet_module.ContourletSD(shape, dfb_levels=(2, 3))
    terms = [SparsityTerm("wavelet", wavelet, wavelet.adjoint, 4e-5, 1e-3, wavelet.lowpass_slice),
             SparsityTerm("contourlet", contourlet, contourlet.inverse, 2e-4, 1e-3,
                          contourlet.lowpass_slice)]
    solver, gen = _solver(shape, terms)
    _random_state(solver, gen)
    before = _snapshot(solver)
    solver.step()
    adjoints = {"wavelet": wavelet.adjoint, "contourlet": contourlet.adjoint}
    exact = _x_step_gradient(solver, before, solver.x, adjoints=adjoints, image_domain={"contourlet"})
    assert np.max(np.abs(exact)) < 1e-12
    # The coefficient-domain subproblem is the one only approximated: its gradient is not zero.
    approximate = _x_step_gradient(solver, before, solver.x, adjoints=adjoints)
    assert np.max(np.abs(approximate)) > 1e-6


# --- convergence ---------------------------------------------------------------------------------

def test_admm_wt_converges_to_tolerance_and_minimises_its_objective():
    truth = planes((32, 48), seed=1)
    acq = acquisition_of(truth, 0.3)
    depth, info = admm_wt(acq, max_iterations=6000)
    assert info.converged and info.iterations < 6000
    assert info.history[-1]["relative_change"] <= 1e-5
    objectives = [h["objective"] for h in info.history]
    assert objectives[-1] < 0.3 * objectives[0]
    # Late iterations only polish: the objective stays within 0.01 % of its best value.
    assert objectives[-1] <= min(objectives) * (1 + 1e-4)
    # A minimiser scores no worse than other candidates: linear interpolation and the truth itself.
    linear, _ = reconstruct(acq, method="linear")
    assert info.objective < admm_objective(acq, linear, method="admm-wt")
    assert info.objective < admm_objective(acq, truth, method="admm-wt")
    assert info.objective == pytest.approx(admm_objective(acq, depth, method="admm-wt"), rel=1e-12)


def test_admm_wtct_converges_and_minimises_its_objective_with_either_contourlet_step():
    contourlet_or_skip()
    truth = planes((32, 48), seed=1)
    acq = acquisition_of(truth, 0.3)
    linear, _ = reconstruct(acq, method="linear")
    bounds = (admm_objective(acq, linear), admm_objective(acq, truth))
    reached = {}
    for step in ("inverse", "adjoint"):
        depth, info = admm_wtct(acq, tol=1e-4, max_iterations=2000, contourlet_step=step)
        assert info.converged and info.history[-1]["relative_change"] <= 1e-4
        objectives = [h["objective"] for h in info.history]
        assert objectives[-1] < 0.3 * objectives[0]
        assert info.objective < min(bounds)
        assert info.method == "admm-wtct" and info.options["contourlet_step"] == step
        reached[step] = info.objective
    # Two readings of the nearly tight x-step, one minimiser: measured 0.05 % apart.
    assert reached["inverse"] == pytest.approx(reached["adjoint"], rel=2e-3)


# --- quality -------------------------------------------------------------------------------------

@pytest.mark.parametrize("method,margin_db", [("admm-wt", 0.5), ("admm-wtct", 1.0)])
def test_beats_linear_interpolation_on_a_piecewise_planar_scene_at_20_percent(method, margin_db):
    if method == "admm-wtct":
        contourlet_or_skip()
    truth = planes((96, 128), seed=1)
    acq = acquisition_of(truth, 0.2)
    depth, info = reconstruct(acq, method=method)
    linear, _ = reconstruct(acq, method="linear")
    assert psnr(depth, truth) > psnr(linear, truth) + margin_db
    assert depth.dtype == np.float64 and depth.shape == truth.shape
    assert depth.min() >= 0.0 and depth.max() <= 1.0
    assert info.method == method and info.wall_s > 0 and info.iterations == len(info.history)


# --- data term, callback, options ----------------------------------------------------------------

def test_no_return_samples_are_left_out_of_the_data_term():
    truth = planes((32, 32), seed=3)
    with_nan = acquisition_of(truth, 0.3, nan_at=(3, 10, 50))
    keep = np.isfinite(with_nan.values)
    without = Acquisition(shape=truth.shape, indices=with_nan.indices[keep], values=with_nan.values[keep],
                          stages=(), sampler="test", ratio_target=0.3)
    depth_nan, info_nan = admm_wt(with_nan, max_iterations=50)
    depth_without, info_without = admm_wt(without, max_iterations=50)
    np.testing.assert_array_equal(depth_nan, depth_without)
    assert info_nan.objective == info_without.objective
    # Had the no-returns been read as a depth (0, as an unknown Middlebury pixel), the map would move.
    zeroed = Acquisition(shape=truth.shape, indices=with_nan.indices, values=np.nan_to_num(with_nan.values),
                         stages=(), sampler="test", ratio_target=0.3)
    assert np.max(np.abs(admm_wt(zeroed, max_iterations=50)[0] - depth_nan)) > 1e-3


def test_callback_sees_every_iteration_and_can_stop():
    acq = acquisition_of(planes((24, 24), seed=0), 0.3)
    seen = []

    def callback(iteration, estimate, record):
        seen.append((iteration, estimate.shape, record["objective"], record["relative_change"]))
        return iteration == 3

    depth, info = admm_wt(acq, callback=callback)
    assert [s[0] for s in seen] == [1, 2, 3]
    assert all(s[1] == (24, 24) and np.isfinite(s[2]) for s in seen)
    assert info.iterations == 3 and not info.converged
    seen.clear()
    admm_wt(acq, callback=callback, max_iterations=2)
    assert [s[0] for s in seen] == [1, 2]


def test_no_returned_sample_is_refused():
    acq = Acquisition(shape=(8, 8), indices=np.array([1, 2]), values=np.array([np.nan, np.nan]), stages=(),
                      sampler="test", ratio_target=0.03)
    with pytest.raises(ValueError, match="no returned sample"):
        admm_wt(acq)


@pytest.mark.parametrize("option,value,message", [
    ("lambda1", -1.0, "lambda1 must be a finite real number >= 0"),
    ("beta", float("nan"), "beta must be a finite real number >= 0"),
    ("mu", 0.0, "mu must be a finite real number > 0"),
    ("tol", 0.0, "tol must be a finite real number > 0"),
    ("max_iterations", 0, r"max_iterations must be an integer in \[1, 100000\]"),
    ("penalty_decay", 1.5, r"penalty_decay must be in \(0, 1\]"),
    ("residual_growth", 0.5, "residual_growth must be a real number >= 1"),
    ("coarse_data", "bilinear", "coarse_data must be one of"),
    ("warm_start", "linear", "warm_start must be one of 'samples', 'biharmonic'"),
    ("wavelet", "bior2.2", "wavelet must be orthogonal"),
    ("wavelet_levels", 0, r"wavelet_levels must be an integer in \[1, 12\]"),
])
def test_options_are_validated(option, value, message):
    acq = acquisition_of(planes((16, 16), seed=0), 0.3)
    with pytest.raises(ValueError, match=message):
        admm_wt(acq, **{option: value})


def test_wtct_only_options_are_validated():
    acq = acquisition_of(planes((16, 16), seed=0), 0.3)
    with pytest.raises(ValueError, match="contourlet_step must be one of"):
        admm_wtct(acq, contourlet_step="transpose")
    with pytest.raises(ValueError, match="fan_filters must be one of"):
        admm_wtct(acq, fan_filters="pkva")
    with pytest.raises(ValueError, match="dfb_levels must be"):
        admm_wtct(acq, dfb_levels=(5, -1))
    with pytest.raises(ValueError, match="lambda2 must be"):
        admm_wtct(acq, lambda2=-2.0)
    with pytest.raises(TypeError, match="multiscale must be True or False"):
        admm_wt(acq, multiscale="yes")
    with pytest.raises(ValueError, match="initial must be a finite array"):
        admm_wt(acq, initial=np.zeros((4, 4)))
    with pytest.raises(ValueError, match="initial cannot be combined with multiscale"):
        admm_wt(acq, initial=np.zeros((16, 16)), multiscale=True)
    with pytest.raises(ValueError, match="warm_start='biharmonic' cannot be combined with multiscale"):
        admm_wt(acq, warm_start="biharmonic", multiscale=True)
    with pytest.raises(ValueError, match="initial and warm_start='biharmonic' name two starts"):
        admm_wt(acq, warm_start="biharmonic", initial=np.zeros((16, 16)))


def test_initial_warm_start_is_used():
    truth = planes((32, 32), seed=4)
    acq = acquisition_of(truth, 0.3)
    _, cold = admm_wt(acq, max_iterations=5)
    _, warm = admm_wt(acq, max_iterations=5, initial=truth)
    assert warm.history[0]["objective"] < cold.history[0]["objective"]


@pytest.mark.parametrize("method,iterations", [("admm-wt", 6000), ("admm-wtct", 300)])
def test_biharmonic_warm_start_converges_to_the_same_minimiser(method, iterations):
    """The problem is convex: the biharmonic start ends where [13]'s start ends (measured 1e-5
    apart for admm-wt converged to tol, 1e-4 for admm-wtct at 300 iterations), from a start far
    nearer the minimum."""
    if method == "admm-wtct":
        contourlet_or_skip()
    truth = planes((32, 48), seed=1)
    acq = acquisition_of(truth, 0.3)
    run = {"admm-wt": admm_wt, "admm-wtct": admm_wtct}[method]
    _, cold = run(acq, max_iterations=iterations)
    _, warm = run(acq, max_iterations=iterations, warm_start="biharmonic")
    assert warm.options["warm_start"] == "biharmonic" and cold.options["warm_start"] == "samples"
    if method == "admm-wt":
        assert warm.converged and cold.converged
    assert warm.objective == pytest.approx(cold.objective, rel=1e-3)
    fill, _ = reconstruct(acq, method="biharmonic")
    assert admm_objective(acq, fill, method=method) < 0.5 * cold.history[0]["objective"]


def test_biharmonic_warm_start_with_the_camera_plane_penalties_descends_sooner():
    """The camera-plane setting (its penalties, from the biharmonic fill) is lower after every one
    of its first 20 iterations than [13]'s start with the toolbox's penalties."""
    from sparsescan.completion import CAMERA_PLANE_DEFAULTS

    truth = planes((32, 48), seed=1)
    acq = acquisition_of(truth, 0.3)
    setting = {k: v for k, v in CAMERA_PLANE_DEFAULTS["admm-wt"].items() if k != "max_iterations"}
    _, cold = admm_wt(acq, max_iterations=20)
    _, warm = admm_wt(acq, max_iterations=20, **setting)
    for before, after in zip(cold.history, warm.history):
        assert after["objective"] < before["objective"]


def test_camera_plane_defaults_start_from_the_biharmonic_fill():
    from sparsescan.completion import CAMERA_PLANE_DEFAULTS, complete_depth

    truth = 5.0 + 20.0 * planes((40, 64), seed=2)
    sparse = np.full(truth.shape, np.nan)
    sparse[::4, ::3] = truth[::4, ::3]
    for method in ("admm-wt", "admm-wtct"):
        if method == "admm-wtct":
            contourlet_or_skip()
        dense, info = complete_depth(sparse, reconstructor=method)
        defaults = CAMERA_PLANE_DEFAULTS[method]
        assert info.options["warm_start"] == "biharmonic"
        assert info.iterations == defaults["max_iterations"]
        assert info.options["mu"] == defaults["mu"] and info.options["gamma"] == defaults["gamma"]
        assert np.isfinite(dense).all() and dense.min() >= np.nanmin(sparse) - 1e-9
        # What the caller says wins over the camera-plane default.
        _, told = complete_depth(sparse, reconstructor=method, max_iterations=2, warm_start="samples")
        assert told.iterations == 2 and told.options["warm_start"] == "samples"


# --- multiscale ----------------------------------------------------------------------------------

def test_coarsen_block_mean_and_nearest():
    mask = np.zeros((4, 5), dtype=bool)
    data = np.zeros((4, 5))
    mask[0, 0], data[0, 0] = True, 0.2
    mask[1, 1], data[1, 1] = True, 0.4
    mask[3, 4], data[3, 4] = True, 0.9
    coarse_mask, coarse_data = coarsen(mask, data, 2, "block-mean")
    np.testing.assert_array_equal(coarse_mask, [[True, False, False], [False, False, True]])
    np.testing.assert_allclose(coarse_data[coarse_mask], [0.3, 0.9])
    near_mask, near_data = coarsen(mask, data, 2, "nearest")  # pixels (1, 1), (1, 3), (1, 4), (3, ...)
    np.testing.assert_array_equal(near_mask, [[True, False, False], [False, False, True]])
    np.testing.assert_allclose(near_data[near_mask], [0.4, 0.9])


def test_upsample_keeps_constants_and_aligns_centres():
    np.testing.assert_allclose(upsample(np.full((5, 7), 0.4), (10, 13)), 0.4)
    ramp = np.add.outer(np.arange(6.0), np.zeros(4))
    fine = upsample(ramp, (12, 8))
    # Pixel-centre alignment: fine row i sits at coarse row (i + 0.5) / 2 - 0.5; bilinear is exact
    # on a ramp inside, and holds the border value outside the outermost centres.
    np.testing.assert_allclose(fine[1:-1, 0], (np.arange(1, 11) + 0.5) / 2 - 0.5, atol=1e-12)
    assert fine[0, 0] == 0.0 and fine[-1, 0] == 5.0


@pytest.mark.parametrize("coarse_data", ["block-mean", "nearest"])
def test_multiscale_runs_coarse_to_fine_and_warm_starts(coarse_data):
    truth = planes((128, 128), seed=5)
    acq = acquisition_of(truth, 0.2)
    _, single = admm_wt(acq, max_iterations=60)
    depth, multi = admm_wt(acq, max_iterations=60, multiscale=True, coarse_data=coarse_data)
    scales = [h["scale"] for h in multi.history]
    assert scales[0] == 0.25 and scales[-1] == 1.0 and scales == sorted(scales)
    assert multi.options["scales"] == (0.25, 0.5, 1.0)
    full = [h for h in multi.history if h["scale"] == 1.0]
    # Warm-started from 1/2, the full scale is far ahead of the samples-only start after as many
    # iterations (measured: 0.68 / 0.89 against 2.49 after 20).
    assert full[20]["objective"] < 0.5 * single.history[20]["objective"]
    assert multi.objective <= single.objective * 1.01
    assert depth.shape == truth.shape


def test_multiscale_skips_scales_too_small_to_help():
    acq = acquisition_of(planes((64, 80), seed=0), 0.3)
    _, info = admm_wt(acq, multiscale=True, max_iterations=10)
    # 64 / 4 = 16 < MIN_COARSE_SIDE: the 1/4 scale is left out, 1/2 (32 rows) kept.
    assert info.options["scales"] == (0.5, 1.0)
    assert 64 / 4 < admm.MIN_COARSE_SIDE <= 64 / 2
