"""Scene sources as typed values (data/source.py) and the scene families (data/family.py)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings, strategies as st

from sparsescan.cli import main
from sparsescan.data import FAMILIES, SceneFamily, SceneSource, format_source, load_scene, parse_sequence, parse_source
from sparsescan.data.family import FolderOptions, NoOptions, register_family
from sparsescan.data.resize import ResizeRequest
from sparsescan.data.source import readable_name, split_name
from sparsescan.data.synthetic import MovingPlanesOptions, PlanesOptions, moving_planes, piecewise_planar
from sparsescan.options import OptionsRecord, option
from sparsescan.scene import Scene

_PLANES = {"seed": st.integers(0, 2**31), "n_planes": st.integers(1, 64),
           "shape": st.tuples(st.integers(8, 400), st.integers(8, 400))}


@settings(max_examples=80, deadline=None)
@given(st.permutations(list(_PLANES)).flatmap(
    lambda names: st.tuples(st.just(names), st.integers(0, len(names)),
                            st.fixed_dictionaries({name: _PLANES[name] for name in names}))),
       st.none() | st.integers(1, 2000))
def test_format_and_parse_are_inverse(chosen, longer):
    names, count, values = chosen
    given_names = names[:count]
    resize = None if longer is None else ResizeRequest(longer=longer, resample="nearest")
    source = SceneSource("synthetic/planes", "", PlanesOptions(**{n: values[n] for n in given_names}),
                         tuple(given_names), resize)
    text = format_source(source)
    assert parse_source(text) == source
    assert format_source(parse_source(text)) == text


@pytest.mark.parametrize("text, family, identifier", [
    ("middlebury/2006/Aloe", "middlebury", "2006/Aloe"),
    ("Aloe", "middlebury", "2006/Aloe"),
    ("2005/art", "middlebury", "2005/Art"),
    ("kitti/000123/camera?max_depth=60", "kitti", "000123/camera"),
    ("synthetic/planes-moving?frames=4", "synthetic/planes-moving", ""),
    ("synthetic/Planes?seed=3", "synthetic/planes", ""),
])
def test_names_parse_to_their_family(text, family, identifier):
    source = parse_source(text)
    assert (source.family, source.identifier) == (family, identifier)


def test_a_typed_option_is_its_own_type_and_checked_by_the_record():
    source = parse_source("kitti/000000/range?fov=-90,90&columns=1000&max_range=80")
    assert source.options.fov == (-90.0, 90.0) and source.options.columns == 1000 and source.options.max_range == 80.0
    assert format_source(source) == "kitti/000000/range?fov=-90,90&columns=1000&max_range=80"
    for text, message in [("kitti/000000/range?columns=0", "columns must be an integer >= 1"),
                          ("kitti/000000/range?max_range=-3", "max_range must be > 0"),
                          ("kitti/000000/range?fov=wide", "fov must be MIN,MAX in degrees"),
                          ("synthetic/planes-moving?frames=ten", "frames must be an integer; got 'ten'"),
                          ("middlebury/2006/Aloe?seed=1", "seed is not an option of scene family 'middlebury'; it "
                                                          "takes size, resample"),
                          ("middlebury/2006/Teddy", "no registered Middlebury scene '2006/Teddy'"),
                          ("synthetic/fig6/extra", "takes no identifier")]:
        with pytest.raises(ValueError, match=message):
            parse_source(text)


def test_a_bad_scene_option_reads_like_a_bad_sampler_option():
    runner = CliRunner()
    sampler = runner.invoke(main, ["sample", "synthetic/planes?shape=32x32", "--sampler", "grid", "--ratio", "0.2",
                                   "--k", "8"])
    scene = runner.invoke(main, ["sample", "synthetic/planes?colour=red", "--sampler", "grid", "--ratio", "0.2"])
    assert sampler.exit_code != 0 and scene.exit_code != 0
    assert "--k is not an option of sampler 'grid'; it takes --ratio" in sampler.output
    assert "colour is not an option of scene family 'synthetic/planes'; it takes seed, n_planes" in scene.output


def test_a_sequence_is_a_family_with_a_frame_count_and_frames_in_order():
    source = parse_sequence("synthetic/planes-moving?frames=3&seed=2&shape=24x32")
    assert source.is_sequence and source.frame_count() == 3
    frames = list(source.frames())
    for k, frame in enumerate(frames):
        np.testing.assert_array_equal(frame.depth, moving_planes((24, 32), seed=2, frames=3, frame=k).depth)
    one = load_scene("synthetic/planes-moving?frames=3&seed=2&shape=24x32&frame=2")
    np.testing.assert_array_equal(one.depth, frames[2].depth)
    picked = source.with_options(frame=2)
    assert format_source(picked).endswith("&frame=2") and picked.options.frame == 2
    np.testing.assert_array_equal(picked.load().depth, frames[2].depth)
    with pytest.raises(ValueError, match=r"frame must be an integer in \[0, frames\)"):
        source.with_options(frame=3).load()
    resized = list(parse_sequence("synthetic/planes-moving?frames=2&shape=24x32&size=12x16").frames())
    assert [frame.shape for frame in resized] == [(12, 16), (12, 16)]
    with pytest.raises(ValueError, match="neither a folder of frames nor a sequence"):
        parse_sequence("synthetic/planes")
    with pytest.raises(ValueError, match="not a sequence"):
        parse_source("synthetic/planes").frame_count()


def test_a_folder_is_a_sequence_and_frame_picks_one(tmp_path):
    for k in range(3):
        np.save(tmp_path / f"{k:02d}.npy", piecewise_planar((16, 20), seed=k).depth)
    source = parse_source(str(tmp_path))
    assert source.family == "folder" and source.frame_count() == 3
    np.testing.assert_array_equal(load_scene(f"{tmp_path}?frame=1").depth, piecewise_planar((16, 20), seed=1).depth)
    with pytest.raises(ValueError, match=r"frame must be in \[0, 3\)"):
        load_scene(f"{tmp_path}?frame=3")
    assert parse_source(tmp_path / "01.npy").family == "file"


def test_readable_names_and_the_split_read_text_only():
    assert readable_name("middlebury/2006/Aloe?size=512x512&resample=bicubic") == (
        "Aloe (Middlebury 2006) (size 512x512, resample bicubic)")
    assert readable_name("synthetic/planes-moving?seed=1") == "synthetic planes-moving (seed 1)"
    assert readable_name("/far/away/scan.bin") == "scan"
    assert split_name("a/b?x=1&y=2") == ("a/b", "x=1&y=2") and split_name("a/b") == ("a/b", "")


# --- extending: a family that claims a folder by its layout -------------------------------------------

@dataclasses.dataclass(frozen=True)
class _DriveOptions(OptionsRecord):
    frame: int = option(0, help="The frame a single load takes.", check="nonnegative_int")
    step: int = option(1, help="Every step-th frame.", check="positive_int")


def _drive_frames(folder: Path) -> list[Path]:
    return sorted((folder / "depth").glob("*.npy"))


def _load_drive_frame(identifier, record, data_dir):
    files = _drive_frames(Path(identifier))[::record.step]
    pose = np.eye(4)
    pose[0, 3] = float(record.frame)
    depth = np.load(files[record.frame])
    return Scene(depth=depth, valid=np.isfinite(depth), name=f"{identifier}#{record.frame}", unit="normalised",
                 pose=pose, timestamp=0.1 * record.frame)


@pytest.fixture()
def drive_family():
    entry = register_family(SceneFamily(
        "test-drive", _DriveOptions, _load_drive_frame, prefixed=False, claim_priority=50,
        claims_path=lambda path: (path / "depth").is_dir() and (path / "poses.txt").is_file(),
        frame_count=lambda identifier, record, data_dir: len(_drive_frames(Path(identifier))[::record.step]),
        help="A test drive: depth/*.npy with poses.txt."))
    try:
        yield entry
    finally:
        del FAMILIES["test-drive"]


def test_a_registered_family_claims_its_folder_layout_and_streams_with_poses(drive_family, tmp_path):
    (tmp_path / "depth").mkdir()
    (tmp_path / "poses.txt").write_text("")
    for k in range(4):
        np.save(tmp_path / "depth" / f"{k:03d}.npy", moving_planes((24, 32), frames=4, frame=k).depth)
    source = parse_source(f"{tmp_path}?step=2")
    assert source.family == "test-drive" and source.frame_count() == 2
    frames = list(source.frames())
    assert [frame.timestamp for frame in frames] == [0.0, 0.1] and frames[1].pose[0, 3] == 1.0
    result = CliRunner().invoke(main, ["stream", str(tmp_path), "--sampler", "grid", "--ratio", "0.2", "--json",
                                       "--no-bar"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output.splitlines()[-1])["frames"] == 4
    bad = CliRunner().invoke(main, ["stream", f"{tmp_path}?stride=2", "--ratio", "0.2", "--no-bar"])
    assert bad.exit_code != 0
    assert "stride is not an option of scene family 'test-drive'; it takes frame, step" in bad.output


def test_the_registry_refuses_what_would_break_it():
    with pytest.raises(ValueError, match="already registered"):
        register_family(FAMILIES["middlebury"])
    with pytest.raises(ValueError, match="lower-case words"):
        SceneFamily("Bad Name", NoOptions, lambda *a: None, help="x")
    with pytest.raises(ValueError, match="must have a 'frame' field"):
        SceneFamily("seq", NoOptions, lambda *a: None, help="x", frame_count=lambda *a: 1)
    with pytest.raises(ValueError, match="claims paths by claims_path"):
        SceneFamily("paths", FolderOptions, lambda *a: None, help="x", prefixed=False)
    with pytest.raises(TypeError, match="options must be an OptionsRecord"):
        SceneFamily("plain", dict, lambda *a: None, help="x")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="must be a MovingPlanesOptions"):
        SceneSource("synthetic/planes-moving", "", PlanesOptions())
    assert MovingPlanesOptions().frames == 60


def test_a_frame_keeps_its_pose_and_time_through_resize_and_crop():
    from sparsescan.data import crop_scene
    from sparsescan.data.resize import resize_scene

    pose = np.eye(4)
    pose[:3, 3] = (1.0, 2.0, 3.0)
    frame = dataclasses.replace(load_scene("synthetic/planes?shape=24x32"), pose=pose, timestamp=4.5)
    for changed in (resize_scene(frame, ResizeRequest(shape=(12, 16))), crop_scene(frame, (2, 3, 10, 10)),
                    load_scene(frame, unknown="zero", crop=(0, 0, 8, 8))):
        np.testing.assert_array_equal(changed.pose, pose)
        assert changed.timestamp == 4.5


def test_a_file_that_is_there_is_read_as_the_file_even_under_a_family_name(tmp_path, monkeypatch):
    folder = tmp_path / "middlebury" / "2005" / "Art"
    folder.mkdir(parents=True)
    np.save(folder / "disp1.npy", piecewise_planar((16, 16), seed=5).depth)
    monkeypatch.chdir(tmp_path)
    assert parse_source("middlebury/2005/Art/disp1.npy").family == "file"
    np.testing.assert_array_equal(load_scene("middlebury/2005/Art/disp1.npy").depth,
                                  piecewise_planar((16, 16), seed=5).depth)
    assert parse_source("middlebury/2005/Art").family == "middlebury"  # a folder does not hide the name


def test_a_folder_over_the_frame_limit_is_refused_before_it_is_listed_whole(tmp_path, monkeypatch):
    import sparsescan.data.family as family_module

    for k in range(4):
        np.save(tmp_path / f"{k}.npy", np.zeros((4, 4)))
    monkeypatch.setattr(family_module, "MAX_FRAMES", 3)
    with pytest.raises(ValueError, match="holds more than 3 frames"):
        parse_sequence(str(tmp_path)).frame_count()


_NAME_PARTS = st.sampled_from(["synthetic/planes", "synthetic/planes-moving", "kitti/000000/range", "kitti/x/camera",
                               "middlebury/2006/Aloe", "Aloe", "nowhere", "a.npy", "?", "&", "=", "seed", "1", "x",
                               "fov", "-1,2", "size", "64x64", "resample", "nearest", "frame", "shape", "", "/", "%"])


@settings(max_examples=300, deadline=None)
@given(st.lists(_NAME_PARTS, max_size=8).map("".join))
def test_any_name_parses_or_is_refused_as_a_value_error(text):
    try:
        source = parse_source(text)
    except ValueError as exc:  # SceneNotFoundError is one too
        assert str(exc) and "Traceback" not in str(exc)
    else:
        assert parse_source(format_source(source)) == source
