"""Resizing the ground truth before sampling (data/resize.py; the ``?size=`` scene query)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import sparsescan as ss
from sparsescan.data.resize import ResizeRequest, parse_size, resize_query, resize_scene
from sparsescan.data.source import format_source, parse_source


def _scene_with_hole(value=0.6, shape=(40, 50)):
    depth = np.full(shape, value)
    depth[10:20, 15:30] = np.nan  # unknown block
    depth[0, :] = np.nan  # unknown border row
    return ss.scene_from_array(depth)


def test_size_forms():
    assert parse_size("512x512") == ResizeRequest(shape=(512, 512))
    assert parse_size("512") == ResizeRequest(longer=512)
    assert parse_size("512", resample="nearest").resample == "nearest"
    # MATLAB imresize(A, [NaN 512]): the other side is ceil(512 * 370 / 463) = 410.
    assert ResizeRequest(longer=512).target_shape((370, 463)) == (410, 512)
    assert ResizeRequest(longer=512).target_shape((463, 370)) == (512, 410)
    assert ResizeRequest(longer=512).target_shape((370, 427)) == (444, 512)


@pytest.mark.parametrize("text", ["", "512x", "x512", "-3", "512x0", "0", "1.5", "big", "99999x2"])
def test_bad_sizes_are_refused(text):
    with pytest.raises(ValueError, match="size"):
        parse_size(text)


def test_bad_kernel_and_orphan_resample_are_refused():
    with pytest.raises(ValueError, match="resample must be one of"):
        parse_size("64", resample="lanczos")
    with pytest.raises(ValueError, match="resample needs a size"):
        parse_source("synthetic/planes?resample=bicubic")
    with pytest.raises(ValueError, match="once"):
        parse_source("Art?size=64&size=32")
    with pytest.raises(ValueError, match="resample needs a size"):
        resize_query(None, "bilinear")


def test_query_splits_off_and_keeps_the_other_options():
    source = parse_source("synthetic/planes?seed=3&size=60x80&resample=nearest&n_planes=4")
    assert format_source(source) == "synthetic/planes?seed=3&n_planes=4&size=60x80&resample=nearest"
    assert source.resize == ResizeRequest(shape=(60, 80), resample="nearest")
    assert parse_source("middlebury/2005/Art").resize is None
    assert resize_query("512x512", None) == "?size=512x512&resample=bicubic"
    assert resize_query(None, None) == ""


@pytest.mark.parametrize("resample", ["bicubic", "bilinear", "nearest"])
def test_unknown_pixels_do_not_bleed_into_known_ones(resample):
    # A constant scene with holes: any 0 or NaN entering an interpolated value would move it.
    resized = resize_scene(_scene_with_hole(), ResizeRequest(shape=(67, 91), resample=resample))
    assert resized.shape == (67, 91)
    assert np.allclose(resized.depth[resized.valid], 0.6, atol=1e-6)
    assert not resized.valid.all() and resized.valid.any()


def test_validity_mask_is_resized_by_nearest():
    scene = _scene_with_hole()
    resized = resize_scene(scene, ResizeRequest(shape=(80, 100)))  # exactly x2: each pixel becomes 2x2
    assert np.array_equal(resized.valid, np.kron(scene.valid, np.ones((2, 2), dtype=bool)))


def test_zero_policy_keeps_resized_unknown_pixels_at_zero():
    scene = _scene_with_hole().with_unknown_policy("zero")
    resized = resize_scene(scene, ResizeRequest(shape=(80, 100)))
    assert resized.unknown_policy == "zero" and resized.valid.all()
    original = resized.metadata["original_valid"]
    assert np.all(resized.depth[~original] == 0.0)
    assert np.allclose(resized.depth[original], 0.6, atol=1e-6)


def test_shrinking_antialiases_except_nearest():
    # A one-pixel checkerboard shrunk 4x: an antialiased kernel averages it to about 0.5, while
    # nearest keeps picking pixels of one colour.
    board = (np.indices((64, 64)).sum(axis=0) % 2).astype(float)
    scene = ss.scene_from_array(board)
    for resample in ("bicubic", "bilinear"):
        inner = resize_scene(scene, ResizeRequest(shape=(16, 16), resample=resample)).depth[2:-2, 2:-2]
        assert np.allclose(inner, 0.5, atol=0.02), resample
    nearest = resize_scene(scene, ResizeRequest(shape=(16, 16), resample="nearest")).depth
    assert set(np.unique(nearest)) <= {0.0, 1.0}


def test_bilinear_enlarging_keeps_a_ramp_linear_inside():
    ramp = np.tile(np.linspace(0.1, 0.9, 20), (10, 1))
    out = resize_scene(ss.scene_from_array(ramp), ResizeRequest(shape=(10, 40), resample="bilinear")).depth
    inner = out[:, 2:-2]
    assert np.allclose(np.diff(inner, axis=1), np.diff(inner, axis=1)[0, 0], atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(height=st.integers(4, 40), width=st.integers(4, 40), out_h=st.integers(1, 60), out_w=st.integers(1, 60),
       resample=st.sampled_from(["bicubic", "bilinear", "nearest"]))
def test_resized_depth_stays_in_range_and_shape(height, width, out_h, out_w, resample):
    rng = np.random.default_rng(height * 100 + width)
    scene = ss.scene_from_array(rng.random((height, width)))
    resized = resize_scene(scene, ResizeRequest(shape=(out_h, out_w), resample=resample))
    assert resized.shape == (out_h, out_w)
    known = resized.depth[resized.valid]
    assert known.min() >= 0.0 and known.max() <= 1.0


def test_load_scene_query_records_the_resize_and_crops_after_it():
    scene = ss.load_scene("synthetic/planes?seed=1&shape=60x80&size=120x160&resample=bilinear",
                          crop=(0, 0, 50, 70))
    assert scene.shape == (50, 70)
    record = scene.metadata["resize"]
    assert record["shape"] == [120, 160] and record["from_shape"] == [60, 80]
    assert record["resample"] == "bilinear" and "Pillow" in record["library"]
    assert scene.name.endswith("?size=120x160&resample=bilinear")


def test_a_scene_with_sensor_geometry_is_refused():
    class Geometry:
        kind = "range-image"
        shape = (10, 10)

        def crop(self, *args):
            return self

    scene = ss.Scene(depth=np.full((10, 10), 0.5), valid=np.ones((10, 10), bool), geometry=Geometry())
    with pytest.raises(ValueError, match="geometry"):
        resize_scene(scene, ResizeRequest(shape=(20, 20)))


def test_middlebury_resize_when_the_data_is_present():
    from sparsescan.data.errors import SceneNotFoundError

    try:
        scene = ss.load_scene("middlebury/2005/Art?size=512x512", unknown="zero")
    except SceneNotFoundError:
        pytest.skip("Middlebury data not installed (SPARSESCAN_DATA)")
    assert scene.shape == (512, 512) and scene.color.shape == (512, 512, 3)
    assert scene.metadata["resize"]["from_shape"] == [370, 463]


def test_presets_take_the_size_and_the_grid_phase_and_record_them():
    from sparsescan.experiments.presets import preset_specs

    spec = preset_specs("table3", quick=True, size="512", resample="bilinear", grid_phase="origin")[0]
    assert spec.name == "table3-quick-512-bilinear-origin"
    assert all(scene.endswith("?size=512&resample=bilinear") for scene in spec.scenes)
    assert spec.metadata["size"] == "512" and spec.metadata["resample"] == "bilinear"
    phases = {s.name: s.params.get("phase") for s in spec.samplers}
    assert phases["grid"] == "origin" and phases["knn"] == "origin" and phases["twostage"] is None
    assert preset_specs("table3", quick=True)[0].name == "table3-quick"
    with pytest.raises(ValueError, match="size"):
        preset_specs("table3", size="big")
    with pytest.raises(ValueError, match="grid_phase"):
        preset_specs("table3", grid_phase="middle")


def test_beyond_preset_covers_alpha_neighbourhood_and_reconstructor_but_not_all():
    from sparsescan.experiments.presets import BEYOND, preset_specs

    spec = preset_specs("beyond", quick=True)[0]
    labels = [s.label for s in spec.samplers]
    assert "[13]" in labels and "Grid" in labels
    knn = [s for s in spec.samplers if s.name == "knn"]
    assert {(s.params["k"], s.params["neighbourhood"]) for s in knn} == set(BEYOND["neighbourhoods"])
    assert {s.params["alpha"] for s in knn} == set(BEYOND["alphas"])
    assert all(s.params["alpha"] * (s.params["k"] + 1) >= 1 for s in knn)  # eta <= 1
    assert {r.method for r in spec.reconstructors} == set(BEYOND["reconstructors"])
    assert "beyond" not in {s.metadata["preset"] for s in preset_specs("all", quick=True)}
