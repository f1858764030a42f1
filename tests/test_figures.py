"""The figures of `run -o` and `sample -o`, rendered (matplotlib Agg): the PNG has the figure's
size, every title lies inside the figure, no panel is blank, and the pattern is drawn one dot per
sample only where a sample is large enough on screen to see."""

from __future__ import annotations

import json

import imageio.v3 as iio
import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan.cli import main
from sparsescan.commands import figures
from sparsescan.data import load_scene
from sparsescan.metrics import score
from sparsescan.reconstruct import reconstruct
from sparsescan.sampling import sample

SMALL = "synthetic/planes?seed=2&n_planes=4&shape=48x64"


@pytest.fixture(scope="module")
def scenes(data_dir):
    """A small scene (dots), a full Middlebury frame (density), the KITTI range image (wide) and
    the camera plane (wide and sparse: a few per cent of pixels known)."""
    return {name: load_scene(name, data_dir=data_dir)
            for name in (SMALL, "middlebury/2006/Aloe", "kitti/000000/range", "kitti/000000/camera")}


def _acquisition(scene):
    return sample(scene, "knn", ratio=0.2, rng=0)


def _rendered(fig, path):
    """Save ``fig``; the PNG as an array and each visible top-level axes' pixel box in it."""
    figures.save_figure(fig, path)
    image = iio.imread(path)
    renderer = fig.canvas.get_renderer()
    height = image.shape[0]
    boxes = []
    for ax in fig.axes:
        if not ax.get_visible() or ax.get_label() == "<colorbar>":
            continue
        box = ax.get_window_extent(renderer)
        boxes.append((ax, image[int(height - box.y1) + 2:int(height - box.y0) - 2, int(box.x0) + 2:int(box.x1) - 2]))
    return image, boxes


def _check_rendered(fig, path, panels):
    image, boxes = _rendered(fig, path)
    width_px, height_px = (int(v) for v in fig.get_size_inches() * figures.DPI)  # matplotlib truncates
    assert image.shape[:2] == (height_px, width_px) and width_px >= 1000  # readable, not a thumbnail
    assert len(boxes) == panels
    renderer = fig.canvas.get_renderer()
    inside = fig.bbox.padded(0.5)
    for ax, pixels in boxes:
        title = ax.title
        assert title.get_text(), "every panel has a title"
        extent = title.get_window_extent(renderer)
        assert inside.contains(extent.x0, extent.y0) and inside.contains(extent.x1, extent.y1), (
            f"title {title.get_text()!r} at {extent} is clipped by the figure {fig.bbox}")
        rgb = pixels[..., :3].astype(float)
        assert rgb.size and rgb.std() > 10.0, f"panel {title.get_text()!r} is blank"
        assert (rgb < 250).mean() > 0.2, f"panel {title.get_text()!r} is mostly white"


@pytest.mark.parametrize("name", [SMALL, "middlebury/2006/Aloe", "kitti/000000/range", "kitti/000000/camera"])
def test_pattern_and_run_figures_render_with_titles_inside(scenes, name, tmp_path):
    scene = scenes[name]
    acquisition = _acquisition(scene)
    _check_rendered(figures.pattern_figure(scene, acquisition), tmp_path / "pattern.png", panels=2)
    depth, info = reconstruct(acquisition, method="linear")
    record = {"reconstructor": "linear", "reconstruct_s": info.wall_s, **score(depth, scene)}
    _check_rendered(figures.run_figure(scene, acquisition, depth, record), tmp_path / "run.png", panels=4)


def test_heldout_figure_renders_with_titles_inside(scenes, tmp_path):
    from sparsescan.completion import complete_heldout

    scene = scenes["kitti/000000/camera"]
    record = complete_heldout(scene, reconstructor="linear", heldout_share=0.2, rng=0)
    depth, heldout = record.pop("depth"), record.pop("heldout")
    fig = figures.heldout_figure(scene, heldout, depth, record)
    _check_rendered(fig, tmp_path / "heldout.png", panels=4)
    assert f"{record['heldout_returns']} held out" in fig.axes[1].get_title().replace("\n", " ")


def _pattern_axes(fig):
    return fig.axes[1]


def test_small_scene_is_drawn_one_dot_per_sample(scenes):
    scene = scenes[SMALL]
    fig = figures.pattern_figure(scene, _acquisition(scene))
    assert not _pattern_axes(fig).child_axes  # no inset: every sample is visible as it is
    assert "densest" not in _pattern_axes(fig).get_title()


@pytest.mark.parametrize("name", ["middlebury/2006/Aloe", "kitti/000000/camera"])
def test_large_scene_shows_density_and_a_zoomed_inset_of_dots(scenes, name):
    scene = scenes[name]
    acquisition = _acquisition(scene)
    fig = figures.pattern_figure(scene, acquisition)
    axes = _pattern_axes(fig)
    (inset,) = axes.child_axes
    left, right = sorted(inset.get_xlim())
    top, bottom = sorted(inset.get_ylim())
    side = right - left
    # The inset magnifies a window small enough for a sample to span several screen pixels.
    inset_px = inset.get_window_extent(fig.canvas.get_renderer()).width
    assert inset_px / side >= figures.MIN_DOT_SCREEN_PIXELS - 0.5
    # Pixel edges, as imshow draws them: the image spans [-0.5, W - 0.5] x [-0.5, H - 0.5].
    assert -0.5 <= left and right <= scene.shape[1] - 0.5 and -0.5 <= top and bottom <= scene.shape[0] - 0.5
    # ... centred where the refinement is densest: more refined pixels than on average. (1.25x:
    # on kitti/000000/camera, 95 % of whose pixels return nothing, the refinement no longer
    # gathers on the edges of the no-returns (docs/kernel.md §2) and its densest window holds
    # 1.39x the average.)
    refined = np.zeros(acquisition.size, dtype=bool)
    for stage in acquisition.stages:
        if stage.name != "pilot":
            refined[stage.indices] = True
    refined = refined.reshape(scene.shape)
    window = refined[int(top + 0.5):int(bottom + 0.5), int(left + 0.5):int(right + 0.5)]
    assert window.mean() > 1.25 * refined.mean()


def test_wide_scenes_stack_their_panels(scenes):
    scene = scenes["kitti/000000/range"]
    fig = figures.pattern_figure(scene, _acquisition(scene))
    first, second = (ax.get_position() for ax in fig.axes[:2])
    assert second.y1 <= first.y0 + 1e-9  # one above the other, each the figure's full width


def test_readable_scene_names():
    class Named:
        def __init__(self, name):
            self.name = name

    assert figures.readable_scene_name(Named("middlebury/2006/Aloe")) == "Aloe (Middlebury 2006)"
    assert figures.readable_scene_name(Named("kitti/000000/range")) == "KITTI 000000, range image"
    assert figures.readable_scene_name(Named("kitti/000000/camera?max_depth=60")) == (
        "KITTI 000000, camera plane (max_depth 60)")
    assert figures.readable_scene_name(Named("synthetic/planes?seed=2&n_planes=4")) == (
        "synthetic planes (seed 2, n_planes 4)")
    assert figures.readable_scene_name(Named("/data/scans/Aloe/disp1.png")) == "disp1"


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 30), st.integers(1, 30), st.integers(1, 9), st.integers(0, 2**32 - 1))
def test_local_share_is_a_share_and_exact_on_constant_masks(height, width, window, seed):
    mask = np.random.default_rng(seed).random((height, width)) < 0.3
    share = figures._local_share(mask, window)
    assert share.shape == mask.shape and np.all(share >= -1e-12) and np.all(share <= 1 + 1e-12)
    np.testing.assert_allclose(figures._local_share(np.ones_like(mask), window), 1.0)
    np.testing.assert_allclose(figures._local_share(np.zeros_like(mask), window), 0.0, atol=1e-15)
    assert share.mean() == pytest.approx(mask.mean(), abs=0.35)


def test_sparse_values_are_enlarged_without_changing_a_known_one():
    rng = np.random.default_rng(1)
    known = rng.random((60, 80)) < 0.05
    values = np.where(known, rng.random((60, 80)), np.nan)
    shown, radius = figures._enlarged(values, known, screen_per_pixel=1.0)
    assert radius == 2
    np.testing.assert_array_equal(shown[known], values[known])
    assert np.isfinite(shown).mean() > 3 * known.mean()
    dense = rng.random((60, 80)) < 0.9
    same, none = figures._enlarged(values, dense, screen_per_pixel=1.0)
    assert none == 0 and same is values


def test_sample_and_run_write_their_figures_from_the_cli(tmp_path, data_dir):
    for command in ("sample", "run"):
        path = tmp_path / f"{command}.png"
        args = [command, "kitti/000000/range", "--data-dir", str(data_dir), "--ratio", "0.2", "-o", str(path), "--json"]
        if command == "run":
            args += ["--reconstructor", "linear"]
        result = CliRunner().invoke(main, args, catch_exceptions=False)
        assert result.exit_code == 0, result.output
        assert json.loads(result.output.splitlines()[-1])["figure"] == str(path)
        image = iio.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 1000 and image[..., :3].std() > 10.0
