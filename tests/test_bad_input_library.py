"""Bad input through the Python API: declared sizes over the limits (docs/limits.md) refused
before decoding, and the k-NN streaming sampler's underspent budget said out loud."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from corpus.build import _npy_declaring, _png_declaring
from sparsescan.data import load_depth_file
from sparsescan.data.errors import CorruptFileError
from sparsescan.limits import (MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, check_file_bytes, check_image_size,
                               check_sample_count)
from sparsescan.sampling import sample
from sparsescan.scene import scene_from_array


@pytest.mark.parametrize("height, width, error, message", [
    (8192, 8192, None, None),
    (MAX_IMAGE_SIDE, MAX_IMAGE_PIXELS // MAX_IMAGE_SIDE, None, None),
    (8193, 8192, ValueError, "larger than the 67108864 pixels"),
    (MAX_IMAGE_SIDE + 1, 1, ValueError, "height must be 1..65536"),
    (0, 5, ValueError, "height must be 1..65536"),
    (5, 10**160, ValueError, "a 161-digit number"),
    (5.0, 5, TypeError, "must be an integer"),
    (True, 5, TypeError, "must be an integer"),
])
def test_check_image_size(height, width, error, message):
    if error is None:
        assert check_image_size(height, width) == (height, width)
    else:
        with pytest.raises(error, match=message):
            check_image_size(height, width)


def test_check_sample_count_and_file_bytes():
    assert check_sample_count(MAX_IMAGE_PIXELS) == MAX_IMAGE_PIXELS
    with pytest.raises(ValueError, match="more than the 67108864"):
        check_sample_count(MAX_IMAGE_PIXELS + 1)
    with pytest.raises(ValueError, match="more than the 10 bytes"):
        check_file_bytes(11, 10, what="x")


@pytest.mark.parametrize("suffix, data, message", [
    (".png", _png_declaring(30000, 30000), "larger than the 67108864 pixels"),
    (".png", _png_declaring(MAX_IMAGE_SIDE + 1, 2), "width must be 1..65536"),
    (".npy", _npy_declaring((30000, 30000), dtype="<f8"), "larger than the 67108864 pixels"),
    (".npy", _npy_declaring((8192, 8192, 8192), dtype="<f8"), "must hold a non-empty 2-D array"),
    (".pfm", b"Pf\n30000 30000\n-1.0\n" + b"\x00" * 16, "larger than the 67108864 pixels"),
    (".pfm", b"Pf\n" + b"9" * 160 + b" 2\n-1.0\n", "160-digit number"),
])
def test_declared_sizes_over_the_limit_are_refused_before_decoding(tmp_path, suffix, data, message):
    import tracemalloc

    path = tmp_path / f"huge{suffix}"
    path.write_bytes(data)
    tracemalloc.start()
    with pytest.raises(CorruptFileError, match=message):
        load_depth_file(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 8 << 20


def test_a_depth_file_larger_than_any_accepted_image_is_refused_unread(tmp_path, monkeypatch):
    import sparsescan.data.loader_checks as loader_checks

    path = tmp_path / "d.npy"
    np.save(path, np.zeros((4, 4)))
    monkeypatch.setattr(loader_checks, "MAX_DEPTH_FILE_BYTES", 64)
    with pytest.raises(CorruptFileError, match="more than the 64 bytes"):
        load_depth_file(path)


def test_streaming_on_a_flat_scene_warns_with_the_achieved_ratio():
    flat = scene_from_array(np.full((96, 128), 0.5))
    with pytest.warns(RuntimeWarning, match=r"knn-streaming spent 0\.0\d+ of the budget xi=0\.2"):
        acq = sample(flat, "knn-streaming", ratio=0.2, rng=0)
    assert acq.ratio_achieved < 0.8 * 0.2


def test_streaming_on_a_real_scene_spends_its_budget_without_a_warning(aloe):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        acq = sample(aloe, "knn-streaming", ratio=0.2, rng=0)
    assert acq.ratio_achieved >= 0.8 * 0.2


# --- issue 23: files, memory, work, damaged stores, frames, the API ---------------------------------

import contextlib  # noqa: E402
import os  # noqa: E402
import sqlite3  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from sparsescan import files as safe_files  # noqa: E402
from sparsescan.files import FileRefusedError  # noqa: E402

needs_devices = pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero and /dev/null")


def test_an_output_is_a_new_name_or_a_regular_file_in_an_existing_folder(tmp_path):
    elsewhere = tmp_path / "elsewhere.txt"
    elsewhere.write_text("keep")
    (tmp_path / "link.png").symlink_to(elsewhere)
    (tmp_path / "dangling.png").symlink_to(tmp_path / "nothing" / "x.png")
    os.mkfifo(tmp_path / "pipe.png")
    (tmp_path / "folder.png").mkdir()
    assert safe_files.check_output(tmp_path / "new.png", suffixes=(".png",)) == tmp_path / "new.png"
    for name, reason, message in (("link.png", "link", "is a link"), ("dangling.png", "link", "is a link"),
                                  ("pipe.png", "kind", "is a named pipe"), ("folder.png", "kind", "is a folder"),
                                  ("missing/x.png", "folder", "does not exist"), ("x.tiff", "name", "must end in")):
        with pytest.raises(FileRefusedError, match=message) as info:
            safe_files.check_output(tmp_path / name, suffixes=(".png",))
        assert info.value.reason == reason
    for name, message in (("", "the name is empty"), ("x" * 300 + ".png", "a part of 304 bytes"),
                          ("a/" * 2100 + "x.png", "longer than the 4096 characters")):
        with pytest.raises(FileRefusedError, match=message) as info:
            safe_files.check_output(name)
        assert len(str(info.value)) < 400
    assert elsewhere.read_text() == "keep"


@needs_devices
def test_a_device_is_never_an_output():
    with pytest.raises(FileRefusedError, match="is a device"):
        safe_files.check_output("/dev/null")


def test_an_output_is_moved_into_place_and_a_link_put_there_meanwhile_is_refused(tmp_path):
    target = tmp_path / "out.bin"
    assert safe_files.write_output_bytes(target, b"first") == 5
    with safe_files.written_output(target) as scratch:
        assert scratch.parent == tmp_path and scratch.suffix == ".bin" and scratch != target
        scratch.write_bytes(b"second")
        assert target.read_bytes() == b"first"  # nothing is written through the name until the end
    assert target.read_bytes() == b"second"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.write_bytes(b"keep")
    with pytest.raises(FileRefusedError, match="is a link"):
        with safe_files.written_output(target) as scratch:
            scratch.write_bytes(b"third")
            target.unlink()
            target.symlink_to(elsewhere)  # an attacker's swap between the check and the move
    assert elsewhere.read_bytes() == b"keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere", "out.bin"]  # no scratch file left


def test_an_input_is_a_regular_file_of_a_bounded_size(tmp_path):
    good = tmp_path / "good.bin"
    good.write_bytes(b"x" * 10)
    assert safe_files.read_input(good, what="input", max_bytes=10) == b"x" * 10
    os.mkfifo(tmp_path / "pipe")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    for path, reason, message in ((good, "size", "is 10 bytes, more than the 9 bytes"),
                                  (tmp_path / "pipe", "kind", "is a named pipe"),
                                  (tmp_path / "loop", "link", "loop of symbolic links"),
                                  (tmp_path, "kind", "is a folder"), (tmp_path / "none", "missing", "not found")):
        start = time.monotonic()
        with pytest.raises(FileRefusedError, match=message) as info:
            safe_files.read_input(path, what="input", max_bytes=9)
        assert info.value.reason == reason and time.monotonic() - start < 1.0


@needs_devices
def test_a_link_to_a_device_is_refused_unread(tmp_path):
    (tmp_path / "zero.npz").symlink_to("/dev/zero")
    with pytest.raises(FileRefusedError, match="is a device"):
        safe_files.open_input(tmp_path / "zero.npz", what="samples file")


def test_a_folder_of_frames_names_each_entry_it_skips(tmp_path):
    (tmp_path / "b.png").write_bytes(b"")
    (tmp_path / "a.npy").write_bytes(b"")
    (tmp_path / "notes.txt").write_text("")
    os.mkfifo(tmp_path / "c.png")
    (tmp_path / "d.npy").symlink_to(tmp_path / "d.npy")
    (tmp_path / "e.png").symlink_to(tmp_path / "gone.png")
    (tmp_path / "f.png").mkdir()
    listing = safe_files.folder_entries(tmp_path, suffixes=(".png", ".npy"))
    assert [p.name for p in listing.files] == ["a.npy", "b.png"]
    assert [p.name for p in listing.others] == ["notes.txt"]
    assert {p.name: reason for p, reason in listing.skipped} == {
        "c.png": "a named pipe", "d.npy": "a loop of symbolic links", "e.png": "a link to nothing", "f.png": "a folder"}


def test_the_memory_budget_refuses_what_cannot_fit_before_allocating(monkeypatch):
    from sparsescan.data import load_scene
    from sparsescan.limits import MEMORY_BUDGET_ENV, check_memory, memory_budget

    monkeypatch.delenv(MEMORY_BUDGET_ENV, raising=False)
    assert memory_budget() == 2 << 30
    check_memory(1536, 1536, stage="admm-wtct", what="x")  # 2.4 M pixels x 848 B + 128 MiB: 1.99 GiB
    with pytest.raises(ValueError, match="at most 2374134 pixels"):
        check_memory(2048, 2048, stage="admm-wtct", what="x")
    with pytest.raises(ValueError, match=r"needs about 6\.6 GiB \(104 bytes a pixel\), more than the memory "
                                         r"budget of 2\.0 GiB"):
        check_memory(8192, 8192, stage="scene", what="a scene")
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "8GiB")
    assert memory_budget() == 8 << 30
    check_memory(8192, 8192, stage="scene", what="a scene")
    for text in ("lots", "1MiB", "-5GiB", "9" * 40):
        monkeypatch.setenv(MEMORY_BUDGET_ENV, text)
        with pytest.raises(ValueError, match=MEMORY_BUDGET_ENV):
            memory_budget()
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "2GiB")
    import tracemalloc

    tracemalloc.start()
    for source in ("synthetic/planes?shape=8192x8192", "synthetic/planes?shape=24x32&size=16384x4096"):
        with pytest.raises(ValueError, match="more than the memory budget"):
            load_scene(source)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 16 << 20


def test_reconstruct_refuses_an_acquisition_no_sampler_could_make():
    from sparsescan.acquisition import Acquisition
    from sparsescan.reconstruct import reconstruct

    def acquisition(shape, indices, values):
        return Acquisition(shape=shape, indices=np.asarray(indices), values=np.asarray(values, dtype=float),
                           stages=(), sampler="external", ratio_target=0.1)

    for acq, message in ((acquisition((2**31, 2**31), [0, 1], [0.5, 0.5]), "height must be 1..65536"),
                         (acquisition((24, 32), [0, 1], [0.5, 2.0]), r"1 of 2 sample values lie outside .*\[0, 1\]"),
                         (acquisition((24, 32), [0, 1], [0.5, np.inf]), "outside the normalised depth range"),
                         (acquisition((24, 32), [0, 768], [0.5, 0.5]), r"must lie in \[0, 768\)"),
                         (acquisition((24, 32), [], []), "no samples")):
        with pytest.raises(ValueError, match=message):
            reconstruct(acq, method="nearest")


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_a_reconstruction_that_overflows_is_an_error_not_an_estimate():
    from sparsescan.data import load_scene
    from sparsescan.reconstruct import reconstruct

    acq = sample(load_scene("synthetic/planes?shape=24x32"), "grid", ratio=0.2)
    with pytest.raises(ValueError, match=r"admm-wt diverged: \d+ pixels of its estimate are not finite "
                                         r"\(.*gamma=1e\+308"):
        reconstruct(acq, method="admm-wt", gamma=1e308, max_iterations=3)


@pytest.mark.parametrize("ratio", [10**400, __import__("decimal").Decimal("0." + "1" * 1000), -(10**400)])
def test_huge_or_long_numbers_give_short_errors(ratio):
    from sparsescan.data import load_scene

    with pytest.raises(ValueError, match="ratio must be a finite real number in") as info:
        sample(load_scene("synthetic/planes?shape=24x32"), "knn", ratio=ratio)
    assert len(str(info.value)) < 120


@pytest.mark.parametrize("option, value, maximum", [
    ("max_iterations", 2**63, 100_000), ("wavelet_levels", 100, 12), ("wavelet_levels", 2**63 - 1, 12)])
def test_counts_that_set_work_are_bounded_in_the_library(option, value, maximum):
    from sparsescan.data import load_scene
    from sparsescan.reconstruct import reconstruct

    acq = sample(load_scene("synthetic/planes?shape=24x32"), "grid", ratio=0.2)
    with pytest.raises(ValueError, match=rf"{option} must be an integer in \[1, {maximum}\]"):
        reconstruct(acq, method="admm-wt", **{option: value})


def test_a_spec_with_too_many_scenes_and_a_scene_query_with_a_key_twice_are_refused():
    from sparsescan.data import load_scene
    from sparsescan.experiments.spec import spec_from_toml
    from sparsescan.experiments.spec_fields import SpecError
    from sparsescan.limits import MAX_SPEC_SCENES

    from corpus.build import SCENE, VALID_SPEC

    many = ", ".join(f'"synthetic/planes?seed={seed}"' for seed in range(MAX_SPEC_SCENES + 1))
    with pytest.raises(SpecError, match=f"{MAX_SPEC_SCENES + 1} scenes; a spec takes at most {MAX_SPEC_SCENES}"):
        spec_from_toml(VALID_SPEC.replace(f'scenes = ["{SCENE}"]', f"scenes = [{many}]"))
    with pytest.raises(ValueError, match="seed must be given once"):
        load_scene("synthetic/planes?seed=1&seed=2")


def test_frame_params_outside_their_fields_are_refused():
    from sparsescan.container import FrameFormatError, pack_frame, unpack_frame
    from sparsescan.data import load_scene

    from corpus.build import _with_params

    frame = pack_frame(sample(load_scene("synthetic/planes?shape=24x32"), "knn", ratio=0.2, rng=3), bits=8)
    assert unpack_frame(frame).params["seed"] == 3
    for params, message in (({"seed": 2**64}, r"seed must be an integer in \[0, 2\*\*64\)"), ({"seed": -1}, "seed"),
                            ({"k": 5}, r"params\['k'\] must be one of 4, 8"), ({"solver": "x"}, "solver")):
        with pytest.raises(FrameFormatError, match=message):
            unpack_frame(_with_params(frame, **params))


def test_a_samples_archive_with_a_member_twice_is_refused(tmp_path):
    from corpus.build import build_corpus
    from sparsescan.samples_file import SamplesFileError, read_samples

    corpus = build_corpus(tmp_path / "corpus")
    with pytest.raises(SamplesFileError, match=r"holds 1 member name\(s\) twice \('values.npy'\)"):
        read_samples(corpus["samples"]["duplicate-member"])
    for name in ("text-in-psnr", "huge-height", "nested-spec", "config-not-its-hash", "ratio-outside", "extra-nested"):
        from sparsescan.experiments.report import write_report
        from sparsescan.experiments.store import StoreError

        with pytest.raises(StoreError, match="damaged|cannot be reported as sound"):
            write_report(corpus["stores"][name], tmp_path / f"report-{name}", figures=False, panels=False)


def test_a_sparse_file_of_enormous_apparent_size_is_verified_without_reading_it(tmp_path):
    from sparsescan.data import lookup_scene, scene_status

    entry = lookup_scene("Aloe")
    folder = entry.local_dir(tmp_path)
    folder.mkdir(parents=True)
    for file in entry.files:
        with open(folder / file.name, "wb") as handle:
            handle.truncate(1 << 40)  # 1 TiB, costs no disk
    start = time.monotonic()
    assert scene_status("Aloe", data_dir=tmp_path, verify=True).state == "corrupt"
    assert time.monotonic() - start < 1.0


# --- downloads: bounded by the archive's size and by a deadline ----------------------------------


@contextlib.contextmanager
def _local_server(body_chunk: bytes, *, pause_s: float, most_chunks: int):
    """An HTTP server on 127.0.0.1 that answers every GET with ``body_chunk`` repeated (at most
    ``most_chunks`` times, ``pause_s`` apart): a mirror that never stops sending, or trickles."""
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    class Endless(BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 -- http.server's name
            self.send_response(200)
            self.end_headers()
            try:
                for _ in range(most_chunks):  # bounded: the server stops by itself
                    self.wfile.write(body_chunk)
                    self.wfile.flush()
                    time.sleep(pause_s)
            except (BrokenPipeError, ConnectionResetError):
                pass

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Endless)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)


def test_a_mirror_that_never_stops_sending_is_cut_at_the_archive_bound(tmp_path):
    from sparsescan.data import DataError, fetch_scene, lookup_scene
    from sparsescan.data.fetch import archive_byte_bound

    bound = archive_byte_bound(lookup_scene("Aloe"))
    with _local_server(b"\0" * (1 << 16), pause_s=0.0, most_chunks=4 * bound // (1 << 16)) as mirror:
        start = time.monotonic()
        with pytest.raises(DataError, match=f"sent more than {bound} bytes"):
            fetch_scene("Aloe", data_dir=tmp_path, mirror=mirror, timeout=5)
    assert time.monotonic() - start < 10
    assert list(tmp_path.iterdir()) == []  # the partial download is gone


def test_a_mirror_that_trickles_meets_the_deadline(tmp_path):
    from sparsescan.data import DataError, fetch_scene

    with _local_server(b"x", pause_s=0.05, most_chunks=200) as mirror:
        start = time.monotonic()
        with pytest.raises(DataError, match="longer than the deadline of 0.5 s"):
            fetch_scene("Aloe", data_dir=tmp_path, mirror=mirror, timeout=5, deadline=0.5)
    assert time.monotonic() - start < 5


# --- shared stores: a bounded wait that names who holds it ---------------------------------------


def _tiny_spec():
    from sparsescan.experiments.spec import spec_from_toml

    from corpus.build import VALID_SPEC

    return spec_from_toml(VALID_SPEC)


def test_a_locked_store_waits_a_bounded_time_and_names_the_runs_that_hold_it(tmp_path, caplog):
    import platform

    from sparsescan.experiments.store import ResultStore, StoreError

    path = tmp_path / "s.sqlite"
    with ResultStore(path) as store:
        store.register_spec(_tiny_spec())
    with contextlib.closing(sqlite3.connect(path, isolation_level=None)) as other:
        other.execute("INSERT INTO claims VALUES ('k', 0, 'someone', ?, ?, ?, ?)",
                      (platform.node(), os.getpid(), time.time(), time.time()))
        other.execute("BEGIN EXCLUSIVE")
        start = time.monotonic()
        with ResultStore(path, timeout_s=1.0) as store, pytest.raises(StoreError, match=(
                rf"stayed locked by another process \(runs with claims: host {platform.node()}, pid {os.getpid()}"
                r".* for 1 s")):
            store.claim("other", 0)
        assert time.monotonic() - start < 5
        other.execute("ROLLBACK")
    assert "is locked by another process" in caplog.text


def test_trials_another_live_run_keeps_claimed_end_the_wait_with_its_name(tmp_path, monkeypatch, caplog):
    import platform

    from sparsescan import limits
    from sparsescan.experiments import runner
    from sparsescan.experiments.executors import SerialExecutor
    from sparsescan.experiments.store import ResultStore, StoreError

    spec, path = _tiny_spec(), tmp_path / "s.sqlite"
    monkeypatch.setattr(limits, "STORE_WAIT_S", 0.5)
    monkeypatch.setattr(runner, "CLAIM_POLL_S", 0.05)
    with ResultStore(path) as store:
        store.register_spec(spec)
        for trial in spec.expand():  # a live run (this very process) that never finishes them
            store._db.execute("INSERT INTO claims VALUES (?, ?, 'hung-run', ?, ?, ?, ?)",
                              (trial.key, trial.seed, platform.node(), os.getpid(), time.time() + 3600,
                               time.time() + 3600))
        store._db.commit()
    start = time.monotonic()
    with pytest.raises(StoreError, match=rf"stayed claimed by another run \(host {platform.node()}, "
                                         rf"pid {os.getpid()}\) for 0.5 s without progress"):
        runner.run_experiment(spec, path, executor=SerialExecutor())
    assert time.monotonic() - start < 5
    assert "waiting for 1 trial(s)" in caplog.text


def test_a_real_8192_by_8192_png_is_refused_by_the_budget_before_decoding(tmp_path, monkeypatch):
    import tracemalloc

    from sparsescan.limits import MEMORY_BUDGET_ENV

    monkeypatch.delenv(MEMORY_BUDGET_ENV, raising=False)
    path = tmp_path / "d.png"
    path.write_bytes(_png_declaring(8192, 8192))
    tracemalloc.start()
    with pytest.raises(ValueError, match=r"8192x8192 pixels needs about 6\.6 GiB .* memory budget of 2\.0 GiB"):
        load_depth_file(path)
    assert tracemalloc.get_traced_memory()[1] < 8 << 20
    tracemalloc.stop()
