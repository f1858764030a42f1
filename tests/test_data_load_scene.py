"""load_scene: every kind of source, the unknown policy, crops, and the fixtures others rely on."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from sparsescan.data import SceneNotFoundError, crop_scene, fig6_example, load_scene, piecewise_planar
from sparsescan.scene import Scene


def test_no_source_is_the_built_in_piecewise_planar_default():
    scene = load_scene()
    np.testing.assert_array_equal(scene.depth, piecewise_planar((240, 320), seed=0).depth)


@pytest.mark.parametrize("name", ["middlebury/2006/Aloe", "Aloe", "ALOE", "2006/aloe"])
def test_registry_names_resolve_in_the_data_directory(data_dir, name):
    scene = load_scene(name, data_dir=data_dir, crop=(0, 0, 8, 8))
    assert scene.name == "middlebury/2006/Aloe" and scene.color is not None


def test_registry_name_uses_the_environment_data_directory(data_dir, monkeypatch):
    monkeypatch.setenv("SPARSESCAN_DATA", str(data_dir))
    assert load_scene("Art", crop=(0, 0, 4, 4)).name == "middlebury/2005/Art"


def test_a_path_to_a_disparity_png_picks_up_its_colour_view(data_dir):
    scene = load_scene(str(data_dir / "middlebury/2005/Art/disp1.png"))
    assert np.array_equal(scene.color, iio.imread(data_dir / "middlebury/2005/Art/view1.png"))


def test_a_scene_folder_loads_its_disparity(data_dir):
    scene = load_scene(str(data_dir / "middlebury/2006/Baby2"), crop=(0, 0, 8, 8))
    assert scene.metadata["source"].endswith("Baby2/disp1.png") and scene.color is not None


def test_npy_and_pfm_paths_dispatch_by_extension(tmp_path):
    np.save(tmp_path / "a.npy", np.array([[0.1, 0.9], [0.5, np.nan]]))
    assert load_scene(tmp_path / "a.npy").metadata["format"] == "npy"
    from sparsescan.data import write_pfm

    write_pfm(tmp_path / "disp0.pfm", np.array([[1.0, np.inf]], dtype=np.float32))
    assert load_scene(str(tmp_path / "disp0.pfm")).metadata["format"] == "pfm"


def test_synthetic_names_with_options():
    scene = load_scene("synthetic/planes?seed=3&n_planes=4&shape=40x50")
    np.testing.assert_array_equal(scene.depth, piecewise_planar((40, 50), seed=3, n_planes=4).depth)
    assert load_scene("synthetic/ellipse?seed=2&shape=30x30").shape == (30, 30)
    np.testing.assert_array_equal(load_scene("synthetic/fig6").depth, fig6_example().depth)


@pytest.mark.parametrize("source, message", [
    ("synthetic/spheres", "nor the name of a scene family: .*synthetic/planes, synthetic/ellipse"),
    ("synthetic/planes?colour=red", "colour is not an option of scene family 'synthetic/planes'; it takes seed, "
                                    "n_planes, shape, size, resample"),
    ("synthetic/planes?seed=x", "seed must be an integer; got 'x'"),
    ("synthetic/planes?seed=-1", "seed must be an integer >= 0"),
    ("synthetic/planes?seed=1&seed=2", "seed must be given once"),
    ("synthetic/planes?shape=40", "shape must be HEIGHTxWIDTH"),
    ("synthetic/planes?seed", "key=value"),
])
def test_bad_synthetic_names_say_what_is_allowed(source, message):
    with pytest.raises(ValueError, match=message):
        load_scene(source)


def test_unknown_source_lists_what_exists(tmp_path):
    with pytest.raises(SceneNotFoundError, match="neither a file, a folder nor the name of a scene family.*Aloe"):
        load_scene("Teddy", data_dir=tmp_path)
    with pytest.raises(SceneNotFoundError, match="missing.pfm"):
        load_scene(str(tmp_path / "missing.pfm"))
    with pytest.raises(SceneNotFoundError, match="sparsescan data fetch"):
        load_scene("Aloe", data_dir=tmp_path)
    with pytest.raises(TypeError, match="source"):
        load_scene(3.5)
    with pytest.raises(ValueError, match="unknown"):
        load_scene(unknown="ignore")


def test_unknown_zero_on_a_registry_scene(data_dir):
    masked = load_scene("Flowerpots", data_dir=data_dir)
    zero = load_scene("Flowerpots", data_dir=data_dir, unknown="zero")
    assert zero.unknown_policy == "zero" and zero.valid.all()
    assert (zero.depth[~masked.valid] == 0).all() and (~masked.valid).mean() > 0.1


def test_crop_scene_composes_and_keeps_original_validity(data_dir):
    full = load_scene("Aloe", data_dir=data_dir, unknown="zero")
    once = crop_scene(full, (100, 100, 50, 60))
    twice = crop_scene(once, (10, 5, 20, 30))
    np.testing.assert_array_equal(twice.depth, full.depth[110:130, 105:135])
    assert twice.metadata["crop"] == (110, 105, 20, 30)
    np.testing.assert_array_equal(twice.metadata["original_valid"],
                                  full.metadata["original_valid"][110:130, 105:135])
    assert twice.with_unknown_policy("mask").valid.sum() == full.metadata["original_valid"][110:130, 105:135].sum()


def test_a_scene_passes_through_with_crop_and_policy():
    base = fig6_example()
    scene = load_scene(base, crop=(5, 5, 10, 10), unknown="zero")
    assert isinstance(scene, Scene) and scene.shape == (10, 10) and scene.unknown_policy == "zero"


def test_fixtures_are_small_crops_with_edges_and_unknown_pixels(aloe, art, synthetic_scene):
    for scene in (aloe, art):
        assert scene.shape == (96, 128) and scene.unknown_policy == "mask"
        assert 0 < (~scene.valid).sum() < 0.05 * scene.size
        assert scene.color is not None and scene.color.shape == (96, 128, 3)
        assert np.nanmax(np.abs(np.diff(scene.depth, axis=1))) > 0.1
    assert synthetic_scene.shape == (48, 64)
