"""The registry (against MANIFEST.tsv and the files themselves), the data directory, and fetch
against local archives -- never the network."""

from __future__ import annotations

import csv
import socket
import urllib.error
import zipfile

import pytest

from sparsescan.data import (REGISTRY, ChecksumError, CorruptFileError, DataError, OfflineError,
                             SceneNotFoundError, fetch_scene, fetch_scenes, find_scene_file,
                             lookup_scene, registry_names, scene_status)
from sparsescan.data import data_dir as resolve_data_dir
from sparsescan.data.registry import sha256_file

SCENES_2005 = "Art Books Dolls Laundry Moebius Reindeer".split()
SCENES_2006 = ("Aloe Baby1 Baby2 Baby3 Bowling1 Bowling2 Cloth1 Cloth2 Cloth3 Cloth4 Flowerpots Lampshade1 "
               "Lampshade2 Midd1 Midd2 Monopoly Plastic Rocks1 Rocks2 Wood1 Wood2").split()


def test_registry_holds_the_27_thirdsize_scenes_and_the_kitti_frame():
    expected = {f"middlebury/2005/{s}" for s in SCENES_2005} | {f"middlebury/2006/{s}" for s in SCENES_2006}
    assert set(registry_names(collection="middlebury")) == expected and len(expected) == 27
    assert registry_names(collection="kitti") == ("kitti/000000/range", "kitti/000000/camera")
    assert registry_names() == registry_names(collection="middlebury") + registry_names(collection="kitti")


def test_registry_urls_follow_the_official_zip_2views_pattern():
    for name in registry_names(collection="middlebury"):
        entry = REGISTRY[name]
        assert entry.url == (f"https://vision.middlebury.edu/stereo/data/scenes{entry.year}/ThirdSize/"
                             f"zip-2views/{entry.scene}-2views.zip")
        assert entry.archive_sha256 is None  # never computed from an official download
        assert [f.name for f in entry.files] == ["disp1.png", "view1.png"]


def test_kitti_entries_share_the_frame_files_and_have_no_download_address():
    for name in registry_names(collection="kitti"):
        entry = REGISTRY[name]
        assert entry.url is None and not entry.downloadable
        assert entry.relative_dir.as_posix() == "kitti/object/training"
        assert [f.name for f in entry.files] == ["calib/000000.txt", "image_2/000000.png", "velodyne/000000.bin"]
    assert REGISTRY["kitti/000000/camera"].shape == (370, 1224)
    assert REGISTRY["kitti/000000/range"].shape == (65, 502)


def test_registry_agrees_with_the_test_data_manifest(data_dir):
    with open(data_dir / "MANIFEST.tsv", newline="") as handle:
        manifest = {row["local_path"]: row for row in csv.DictReader(handle, delimiter="\t")}
    registered = {}
    for entry in REGISTRY.values():
        for file in entry.files:
            registered[f"{entry.relative_dir.as_posix()}/{file.name}"] = file
    assert set(registered) == set(manifest)
    for path, file in registered.items():
        row = manifest[path]
        size = (int(row["width"]), int(row["height"])) if row["width"] else (None, None)
        assert (file.sha256, file.size_bytes, file.width, file.height) == (row["sha256"], int(row["bytes"]), *size)


def test_every_scene_in_the_test_data_verifies(data_dir):
    states = {name: scene_status(name, data_dir=data_dir, verify=True).state for name in registry_names()}
    assert set(states.values()) == {"ok"}, states


@pytest.mark.parametrize("name", ["kitti/000000/range", "KITTI/000000/Camera"])
def test_kitti_names_are_looked_up_whole(name):
    assert lookup_scene(name).name == name.lower()


def test_kitti_fetch_reports_present_files_and_says_where_missing_ones_go(tmp_path, data_dir):
    assert fetch_scene("kitti/000000/range", data_dir=data_dir).status == "present"
    with pytest.raises(DataError, match=r"cannot be downloaded .* under <data dir>/kitti/object/training/"):
        fetch_scene("kitti/000000/camera", data_dir=tmp_path)


@pytest.mark.parametrize("name", ["middlebury/2006/Aloe", "MIDDLEBURY/2006/aloe", "aloe", "2006/Aloe", " Aloe/ "])
def test_lookup_is_case_insensitive_and_accepts_bare_names(name):
    assert lookup_scene(name).name == "middlebury/2006/Aloe"


def test_lookup_of_an_unknown_name_lists_the_known_ones():
    with pytest.raises(KeyError, match="Flowerpots"):
        lookup_scene("Teddy")


def test_data_dir_resolution_order(monkeypatch, tmp_path):
    monkeypatch.setenv("SPARSESCAN_DATA", str(tmp_path / "env"))
    assert resolve_data_dir(tmp_path / "explicit") == tmp_path / "explicit"
    assert resolve_data_dir() == tmp_path / "env"
    monkeypatch.delenv("SPARSESCAN_DATA")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert resolve_data_dir() == tmp_path / "xdg" / "sparsescan"
    monkeypatch.delenv("XDG_DATA_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert resolve_data_dir() == tmp_path / "home" / ".local" / "share" / "sparsescan"


def test_missing_scene_names_the_directory_and_suggests_fetch(tmp_path):
    with pytest.raises(SceneNotFoundError) as info:
        find_scene_file("Aloe", data_dir=tmp_path)
    assert str(tmp_path) in str(info.value) and "sparsescan data fetch Aloe" in str(info.value)


# ---------------------------------------------------------------------------------- fetch


def _make_mirror(root, data_dir, name, *, tamper=None, layout="scene-folder"):
    """A folder laid out like vision.middlebury.edu/stereo/data/ holding one 2-view archive."""
    entry = lookup_scene(name)
    archive = root / f"scenes{entry.year}" / "ThirdSize" / "zip-2views" / f"{entry.scene}-2views.zip"
    archive.parent.mkdir(parents=True, exist_ok=True)
    prefix = f"{entry.scene}/" if layout == "scene-folder" else ""
    with zipfile.ZipFile(archive, "w") as zipped:
        for file in entry.files:
            payload = (data_dir / entry.relative_dir / file.name).read_bytes()
            if tamper == file.name:
                payload = payload[:-1] + bytes([payload[-1] ^ 1])
            zipped.writestr(prefix + file.name, payload)
        zipped.writestr(prefix + "dmin.txt", "230\n")  # the real archives carry extra files
    return f"file://{root}", archive


@pytest.mark.parametrize("layout", ["scene-folder", "flat"])
def test_fetch_installs_verified_files_then_skips_them(tmp_path, data_dir, layout):
    mirror, _ = _make_mirror(tmp_path / "mirror", data_dir, "Aloe", layout=layout)
    target = tmp_path / "data"
    result = fetch_scene("Aloe", data_dir=target, mirror=mirror)
    assert result.status == "fetched" and result.url.startswith("file://")
    for file in lookup_scene("Aloe").files:
        assert sha256_file(target / "middlebury/2006/Aloe" / file.name) == file.sha256
    assert not (target / "middlebury/2006/Aloe/dmin.txt").exists()
    assert [p.name for p in target.iterdir()] == ["middlebury"]  # no temporary files left

    def no_network(url, timeout):
        raise AssertionError("a present, intact scene must not be downloaded again")

    assert fetch_scene("Aloe", data_dir=target, opener=no_network).status == "present"


def test_fetch_refuses_files_whose_checksum_mismatches(tmp_path, data_dir):
    mirror, _ = _make_mirror(tmp_path / "mirror", data_dir, "Art", tamper="disp1.png")
    target = tmp_path / "data"
    with pytest.raises(ChecksumError, match=r"disp1\.png .*sha256.*refusing"):
        fetch_scene("Art", data_dir=target, mirror=mirror)
    assert not target.exists()  # as it was: a failed first fetch leaves no empty data directory


def test_fetch_refuses_a_member_of_the_wrong_size_before_extracting_it(tmp_path, data_dir):
    mirror, archive = _make_mirror(tmp_path / "mirror", data_dir, "Art")
    with zipfile.ZipFile(archive, "w") as zipped:
        zipped.write(data_dir / "middlebury/2005/Art/disp1.png", "Art/disp1.png")
        zipped.writestr("Art/view1.png", b"\0" * 10_000)
    with pytest.raises(ChecksumError, match=r"view1\.png .* is 10000 bytes"):
        fetch_scene("Art", data_dir=tmp_path / "data", mirror=mirror)


def test_fetch_repairs_a_corrupt_installed_file(tmp_path, data_dir):
    mirror, _ = _make_mirror(tmp_path / "mirror", data_dir, "Art")
    target = tmp_path / "data"
    fetch_scene("Art", data_dir=target, mirror=mirror)
    (target / "middlebury/2005/Art/view1.png").write_bytes(b"damaged")
    assert scene_status("Art", data_dir=target, verify=True).state == "corrupt"
    assert fetch_scene("Art", data_dir=target, mirror=mirror).status == "fetched"
    assert scene_status("Art", data_dir=target, verify=True).state == "ok"


@pytest.mark.parametrize("error", [urllib.error.URLError("[Errno -3] Temporary failure in name resolution"),
                                   socket.timeout("timed out"), ConnectionRefusedError(111, "refused")])
def test_fetch_says_clearly_when_it_is_offline(tmp_path, error):
    def offline(url, timeout):
        assert timeout == 5.0
        raise error

    with pytest.raises(OfflineError, match=r"offline or cannot reach vision\.middlebury\.edu"):
        fetch_scene("Aloe", data_dir=tmp_path, opener=offline, timeout=5.0)
    assert [p.name for p in tmp_path.iterdir()] == []


def test_http_error_is_not_reported_as_offline(tmp_path):
    def not_found(url, timeout):
        raise urllib.error.HTTPError(url, 404, "Not Found", {}, None)

    with pytest.raises(DataError, match="HTTP 404") as info:
        fetch_scene("Aloe", data_dir=tmp_path, opener=not_found)
    assert not isinstance(info.value, OfflineError)


def test_fetch_reports_a_broken_or_incomplete_archive(tmp_path, data_dir):
    mirror, archive = _make_mirror(tmp_path / "mirror", data_dir, "Aloe")
    archive.write_text("<html>maintenance</html>")
    with pytest.raises(CorruptFileError, match="not a valid zip"):
        fetch_scene("Aloe", data_dir=tmp_path / "data", mirror=mirror)
    with zipfile.ZipFile(archive, "w") as zipped:
        zipped.write(data_dir / "middlebury/2006/Aloe/disp1.png", "Aloe/disp1.png")
    with pytest.raises(CorruptFileError, match="does not contain view1.png"):
        fetch_scene("Aloe", data_dir=tmp_path / "data", mirror=mirror)


def test_fetch_validates_its_options(tmp_path):
    with pytest.raises(ValueError, match="timeout"):
        fetch_scene("Aloe", data_dir=tmp_path, timeout=0)
    with pytest.raises(ValueError, match="mirror"):
        fetch_scene("Aloe", data_dir=tmp_path, mirror="")
    with pytest.raises(KeyError):
        fetch_scenes(["NoSuchScene"], data_dir=tmp_path)


def test_fetch_scenes_without_names_fetches_only_the_downloadable_ones(monkeypatch):
    import sparsescan.data.fetch as fetch_module

    asked = []
    monkeypatch.setattr(fetch_module, "fetch_scene", lambda name, **options: asked.append(name))
    fetch_scenes()
    assert asked == list(registry_names(collection="middlebury"))
