"""The bad-input corpus: small hostile or damaged files for every kind of input the CLI reads.

Built into a folder by :func:`build_corpus` (a test fixture), never committed: every file is a
few KB at most, yet several of them *declare* sizes (a 30000 x 30000 image, 10^12 samples, a
2^62-pixel side) that a reader trusting them would try to allocate.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import pickle
import struct
import warnings
import zipfile
import zlib
from pathlib import Path

import numpy as np

#: A small valid scene every sampling verb can take (built in, no data needed).
SCENE = "synthetic/planes?seed=1&n_planes=3&shape=24x32"


def _npy_bytes(array) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.asarray(array), allow_pickle=True)
    return buffer.getvalue()


def _npy_declaring(shape, dtype="<i8", data: bytes = b"") -> bytes:
    """A .npy whose header declares ``shape`` but whose data is only ``data``."""
    header = repr({"descr": dtype, "fortran_order": False, "shape": tuple(shape)}).encode("latin1")
    header += b" " * (-(len(header) + 11) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + data


def _npz(path: Path, members: dict[str, bytes], *, compressed: bool = False) -> Path:
    method = zipfile.ZIP_DEFLATED if compressed else zipfile.ZIP_STORED
    with zipfile.ZipFile(path, "w", method) as archive:
        for name, data in members.items():
            archive.writestr(name + ".npy", data)
    return path


def _samples(path: Path, **arrays) -> Path:
    return _npz(path, {key: _npy_bytes(value) for key, value in arrays.items()})


def _png_declaring(width: int, height: int) -> bytes:
    """A PNG whose IHDR (valid CRC) declares ``width`` x ``height`` 8-bit grey, with one tiny IDAT."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 64))
            + chunk(b"IEND", b""))


def _resigned_frame(frame: bytes, **fields) -> bytes:
    from sparsescan.container import MAGIC

    names = ("version", "flags", "height", "width", "bits", "pattern", "metadata", "count", "pattern_bits")
    values = dict(zip(names, struct.unpack_from(">HHIIBBHII", frame, len(MAGIC))))
    values.update(fields)
    body = MAGIC + struct.pack(">HHIIBBHII", *(values[name] for name in names)) + frame[32:-4]
    return body + struct.pack(">I", zlib.crc32(body))


def build_corpus(folder: Path) -> dict[str, dict[str, Path]]:
    """Write the corpus into ``folder``; returns {kind: {name: path}} with kinds ``samples``
    (for ``reconstruct``), ``frames`` (for ``unpack``), ``scenes`` (a SCENE argument),
    ``specs`` (for ``experiment``), ``stores`` (for ``report``) and ``valid`` (one good file each)."""
    from sparsescan.container import pack_frame
    from sparsescan.data import load_scene
    from sparsescan.sampling import sample

    folder.mkdir(parents=True, exist_ok=True)
    acq = sample(load_scene(SCENE), "knn", ratio=0.2, rng=3)
    good_samples = _samples(folder / "valid.npz", shape=np.array(acq.shape), indices=acq.indices,
                            values=acq.values, sampler=np.str_("knn"))
    good_bytes = good_samples.read_bytes()
    frame = pack_frame(acq, bits=8)
    good_frame = folder / "valid.ssf"
    good_frame.write_bytes(frame)

    samples: dict[str, Path] = {}

    def put(name: str, data: bytes) -> None:
        path = folder / f"samples-{name}.npz"
        path.write_bytes(data)
        samples[name] = path

    put("empty", b"")
    put("text", b"shape,indices,values\n24x32,1,0.5\n")
    put("truncated", good_bytes[:len(good_bytes) // 2])
    put("truncated-to-header", good_bytes[:40])
    flipped = bytearray(good_bytes)
    for position in range(200, len(flipped) - 200, 97):  # inside the members' data: the zip CRC catches it
        flipped[position] ^= 0x5A
    put("flipped-bytes", bytes(flipped))
    put("npy-renamed", _npy_bytes(acq.values))
    put("pickle-renamed", pickle.dumps({"shape": acq.shape, "indices": acq.indices.tolist()}))
    put("random-bytes", np.random.default_rng(0).bytes(3000))
    samples["pickled-member"] = _npz(folder / "samples-pickled-member.npz", {
        "shape": _npy_bytes(np.array(acq.shape)), "indices": _npy_bytes(acq.indices),
        "values": _npy_bytes(np.array([object()] * acq.samples, dtype=object))})
    samples["pickled-shape"] = _npz(folder / "samples-pickled-shape.npz", {
        "shape": _npy_bytes(np.array([24, 32], dtype=object)), "indices": _npy_bytes(acq.indices),
        "values": _npy_bytes(acq.values)})
    samples["huge-shape"] = _samples(folder / "samples-huge-shape.npz", shape=np.array([30000, 30000]),
                                     indices=np.arange(100), values=np.full(100, 0.5))
    samples["overflowing-shape"] = _samples(folder / "samples-overflowing-shape.npz",
                                            shape=np.array([2**62, 2**62], dtype=np.int64),
                                            indices=np.arange(4), values=np.full(4, 0.5))
    samples["uint64-shape"] = _samples(folder / "samples-uint64-shape.npz",
                                       shape=np.array([2**64 - 1, 2], dtype=np.uint64),
                                       indices=np.arange(4), values=np.full(4, 0.5))
    samples["negative-shape"] = _samples(folder / "samples-negative-shape.npz", shape=np.array([-24, 32]),
                                         indices=np.arange(4), values=np.full(4, 0.5))
    samples["float-shape"] = _samples(folder / "samples-float-shape.npz", shape=np.array([24.0, 32.0]),
                                      indices=np.arange(4), values=np.full(4, 0.5))
    samples["declares-1e12-indices"] = _npz(folder / "samples-declares-1e12-indices.npz", {
        "shape": _npy_bytes(np.array([24, 32])), "indices": _npy_declaring((10**12,), data=b"\x00" * 64),
        "values": _npy_bytes(np.full(4, 0.5))})
    samples["declares-huge-values"] = _npz(folder / "samples-declares-huge-values.npz", {
        "shape": _npy_bytes(np.array([24, 32])), "indices": _npy_bytes(np.arange(4)),
        "values": _npy_declaring((2**40,), dtype="<f8")}, compressed=True)
    samples["short-member"] = _npz(folder / "samples-short-member.npz", {
        "shape": _npy_bytes(np.array([24, 32])), "indices": _npy_declaring((100,), data=b"\x00" * 80),
        "values": _npy_bytes(np.full(100, 0.5))})
    samples["bad-npy-header"] = _npz(folder / "samples-bad-npy-header.npz", {
        "shape": b"\x93NUMPY\x01\x00\x10\x00{'descr': os.system}\n", "indices": _npy_bytes(np.arange(4)),
        "values": _npy_bytes(np.full(4, 0.5))})
    samples["missing-values"] = _samples(folder / "samples-missing-values.npz", shape=np.array(acq.shape),
                                         indices=acq.indices)
    samples["2d-indices"] = _samples(folder / "samples-2d-indices.npz", shape=np.array([24, 32]),
                                     indices=np.arange(4).reshape(2, 2), values=np.full((2, 2), 0.5))
    samples["complex-values"] = _samples(folder / "samples-complex-values.npz", shape=np.array([24, 32]),
                                         indices=np.arange(4), values=np.full(4, 0.5 + 1j))
    samples["values-above-range"] = _samples(folder / "samples-values-above-range.npz", shape=np.array([24, 32]),
                                             indices=np.arange(4), values=np.array([0.5, 1.5, 2.0, 0.1]))
    samples["values-below-range"] = _samples(folder / "samples-values-below-range.npz", shape=np.array([24, 32]),
                                             indices=np.arange(4), values=np.array([0.5, -0.25, 0.2, 0.1]))
    samples["values-inf"] = _samples(folder / "samples-values-inf.npz", shape=np.array([24, 32]),
                                     indices=np.arange(3), values=np.array([0.5, np.inf, 0.1]))
    samples["index-outside"] = _samples(folder / "samples-index-outside.npz", shape=np.array([24, 32]),
                                        indices=np.array([0, 24 * 32]), values=np.full(2, 0.5))
    samples["repeated-index"] = _samples(folder / "samples-repeated-index.npz", shape=np.array([24, 32]),
                                         indices=np.array([3, 3]), values=np.full(2, 0.5))
    samples["no-samples"] = _samples(folder / "samples-no-samples.npz", shape=np.array([24, 32]),
                                     indices=np.zeros(0, dtype=np.int64), values=np.zeros(0))

    frames: dict[str, Path] = {}

    def put_frame(name: str, data: bytes) -> None:
        path = folder / f"frame-{name}.ssf"
        path.write_bytes(data)
        frames[name] = path

    put_frame("empty", b"")
    put_frame("truncated", frame[:len(frame) // 2])
    flipped_frame = bytearray(frame)
    flipped_frame[len(frame) // 2] ^= 0x10
    put_frame("flipped-bit", bytes(flipped_frame))
    put_frame("npz-renamed", good_bytes)
    put_frame("random-bytes", np.random.default_rng(1).bytes(2000))
    put_frame("huge-image", _resigned_frame(frame, height=30000, width=30000))
    put_frame("too-many-samples", _resigned_frame(frame, count=2**32 - 1))
    put_frame("trailing-bytes", _resigned_frame(frame + b"\x00" * 16))
    metadata_length = struct.unpack_from(">H", frame, 22)[0]
    lying = bytearray(frame)
    meta = json.loads(bytes(frame[32:32 + metadata_length]))
    meta["params"]["ratio"] = 0.9  # a pilot grid the S_eta bitmap does not fit
    text = json.dumps(meta, sort_keys=True, separators=(",", ":")).encode()
    body = (bytes(lying[:22]) + struct.pack(">H", len(text)) + bytes(lying[24:32]) + text
            + bytes(frame[32 + metadata_length:-4]))
    put_frame("lying-params", body + struct.pack(">I", zlib.crc32(body)))

    scenes: dict[str, Path] = {}

    def put_scene(name: str, suffix: str, data: bytes) -> None:
        path = folder / f"scene-{name}{suffix}"
        path.write_bytes(data)
        scenes[name] = path

    put_scene("random-png", ".png", np.random.default_rng(2).bytes(1500))
    put_scene("empty-png", ".png", b"")
    put_scene("huge-png", ".png", _png_declaring(30000, 30000))
    put_scene("long-side-png", ".png", _png_declaring(200000, 2))
    put_scene("truncated-png", ".png", _png_declaring(64, 48)[:40])
    put_scene("huge-npy", ".npy", _npy_declaring((30000, 30000), dtype="<f8"))
    put_scene("pickled-npy", ".npy", _npy_bytes(np.array([[object()]], dtype=object)))
    put_scene("huge-pfm", ".pfm", b"Pf\n30000 30000\n-1.0\n" + b"\x00" * 64)
    put_scene("overflowing-pfm", ".pfm", b"Pf\n" + b"9" * 160 + b" 2\n-1.0\n" + b"\x00" * 64)
    put_scene("short-pfm", ".pfm", b"Pf\n4 4\n-1.0\n" + b"\x00" * 10)
    put_scene("text-npy", ".npy", b"1,2,3\n")
    put_scene("unknown-suffix", ".txt", b"hello")
    scenes["missing"] = folder / "no-such-scene.png"
    scenes["folder"] = folder

    specs: dict[str, Path] = {}
    for name, text in {
        "not-toml": "[[[ this is not toml",
        "empty": "",
        "binary": "\x00\xff\x00",
    }.items():
        path = folder / f"spec-{name}.toml"
        path.write_text(text, encoding="latin1")
        specs[name] = path

    stores: dict[str, Path] = {}
    for name, data in {"random-bytes": np.random.default_rng(3).bytes(4096), "empty": b"",
                       "npz": good_bytes}.items():
        path = folder / f"store-{name}.sqlite"
        path.write_bytes(data)
        stores[name] = path

    # KITTI depth-completion files (`complete`): a good sparse map, one with no return, a colour image.
    from sparsescan.data.kitti_depth_png import write_depth_png

    good_depth = write_depth_png(folder / "valid-depth.png", np.where(np.arange(48 * 64).reshape(48, 64) % 7 == 0,
                                                                      12.5, np.nan))
    put_scene("no-returns-depth", ".png", b"")
    write_depth_png(scenes["no-returns-depth"], np.full((48, 64), np.nan))
    import imageio.v3 as iio

    iio.imwrite(folder / "scene-colour.png", np.zeros((48, 64, 3), dtype=np.uint8))
    scenes["colour-png"] = folder / "scene-colour.png"
    iio.imwrite(folder / "scene-small-colour.png", np.zeros((8, 8, 3), dtype=np.uint8))
    scenes["small-colour-png"] = folder / "scene-small-colour.png"

    # issue 23: a member twice, hostile frame params, a sound spec and store, damaged stores
    samples["duplicate-member"] = _npz(folder / "samples-duplicate-member.npz", {
        "shape": _npy_bytes(np.array(acq.shape)), "indices": _npy_bytes(acq.indices), "values": _npy_bytes(acq.values)})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns of the duplicate name it is asked to write
        with zipfile.ZipFile(samples["duplicate-member"], "a") as archive:
            archive.writestr("values.npy", _npy_bytes(np.full(acq.samples, 0.25)))
    put_frame("seed-2^64", _with_params(frame, seed=2**64))
    put_frame("k-5", _with_params(frame, k=5))
    put_frame("draw-unknown", _with_params(frame, draw="zzz"))

    specs["valid"] = folder / "spec-valid.toml"
    specs["valid"].write_text(VALID_SPEC, encoding="utf-8")
    specs["1001-scenes"] = folder / "spec-1001-scenes.toml"
    specs["1001-scenes"].write_text(VALID_SPEC.replace(f'scenes = ["{SCENE}"]', "scenes = [" + ", ".join(
        f'"synthetic/planes?seed={seed}&shape=24x32"' for seed in range(1001)) + "]"), encoding="utf-8")
    _damaged_stores(folder, specs["valid"], stores)
    return {"samples": samples, "frames": frames, "scenes": scenes, "specs": specs, "stores": stores,
            "valid": {"samples": good_samples, "frame": good_frame, "depth_png": good_depth},
            "hostile": _hostile(folder)}


#: A spec of one trial that runs in well under a second (nearest on the grid of the tiny scene).
VALID_SPEC = f"""name = "tiny"
scenes = ["{SCENE}"]
trials = 1
[[samplers]]
name = "grid"
[budgets]
xi = [0.2]
[[reconstructors]]
method = "nearest"
"""

#: What each damaged store's one trial row is changed to (SQL run on a copy of a sound store).
STORE_DAMAGE = {
    "text-in-psnr": "UPDATE trials SET psnr = 'abc'",
    "huge-height": "UPDATE trials SET height = 9223372036854775807",
    "nested-spec": "UPDATE specs SET spec = '" + "[" * 100_000 + "]" * 100_000 + "'",
    "config-not-its-hash": "UPDATE trials SET config = '{\"sampler\": 5}'",
    "ratio-outside": "UPDATE trials SET ratio = -5",
    "extra-nested": "UPDATE trials SET extra = '" + "[" * 100_000 + "]" * 100_000 + "'",
}


def _damaged_stores(folder: Path, spec: Path, stores: dict[str, Path]) -> None:
    import shutil
    import sqlite3

    from sparsescan.experiments.runner import run_serial
    from sparsescan.experiments.spec import load_spec

    sound = folder / "store-sound.sqlite"
    run_serial(load_spec(spec), sound)
    with contextlib.closing(sqlite3.connect(sound)) as db:
        db.execute("PRAGMA journal_mode=DELETE")  # so that reading it creates no -wal or -shm beside it
    stores["sound"] = sound
    for name, statement in STORE_DAMAGE.items():
        path = folder / f"store-{name}.sqlite"
        shutil.copy(sound, path)
        with contextlib.closing(sqlite3.connect(path)) as db:
            with db:
                db.execute(statement)
            db.execute("PRAGMA journal_mode=DELETE")  # so that reading it creates no -wal or -shm beside it
        stores[name] = path


def _with_params(frame: bytes, **params) -> bytes:
    """``frame`` with its header's params changed and its CRC made right again."""
    length = struct.unpack_from(">H", frame, 22)[0]
    meta = json.loads(bytes(frame[32:32 + length]))
    meta["params"].update(params)
    text = json.dumps(meta, sort_keys=True, separators=(",", ":")).encode()
    body = bytes(frame[:22]) + struct.pack(">H", len(text)) + bytes(frame[24:32]) + text + bytes(frame[32 + length:-4])
    return body + struct.pack(">I", zlib.crc32(body))


def _hostile(folder: Path) -> dict[str, Path]:
    """Named pipes, links to devices, a loop of links, and a file a link may point at
    ("elsewhere": it must never change); links made inside a case's own folder are made by the
    case (see tests/test_bad_input_cli.py)."""
    hostile = {"elsewhere": folder / "elsewhere.txt", "elsewhere-folder": folder / "elsewhere-folder"}
    hostile["elsewhere"].write_text("not to be overwritten")
    hostile["elsewhere-folder"].mkdir()
    for suffix in (".ssf", ".npz", ".sqlite", ".toml", ".png", ".npy", ".ply"):
        path = hostile[f"pipe{suffix}"] = folder / f"pipe{suffix}"
        os.mkfifo(path)
    for name, target in (("zero.npz", "/dev/zero"), ("zero.npy", "/dev/zero"), ("urandom.npz", "/dev/urandom")):
        os.symlink(target, folder / name)
        hostile[name] = folder / name
    hostile["loop.npz"] = folder / "loop.npz"
    os.symlink(hostile["loop.npz"], hostile["loop.npz"])
    frames = hostile["hostile-frames"] = folder / "hostile-frames"
    frames.mkdir()
    os.mkfifo(frames / "a.png")
    os.symlink(frames / "b.npy", frames / "b.npy")
    os.symlink("/dev/zero", frames / "c.npy")
    return hostile
