"""The k-NN expanding sampler (Alg. 1): paper numbers, invariants and bad input."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import sparsescan as ss
from sparsescan.sampling.kernel.expand import OFFSETS, expand_representatives
from sparsescan.budget import eta_for, smallest_feasible_alpha


def fig6_scene():
    """25 x 25 with a raised square that the 8 x 8 pilot grid sees as a 4 x 4 block."""
    depth = np.full((25, 25), 0.2)
    depth[6:19, 6:19] = 0.8  # covers pilot rows/cols 7, 11, 14, 17
    return ss.scene_from_array(depth, name="fig6")


def random_scene(seed, shape=(60, 70)):
    rng = np.random.default_rng(seed)
    depth = np.clip(np.cumsum(rng.standard_normal(shape), axis=1) / 40 + 0.5, 0, 1)
    depth[rng.random(shape) < 0.02] = np.nan
    return ss.scene_from_array(depth)


def test_example_3_and_eq_29_30():
    assert eta_for(0.5, 4) == pytest.approx(0.25)
    assert eta_for(0.5, 8) == pytest.approx(0.125)


def test_fig6_example():
    acq = ss.sample(fig6_scene(), "knn", ratio=0.2, k=4, neighbourhood="square", alpha=0.5,
                    draw="deterministic", rng=0)
    assert acq.info["grid_rows"] == acq.info["grid_cols"] == 8   # 8 x 8 down-sampled x1
    assert acq.pilot_samples == 64
    assert acq.info["representatives_target"] == 16              # 16 representatives
    assert acq.pattern_code.sum() == 16 and acq.pattern_bits == 64
    assert acq.refined_samples == 64                               # 16 x 4, no overlap at step sqrt(10)
    # The representatives sit on the boundary of the raised block, never in its flat interior.
    reps = acq.pattern_code.reshape(8, 8)
    assert not reps[3:5, 3:5].any()


@pytest.mark.parametrize("k, shape", [(4, "square"), (4, "diamond"), (8, "8nn")])
def test_expansion_offsets(k, shape):
    selected = np.zeros((3, 3), dtype=bool)
    selected[1, 1] = True
    rows = cols = np.array([1, 4, 7])
    s2 = expand_representatives(selected, rows, cols, shape, (9, 9))
    got = {(i // 9 - 4, i % 9 - 4) for i in s2}
    assert got == set(OFFSETS[shape]) and len(s2) == k


def test_expansion_clips_at_borders_and_skips_pilot_and_duplicates():
    selected = np.ones((2, 2), dtype=bool)
    rows = cols = np.array([0, 2])
    s2 = expand_representatives(selected, rows, cols, "8nn", (3, 3))
    pilot = {0, 2, 6, 8}
    assert len(set(s2.tolist())) == len(s2)
    assert pilot.isdisjoint(s2.tolist())
    assert sorted(s2.tolist()) == [1, 3, 4, 5, 7]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), ratio=st.floats(0.05, 0.3), alpha=st.floats(0.35, 0.9),
       neighbourhood=st.sampled_from(["square", "diamond", "8nn"]),
       draw=st.sampled_from(["random", "deterministic"]))
def test_invariants(seed, ratio, alpha, neighbourhood, draw):
    k = len(OFFSETS[neighbourhood])
    if eta_for(alpha, k) > 1:
        alpha = 0.5 if k == 4 else 0.6
    scene = random_scene(seed % 7)
    acq = ss.sample(scene, "knn", ratio=ratio, k=k, neighbourhood=neighbourhood, alpha=alpha,
                    draw=draw, rng=seed)
    pilot = acq.indices[:acq.pilot_samples]
    refined = acq.indices[acq.pilot_samples:]
    assert np.unique(acq.indices).size == acq.samples                   # unique
    assert acq.indices.min() >= 0 and acq.indices.max() < scene.size    # in range
    assert set(pilot.tolist()).isdisjoint(refined.tolist())              # S1 and S2 exclusive
    assert acq.refined_samples <= k * acq.pattern_code.sum()
    assert acq.pattern_bits == acq.pilot_samples
    assert acq.memory_bits(8) == 8 * acq.samples + acq.pilot_samples
    again = ss.sample(scene, "knn", ratio=ratio, k=k, neighbourhood=neighbourhood, alpha=alpha,
                      draw=draw, rng=seed)
    assert np.array_equal(acq.indices, again.indices)                    # deterministic under a seed
    np.testing.assert_array_equal(acq.values, scene.depth.ravel()[acq.indices])


def test_count_is_near_the_budget_on_a_large_image():
    scene = random_scene(3, shape=(370, 463))
    achieved = [ss.sample(scene, "knn", ratio=0.2, rng=s).ratio_achieved for s in range(5)]
    assert abs(np.mean(achieved) - 0.2) < 0.01


def test_additive_mode_fig8():
    scene = random_scene(1, shape=(120, 140))
    base = ss.sample(scene, "grid", ratio=0.1)
    acq = ss.sample(scene, "knn-additive", pilot_ratio=0.1, extra_ratio=0.03, k=4,
                    neighbourhood="diamond", rng=2, draw="deterministic")
    assert np.array_equal(acq.indices[:acq.pilot_samples], base.indices)
    assert acq.refined_samples == pytest.approx(0.03 * scene.size, rel=0.1)


def test_infeasible_eta_names_the_smallest_feasible_alpha():
    scene = random_scene(0)
    with pytest.raises(ValueError, match=r"infeasible.*0\.2"):
        ss.sample(scene, "knn", ratio=0.2, k=4, alpha=0.1)
    assert smallest_feasible_alpha(8) == pytest.approx(1 / 9)


@pytest.mark.parametrize("kwargs, message", [
    (dict(k=5), "k must be one of 4, 8"),
    (dict(k=4, neighbourhood="hexagon"), "neighbourhood"),
    (dict(k=8, neighbourhood="square"), "k=8"),
    (dict(alpha=0.0), "alpha"),
    (dict(alpha=1.0), "alpha"),
    (dict(ratio=1.2), "ratio"),
    (dict(engine="gpu"), "engine"),
    (dict(draw="best"), "draw"),
])
def test_bad_parameters(kwargs, message):
    params = dict(ratio=0.2) | kwargs
    with pytest.raises(ValueError, match=message):
        ss.sample(random_scene(0), "knn", **params)


@pytest.mark.parametrize("old, new", [("shape", "neighbourhood"), ("representatives", "draw")])
def test_old_keywords_are_deprecated_aliases(old, new):
    value = {"neighbourhood": "diamond", "draw": "deterministic"}[new]
    with pytest.warns(DeprecationWarning, match=f"{old}= is deprecated.*use {new}="):
        through_sample = ss.sample(random_scene(0), "knn", ratio=0.2, rng=1, **{old: value})
    entry = ss.SAMPLERS["knn"]
    with pytest.warns(DeprecationWarning, match=f"{old}= is deprecated since sparsescan 0.2.0 and will be removed"):
        record = entry.options_from({"ratio": 0.2, old: value})
    direct = entry.run(ss.SimulatedLidar(random_scene(0)), record, 1)
    current = ss.sample(random_scene(0), "knn", ratio=0.2, rng=1, **{new: value})
    for acq in (through_sample, direct):
        np.testing.assert_array_equal(acq.indices, current.indices)
        assert acq.params[new] == value and old not in acq.params
    with pytest.raises(ValueError, match=f"give {new}= only"):
        ss.sample(random_scene(0), "knn", ratio=0.2, **{old: value, new: value})


def test_no_returns_come_back_as_nan_and_are_survived():
    depth = np.full((50, 50), np.nan)
    depth[:, :25] = 0.3
    depth[0, 0] = 0.9
    acq = ss.sample(ss.scene_from_array(depth), "knn", ratio=0.2, rng=0)
    assert np.isnan(acq.values).any() and np.isfinite(acq.values).any()
    assert acq.summary()["no_returns"] == int(np.isnan(acq.values).sum())


def far_scene_with_no_returns(name, fraction, radius):
    """A synthetic scene moved far (depth 0.6-0.9, an outdoor background) with no-return cells
    of radius 1..``radius`` pixels covering ``fraction`` of it (issue 23 item 6)."""
    depth = 0.6 + 0.3 * ss.load_scene(f"{name}?shape=96x128").depth
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:96, 0:128]
    unknown = np.zeros(depth.shape, bool)
    while unknown.mean() < fraction:
        cy, cx, r = rng.integers(0, 96), rng.integers(0, 128), rng.integers(1, radius + 1)
        unknown |= (yy - cy) ** 2 + (xx - cx) ** 2 < r * r
    depth[unknown] = np.nan
    return ss.scene_from_array(depth, name=f"{name}, far, {fraction:.0%} no returns")


def knn_and_grid_psnr(scene, method, engine=None):
    from sparsescan.metrics import psnr
    from sparsescan.reconstruct import reconstruct

    def score(sampler, seed):
        options = {"engine": engine} if sampler == "knn" else {}
        estimate, _ = reconstruct(ss.sample(scene, sampler, ratio=0.2, rng=seed, **options), method=method)
        return psnr(np.clip(estimate, 0, 1), scene.depth, mask=scene.valid)

    return float(np.mean([score("knn", seed) for seed in (1, 2, 3)])), score("grid", 0)


@pytest.mark.parametrize("name, fraction, radius", [("synthetic/planes", 0.3, 3), ("synthetic/planes", 0.5, 4),
                                                    ("synthetic/ellipse", 0.5, 4)])
@pytest.mark.parametrize("engine", ["native", "numpy"])
def test_knn_is_at_or_above_the_grid_where_many_samples_return_nothing(name, fraction, radius, engine):
    # With a no-return counted as depth 0, every unknown cell's edge was the largest gradient of
    # the frame: the refinement landed on unknown pixels about as often as they occur and scored
    # 0.3-1.0 dB below the grid on these scenes (biharmonic and l1-tv2 alike).
    if engine == "native":
        pytest.importorskip("sparsescan._native")
    scene = far_scene_with_no_returns(name, fraction, radius)
    knn, grid = knn_and_grid_psnr(scene, "biharmonic", engine)
    assert knn >= grid, (knn, grid)
    acquisition = ss.sample(scene, "knn", ratio=0.2, rng=1, engine=engine)
    if math.isfinite(acquisition.info["tau"]):
        # Not where the budget exceeds the gradient's support (tau = inf, the ellipse): there
        # the rest is spread evenly over the flat pixels, unknown ones included (§4).
        refined = acquisition.stages[1].indices
        on_unknown = float((~scene.valid).ravel()[refined].mean())
        assert on_unknown < 0.5 * (~scene.valid).mean(), on_unknown


def test_knn_is_above_the_grid_on_the_kitti_range_image(data_dir):
    # 10.6 % of its cells are no-returns (the sky above the car and dark surfaces).
    scene = ss.load_scene("kitti/000000/range", data_dir=data_dir)
    for method in ("l1-tv2", "biharmonic"):
        knn, grid = knn_and_grid_psnr(scene, method)
        assert knn >= grid + 0.5, (method, knn, grid)


def test_unknown_sampler_and_wrong_scene_type():
    with pytest.raises(ValueError, match="method must be one of"):
        ss.sample(random_scene(0), "poisson", ratio=0.1)
    with pytest.raises(TypeError, match="Scene"):
        ss.sample(np.zeros((10, 10)), "grid", ratio=0.1)
    with pytest.raises(ValueError, match="does not take"):
        ss.sample(random_scene(0), "grid", ratio=0.1, alpha=0.3)


@pytest.mark.parametrize("sampler", ["random", "oracle"])
def test_other_samplers_meet_the_budget_and_store_the_full_map(sampler):
    scene = random_scene(2, shape=(200, 200))
    acq = ss.sample(scene, sampler, ratio=0.15, rng=4)
    assert abs(acq.ratio_achieved - 0.15) < 0.01
    assert acq.pattern_bits == scene.size


def test_oracle_concentrates_on_edges():
    depth = np.full((100, 100), 0.2)
    depth[:, 50:] = 0.9
    acq = ss.sample(ss.scene_from_array(depth), "oracle", ratio=0.015, rng=0)  # 150 < 200 edge pixels
    cols = acq.indices % 100
    assert np.mean(np.abs(cols - 49.5) < 2) > 0.9
    assert math.isfinite(acq.info["tau"])


@pytest.mark.parametrize("solver", ["exact", "bisection", "fixed"])
def test_every_tau_solver_runs_on_both_engines_with_the_same_pattern(solver):
    from sparsescan.engine import native_available

    scene = random_scene(4, shape=(90, 120))
    engines = ["numpy", "native"] if native_available() else ["numpy"]
    patterns = [ss.sample(scene, "knn", ratio=0.2, solver=solver, rng=11, engine=e) for e in engines]
    assert abs(patterns[0].ratio_achieved - 0.2) < 0.03
    for other in patterns[1:]:
        np.testing.assert_array_equal(other.indices, patterns[0].indices)


def test_oracle_engines_agree_and_streaming_sampler_is_registered():
    from sparsescan.engine import native_available

    scene = random_scene(5, shape=(80, 90))
    if native_available():
        numpy_acq = ss.sample(scene, "oracle", ratio=0.1, rng=3, engine="numpy")
        native_acq = ss.sample(scene, "oracle", ratio=0.1, rng=3, engine="native")
        np.testing.assert_array_equal(numpy_acq.indices, native_acq.indices)
    streamed = ss.sample(scene, "knn-streaming", ratio=0.2, rng=3)
    assert streamed.pattern_kind == "representatives" and streamed.samples > streamed.pilot_samples
