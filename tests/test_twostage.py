"""Two-stage sampling [13]: budget, stages and timing, where the refinement goes, the RGB guide."""

import numpy as np
import pytest

from sparsescan import sampling
from sparsescan.data import synthetic
from sparsescan.metrics import psnr
from sparsescan.reconstruct import reconstruct
from sparsescan.sampling.kernel.gradient import gradient_magnitude
from sparsescan.scene import Scene
from sparsescan.sensor import SimulatedLidar

# Nearest-neighbour intermediate reconstructions keep these tests fast; its gradient still finds
# the depth edges. Final maps are scored with a short ADMM-WT run.
FAST = {"reconstructor": "nearest"}


def score(acquisition, truth, mask=None):
    return psnr(reconstruct(acquisition, method="admm-wt", max_iterations=100)[0], truth, mask=mask)


def planes_scene(shape=(64, 80), seed=0, color=None):
    scene = synthetic.piecewise_planar(shape, seed=seed)
    return Scene(depth=scene.depth, valid=scene.valid, name="planes", color=color)


def test_budget_stages_and_pattern_code():
    scene = planes_scene()
    acq = sampling.sample(scene, "twostage", ratio=0.2, rng=3, **FAST)
    budget = int(np.floor(0.2 * scene.size + 0.5))
    assert [s.name for s in acq.stages] == ["pilot", "refinement"]
    assert acq.pilot_samples == int(np.floor(0.5 * budget + 0.5))  # uniform pilot: exactly half
    # The refinement is Bernoulli with mean budget - pilot: within 5 standard deviations of it.
    rest = budget - acq.pilot_samples
    assert abs(acq.refined_samples - rest) <= 5 * np.sqrt(rest)
    assert np.unique(acq.indices).size == acq.samples
    assert acq.sampler == "twostage" and acq.pattern_kind == "full" and acq.pattern_bits == scene.size
    np.testing.assert_array_equal(acq.pattern_code, acq.mask.ravel())
    np.testing.assert_array_equal(acq.values, np.nan_to_num(scene.depth).ravel()[acq.indices])
    assert acq.info["reconstructor"] == "nearest" and acq.params["alpha"] == 0.5


@pytest.mark.parametrize("alpha", [0.25, 0.75])
def test_alpha_splits_the_budget(alpha):
    scene = planes_scene()
    acq = sampling.sample(scene, "twostage", ratio=0.1, alpha=alpha, rng=0, **FAST)
    budget = int(np.floor(0.1 * scene.size + 0.5))
    assert acq.pilot_samples == int(np.floor(alpha * budget + 0.5))


def test_pilot_fraction_is_a_deprecated_alias_of_alpha():
    scene = planes_scene()
    with pytest.warns(DeprecationWarning, match="pilot_fraction= is deprecated.*alpha="):
        old = sampling.sample(scene, "twostage", ratio=0.1, pilot_fraction=0.25, rng=0, **FAST)
    new = sampling.sample(scene, "twostage", ratio=0.1, alpha=0.25, rng=0, **FAST)
    np.testing.assert_array_equal(old.indices, new.indices)
    assert old.params["alpha"] == 0.25


def test_refinement_t_pos_includes_the_measured_intermediate_reconstruction():
    scene = planes_scene((48, 64))
    acq = sampling.sample(scene, "twostage", ratio=0.2, rng=1,
                          reconstructor_options={"max_iterations": 30})
    pilot, refinement = acq.stages
    assert acq.info["intermediate_iterations"] == 30
    assert refinement.t_pos_s >= acq.info["intermediate_s"] > 0
    assert pilot.t_pos_s < refinement.t_pos_s
    assert acq.t_pos_s == pytest.approx(pilot.t_pos_s + refinement.t_pos_s)


def test_refinement_follows_the_depth_edges():
    scene = planes_scene((64, 80), seed=2)
    truth_gradient = gradient_magnitude(np.nan_to_num(scene.depth)).ravel()
    acq = sampling.sample(scene, "twostage", ratio=0.2, rng=0, **FAST)
    pilot, refinement = acq.stages
    # The pilot is blind to the scene; the refinement sits where depth changes.
    assert truth_gradient[refinement.indices].mean() > 3 * truth_gradient[pilot.indices].mean()
    assert not np.isin(refinement.indices, pilot.indices).any()


def test_two_stage_beats_uniform_random_at_the_same_budget():
    scene = planes_scene((64, 80), seed=1)
    truth = np.nan_to_num(scene.depth)
    gains = []
    for seed in range(3):
        two = sampling.sample(scene, "twostage", ratio=0.2, rng=seed, **FAST)
        uniform = sampling.sample(scene, "random", ratio=two.samples / scene.size, mode="exact", rng=seed)
        gains.append(score(two, truth) - score(uniform, truth))
    assert np.mean(gains) > 2.0


def test_same_seed_same_pattern():
    scene = planes_scene((32, 40))
    first = sampling.sample(scene, "twostage", ratio=0.3, rng=7, **FAST)
    again = sampling.sample(scene, "twostage", ratio=0.3, rng=7, **FAST)
    other = sampling.sample(scene, "twostage", ratio=0.3, rng=8, **FAST)
    np.testing.assert_array_equal(first.indices, again.indices)
    assert not np.array_equal(first.indices, other.indices)


def test_rgb_guide_places_the_pilot_on_colour_edges():
    shape = (48, 64)
    color = np.zeros((*shape, 3), dtype=np.uint8)
    color[:, 20:44] = (200, 180, 40)  # two vertical colour edges, at columns 20 and 44
    scene = planes_scene(shape, seed=3, color=color)
    edge_cols = [19, 20, 43, 44]  # np.gradient puts the colour gradient on both sides of an edge
    # 0.05 x 3072 / 2 = 77 pilot samples for 192 edge pixels: every one lands on an edge.
    acq = sampling.sample(scene, "twostage-rgb", ratio=0.05, rng=0, **FAST)
    pilot = acq.stages[0].indices
    assert np.isin(pilot % shape[1], edge_cols).all() and np.isfinite(acq.info["pilot_tau"])
    assert abs(pilot.size - 77) <= 5 * np.sqrt(77)
    assert acq.sampler == "twostage-rgb" and acq.params["guide"] == "rgb"
    # 0.2 x 3072 / 2 = 307 > 192: all edge pixels, the rest of the pilot spread evenly (eq. 7's
    # degenerate case, tau = inf).
    acq = sampling.sample(scene, "twostage-rgb", ratio=0.2, rng=0, **FAST)
    pilot = acq.stages[0].indices
    assert np.isin(np.flatnonzero(np.isin(np.arange(scene.size) % shape[1], edge_cols)), pilot).all()
    assert acq.info["pilot_tau"] == np.inf
    budget = int(np.floor(0.2 * scene.size + 0.5))
    assert abs(acq.samples - budget) <= 5 * np.sqrt(budget)


def test_rgb_guide_refuses_a_scene_without_colour():
    with pytest.raises(ValueError, match="no colour view"):
        sampling.sample(planes_scene(), "twostage-rgb", ratio=0.2, **FAST)


def test_registered_in_sample():
    scene = planes_scene((32, 40))
    acq = sampling.sample(scene, "twostage", ratio=0.2, rng=0, reconstructor="admm-wt",
                          reconstructor_options={"max_iterations": 20})
    assert acq.sampler == "twostage" and acq.info["intermediate_iterations"] == 20


def test_real_scene_with_colour(aloe):
    truth = np.nan_to_num(aloe.depth)
    two = sampling.sample(aloe, "twostage-rgb", ratio=0.2, rng=0, **FAST)
    uniform = sampling.sample(aloe, "random", ratio=two.samples / aloe.size, mode="exact", rng=0)
    assert score(two, truth, aloe.valid) > score(uniform, truth, aloe.valid) + 1.0
    # Unknown pixels come back as no-returns, and the refinement still fills its budget.
    assert (~two.returned).sum() == (~aloe.valid.ravel()[two.indices]).sum()


@pytest.mark.parametrize("option,value,error,message", [
    ("ratio", 0.0, ValueError, r"ratio must be in \(0, 1\)"),
    ("alpha", 1.0, ValueError, r"alpha must be in \(0, 1\)"),
    ("reconstructor", "bicubic", ValueError, "reconstructor must be one of"),
    ("guide", "rgb", TypeError, "sampler 'twostage' does not take guide; it takes ratio, alpha"),
    ("reconstructor_options", [1], TypeError, "reconstructor_options must be a mapping"),
])
def test_options_are_validated(option, value, error, message):
    options = {"ratio": 0.2, **FAST, option: value}
    with pytest.raises(error, match=message):
        sampling.sample(planes_scene((16, 16)), "twostage", **options)
