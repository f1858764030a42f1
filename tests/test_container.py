"""The .ssf frame format: exact payload size, bit-exact round trips, refusal of bad input."""

from __future__ import annotations

import importlib.util
import json
import struct
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sparsescan.budget import memory_bits as model_memory_bits
from sparsescan.acquisition import Acquisition
from sparsescan.container import (FLAG_NO_ECHO, HEADER_BYTES, MAGIC, MAX_FRAME_BYTES, MAX_PIXELS,
                                  FrameFormatError, dequantize, pack_frame, quantize, read_frame,
                                  read_header, unpack_frame, write_frame)
from sparsescan.sampling import sample
from sparsescan.sampling.kernel.grid import grid_axes
from sparsescan.scene import scene_from_array
from sparsescan.sensor import Stage

SAMPLER_CASES = [
    ("grid", {"ratio": 0.1}),
    ("random", {"ratio": 0.1}),
    ("oracle", {"ratio": 0.1}),
    ("knn", {"ratio": 0.1, "k": 4, "neighbourhood": "square"}),
    ("knn", {"ratio": 0.15, "k": 4, "neighbourhood": "diamond", "alpha": 0.4}),
    ("knn", {"ratio": 0.2, "k": 8}),
    ("knn-additive", {"pilot_ratio": 0.1, "extra_ratio": 0.05, "k": 4}),
]
if importlib.util.find_spec("sparsescan.sampling.twostage") is not None:
    # [13]'s two-stage sampler stores the N-bit map like any irregular pattern; a linear
    # intermediate reconstruction keeps it fast (the pattern code path is the same).
    SAMPLER_CASES.append(("twostage", {"ratio": 0.1, "reconstructor": "linear"}))
CASE_IDS = [f"{name}-{i}" for i, (name, _) in enumerate(SAMPLER_CASES)]


def _value_at(acq: Acquisition, indices: np.ndarray) -> np.ndarray:
    lookup = dict(zip(acq.indices.tolist(), acq.values.tolist()))
    return np.array([lookup[i] for i in indices.tolist()], dtype=np.float64)


def _payload_bytes(data: bytes) -> int:
    header = read_header(data)
    return len(data) - HEADER_BYTES - header.metadata_bytes - 4


def _resign(data: bytes | bytearray) -> bytes:
    """Recompute the CRC so that a deliberately damaged frame reaches the later checks."""
    body = bytes(data[:-4])
    return body + struct.pack(">I", zlib.crc32(body))


def _with_header(data: bytes, **fields) -> bytes:
    """Rewrite fixed header fields of a frame and re-sign it."""
    names = ("version", "flags", "height", "width", "bits", "pattern_code", "metadata_bytes",
             "sample_count", "pattern_bits")
    values = dict(zip(names, struct.unpack_from(">HHIIBBHII", data, len(MAGIC))))
    values.update(fields)
    head = MAGIC + struct.pack(">HHIIBBHII", *(values[n] for n in names))
    return _resign(head + data[HEADER_BYTES:])


def _with_metadata(data: bytes, metadata: bytes) -> bytes:
    header = read_header(data)
    rest = data[HEADER_BYTES + header.metadata_bytes:]
    rebuilt = data[:HEADER_BYTES] + metadata + rest
    return _with_header(rebuilt, metadata_bytes=len(metadata))


@pytest.fixture(scope="module")
def frames(aloe):
    """One acquisition per sampler on the Aloe crop (real edges, real no-returns)."""
    out = []
    for name, params in SAMPLER_CASES:
        out.append(sample(aloe, name, rng=3, **params))
    return out


# --- payload size against the memory model --------------------------------------------------------

@pytest.mark.parametrize("case", range(len(SAMPLER_CASES)), ids=CASE_IDS)
@pytest.mark.parametrize("bits", [1, 4, 8, 12, 16])
def test_payload_is_exactly_G_bits(frames, case, bits):
    acq = frames[case]
    data = pack_frame(acq, bits=bits)
    g = acq.memory_bits(bits)
    assert _payload_bytes(data) == -(-g // 8)
    frame = unpack_frame(data)
    assert frame.payload_bits == g
    # The measured G against the paper's model evaluated at the achieved ratio (eq. 15, 20, 31).
    method = {"knn-additive": "knn"}.get(acq.sampler, acq.sampler)
    size = acq.size
    if method in ("grid", "random", "oracle", "twostage"):
        model = model_memory_bits(method, acq.ratio_achieved, bits=bits, size=size)
        assert g == pytest.approx(model, rel=1e-12)
    else:
        # eq. 31 counts alpha xi N pattern bits; the stored S_eta has one bit per pilot pixel,
        # the pilot grid's size, which eq. 25-26 round to whole grid lines.
        pilot_ratio = acq.info["pilot_ratio"]
        rows, cols = grid_axes(acq.shape, pilot_ratio, minimum=2)
        assert frame.pattern_bits == rows.size * cols.size == acq.pilot_samples
        assert g == bits * acq.samples + acq.pilot_samples


def test_grid_payload_has_no_pattern_and_irregular_has_n_bits(frames):
    grid, random = frames[0], frames[1]
    assert read_header(pack_frame(grid)).pattern_bits == 0
    assert read_header(pack_frame(random)).pattern_bits == random.size


# --- round trips ----------------------------------------------------------------------------------

@pytest.mark.parametrize("case", range(len(SAMPLER_CASES)), ids=CASE_IDS)
def test_round_trip_positions_and_8bit_values_bit_for_bit(frames, case):
    acq = frames[case]
    frame = unpack_frame(pack_frame(acq, bits=8))
    assert frame.shape == acq.shape and frame.sampler == acq.sampler
    assert np.array_equal(np.sort(frame.indices), np.sort(acq.indices))
    if acq.pattern_kind == "full":
        assert np.array_equal(frame.indices, np.sort(acq.indices))
    else:
        # Grid and k-NN samplers measure in the canonical order already (pilot raster, expansion).
        assert np.array_equal(frame.indices, acq.indices)
    # Middlebury values are v / 255: n = 8 gives them back exactly, NaN (no echo) included.
    expected = _value_at(acq, frame.indices)
    assert np.isnan(expected).any() == frame.no_echo_reserved
    assert np.array_equal(frame.values, expected, equal_nan=True)
    assert np.array_equal(frame.codes[~np.isnan(expected)],
                          np.rint(expected[~np.isnan(expected)] * 255).astype(np.uint16))


@pytest.mark.parametrize("bits", [1, 3, 6, 10, 16])
def test_round_trip_gives_the_quantised_codes(frames, bits):
    acq = frames[3]
    frame = unpack_frame(pack_frame(acq, bits=bits))
    expected = quantize(_value_at(acq, frame.indices), bits=bits, no_echo=frame.no_echo_reserved)
    assert np.array_equal(frame.codes, expected)
    assert np.array_equal(frame.values, dequantize(expected, bits=bits, no_echo=frame.no_echo_reserved),
                          equal_nan=True)


def test_to_acquisition_rebuilds_stages_and_pattern(frames):
    knn = frames[3]
    rebuilt = unpack_frame(pack_frame(knn)).to_acquisition()
    assert [s.name for s in rebuilt.stages] == ["pilot", "refinement"]
    assert rebuilt.pilot_samples == knn.pilot_samples
    assert np.array_equal(rebuilt.pattern_code, knn.pattern_code)
    assert rebuilt.memory_bits(8) == knn.memory_bits(8)
    # The rebuilt acquisition is a valid frame in its own right.
    assert pack_frame(rebuilt) == pack_frame(knn)


def test_frame_is_deterministic_and_order_independent(frames):
    random = frames[1]
    permutation = np.random.default_rng(0).permutation(random.samples)
    shuffled = Acquisition(shape=random.shape, indices=random.indices[permutation],
                           values=random.values[permutation], stages=random.stages,
                           sampler=random.sampler, ratio_target=random.ratio_target,
                           pattern_kind="full", params=random.params)
    assert pack_frame(shuffled) == pack_frame(random)


def test_write_and_read_frame(tmp_path, frames):
    path = tmp_path / "frame.ssf"
    written = write_frame(path, frames[5], bits=10)
    assert path.stat().st_size == written
    frame = read_frame(path)
    assert frame.bits == 10 and frame.samples == frames[5].samples


# --- quantisation ---------------------------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(bits=st.integers(1, 16),
       values=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=50),
       missing=st.lists(st.booleans(), min_size=50, max_size=50))
def test_quantisation_error_is_within_half_a_step(bits, values, missing):
    x = np.array(values)
    levels = (1 << bits) - 1
    codes = quantize(x, bits=bits)
    assert codes.max() <= levels
    assert np.all(np.abs(dequantize(codes, bits=bits) - x) <= 0.5 / levels + 1e-15)
    assert np.array_equal(quantize(dequantize(codes, bits=bits), bits=bits), codes)
    # With the no-echo code reserved: NaN survives, depths lose at most one step at the top.
    y = np.where(np.array(missing[:x.size]), np.nan, x)
    reserved = quantize(y, bits=bits, no_echo=True)
    back = dequantize(reserved, bits=bits, no_echo=True)
    assert np.array_equal(np.isnan(back), np.isnan(y))
    known = ~np.isnan(y)
    assert np.all(reserved[known] <= levels - 1)
    assert np.all(np.abs(back[known] - y[known]) <= 1.0 / levels + 1e-15)


def test_quantize_rejects_bad_input():
    with pytest.raises(ValueError, match="bits"):
        quantize([0.5], bits=0)
    with pytest.raises(ValueError, match="bits"):
        quantize([0.5], bits=17)
    with pytest.raises(ValueError, match="bits"):
        quantize([0.5], bits=True)
    with pytest.raises(ValueError, match="no_echo"):
        quantize([np.nan], bits=8)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        quantize([1.5], bits=8)
    with pytest.raises(ValueError, match="codes"):
        dequantize([256], bits=8)


def test_pack_rejects_bad_arguments(frames):
    with pytest.raises(ValueError, match=r"bits .* \[1, 16\]"):
        pack_frame(frames[0], bits=17)
    with pytest.raises(TypeError, match="Acquisition"):
        pack_frame("not an acquisition")
    grid = frames[0]
    # A grid acquisition whose positions are not the grid its params describe cannot be stored
    # without its pattern.
    moved = Acquisition(shape=grid.shape, indices=grid.indices + 1, values=grid.values,
                        stages=(Stage("pilot", grid.indices + 1, 0.0),), sampler="grid",
                        ratio_target=0.1, pattern_kind="none", params={"ratio": 0.1})
    with pytest.raises(ValueError, match="regenerate"):
        pack_frame(moved)
    unstorable = Acquisition(shape=grid.shape, indices=grid.indices, values=grid.values,
                             stages=grid.stages, sampler="grid", ratio_target=0.1,
                             pattern_kind="none", params={"ratio": 0.1, "when": object()})
    with pytest.raises(ValueError, match="cannot be stored"):
        pack_frame(unstorable)


# --- corrupt, truncated and hostile input ---------------------------------------------------------

@pytest.fixture(scope="module")
def small_frame(synthetic_scene) -> bytes:
    return pack_frame(sample(synthetic_scene, "knn", ratio=0.2, rng=1), bits=8)


def test_wrong_magic_short_input_and_wrong_type(small_frame):
    with pytest.raises(FrameFormatError, match="magic"):
        unpack_frame(b"PNG!" + small_frame[4:])
    with pytest.raises(FrameFormatError, match="truncated"):
        unpack_frame(small_frame[:20])
    with pytest.raises(FrameFormatError, match="truncated"):
        unpack_frame(b"")
    with pytest.raises(TypeError, match="bytes"):
        unpack_frame("a string")


def test_bad_crc_is_reported(small_frame):
    damaged = bytearray(small_frame)
    damaged[HEADER_BYTES + 3] ^= 0x10
    with pytest.raises(FrameFormatError, match="CRC-32 mismatch"):
        unpack_frame(bytes(damaged))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_truncation_or_bit_flip_is_refused(small_frame, data):
    cut = data.draw(st.integers(0, len(small_frame) - 1))
    with pytest.raises(FrameFormatError):
        unpack_frame(small_frame[:cut])
    position = data.draw(st.integers(0, len(small_frame) - 1))
    bit = data.draw(st.integers(0, 7))
    flipped = bytearray(small_frame)
    flipped[position] ^= 1 << bit
    with pytest.raises(FrameFormatError):
        unpack_frame(bytes(flipped))


@pytest.mark.parametrize("fields, message", [
    ({"version": 2}, "version"),
    ({"flags": 0x8000}, "flags"),
    ({"height": 0}, "image size"),
    ({"height": 1 << 16, "width": (1 << 10) + 1}, "image size"),
    ({"height": 0xFFFFFFFF, "width": 0xFFFFFFFF}, "image size"),
    ({"bits": 0}, "bits per sample"),
    ({"bits": 17}, "bits per sample"),
    ({"pattern_code": 7}, "pattern kind"),
    ({"metadata_bytes": 5000}, "metadata"),
    ({"sample_count": 0xFFFFFFFF}, "samples cannot fit"),
    ({"pattern_bits": 0}, "S_eta"),
    ({"sample_count": 5}, "truncated payload|trailing"),
])
def test_hostile_header_fields_are_refused(small_frame, fields, message):
    with pytest.raises(FrameFormatError, match=message):
        unpack_frame(_with_header(small_frame, **fields))


def test_huge_image_with_consistent_sizes_is_refused_before_allocating(small_frame):
    # Every size agrees with the bytes present, but the image is over the 2^26-pixel cap.
    header = read_header(small_frame)
    with pytest.raises(FrameFormatError, match="image size"):
        unpack_frame(_with_header(small_frame, height=MAX_PIXELS, width=2))
    assert header.height * header.width <= MAX_PIXELS


def test_grid_too_large_for_its_sample_count_is_refused_arithmetically():
    # A 2-sample grid frame claiming a 2^13 x 2^13 image at ratio 0.99: the grid would have
    # ~6.6e7 positions; the reader refuses without generating them.
    metadata = json.dumps({"params": {"ratio": 0.99}, "ratio_target": 0.99, "sampler": "grid"},
                          sort_keys=True, separators=(",", ":")).encode()
    head = MAGIC + struct.pack(">HHIIBBHII", 1, 0, 1 << 13, 1 << 13, 8, 0, len(metadata), 2, 0)
    with pytest.raises(FrameFormatError, match="more positions"):
        unpack_frame(_resign(head + metadata + b"\x00\x00" + b"\x00" * 4))


def test_payload_checks(small_frame):
    header = read_header(small_frame)
    with pytest.raises(FrameFormatError, match="truncated payload"):
        unpack_frame(_resign(small_frame[:-5] + small_frame[-4:]))
    with pytest.raises(FrameFormatError, match="trailing"):
        unpack_frame(_resign(small_frame[:-4] + b"\x00" + small_frame[-4:]))
    used = header.pattern_bits + header.sample_count * header.bits
    if used % 8:
        padded = bytearray(small_frame)
        padded[-5] |= 1
        with pytest.raises(FrameFormatError, match="padding"):
            unpack_frame(_resign(padded))
    # Flip one S_eta bit: the expansion changes and no longer matches the sample count.
    changed = bytearray(small_frame)
    changed[HEADER_BYTES + header.metadata_bytes] ^= 0x80
    with pytest.raises(FrameFormatError, match="positions"):
        unpack_frame(_resign(changed))


@pytest.mark.parametrize("metadata, message", [
    (b"\xff\xfe", "UTF-8 JSON"),
    (b"[1, 2]", "JSON object"),
    (b'{"sampler": "knn", "ratio_target": NaN, "params": {}}', "NaN"),
    (b'{"sampler": "", "ratio_target": 0.2, "params": {}}', "sampler"),
    (b'{"sampler": "knn", "ratio_target": "x", "params": {}}', "ratio_target"),
    (b'{"sampler": "knn", "ratio_target": 0.2, "params": []}', "params"),
    (b'{"sampler": "knn", "ratio_target": 0.2, "params": {"shape": "square"}}', "alpha"),
    (b'{"sampler": "knn", "ratio_target": 0.2, "params": {"shape": "hex", "alpha": 0.5, "ratio": 0.2}}', "shape"),
    (b'{"sampler": "knn", "ratio_target": 0.2, "params": {"shape": "square", "alpha": 0.5, "ratio": 5e-324}}', "ratio|grid"),
    (b'{"sampler": "knn", "ratio_target": 0.2, "params": {"shape": "square", "alpha": true, "ratio": 0.2}}', "alpha"),
    (b'{"sampler": "knn", "ratio_target": 0.2, "params": {"neighbourhood": "hex", "alpha": 0.5, "ratio": 0.2}}',
     "neighbourhood"),
    (b'{"sampler": "mystery", "ratio_target": 0.2, "params": {}}', "'mystery' is not one of those registered"),
    (b'{"sampler": "grid", "ratio_target": 0.2, "params": {"ratio": 0.2}}', "stores pattern 'none'"),
    (b"[" * 2000 + b"]" * 2000, "JSON"),
])
def test_hostile_metadata_is_refused(small_frame, metadata, message):
    with pytest.raises(FrameFormatError, match=message):
        unpack_frame(_with_metadata(small_frame, metadata))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fields=st.fixed_dictionaries({
    "flags": st.sampled_from([0, FLAG_NO_ECHO]),
    "height": st.integers(0, 1 << 14), "width": st.integers(0, 1 << 14),
    "bits": st.integers(0, 20), "pattern_code": st.integers(0, 3),
    "sample_count": st.integers(0, 1 << 20), "pattern_bits": st.integers(0, 1 << 20)}))
def test_re_signed_random_headers_decode_or_fail_cleanly(small_frame, fields):
    """A crafted header with a valid CRC either decodes consistently or raises FrameFormatError."""
    data = _with_header(small_frame, **fields)
    try:
        frame = unpack_frame(data)
    except FrameFormatError:
        return
    assert frame.samples == fields["sample_count"] and frame.payload_bits <= 8 * len(data)


def test_read_frame_refuses_an_oversized_file_unread(tmp_path):
    path = tmp_path / "huge.ssf"
    with open(path, "wb") as handle:
        handle.truncate(MAX_FRAME_BYTES + 1)  # sparse: costs no disk
    with pytest.raises(FrameFormatError, match=f"more than the {MAX_FRAME_BYTES} bytes"):
        read_frame(path)


def test_tiny_scene_round_trip_with_no_returns():
    depth = np.array([[0.2, np.nan, 0.4, 0.6], [0.8, 1.0, np.nan, 0.0], [0.1, 0.3, 0.5, 0.7]])
    scene = scene_from_array(depth)
    acq = sample(scene, "random", ratio=0.5, rng=2)
    frame = unpack_frame(pack_frame(acq, bits=1))
    expected = _value_at(acq, frame.indices)
    # n = 1 with a no-echo in the frame: the one depth code left is 0.
    assert np.array_equal(np.isnan(frame.values), np.isnan(expected))
    assert np.all(frame.values[~np.isnan(expected)] == 0.0)


def test_metadata_with_an_integer_too_large_for_a_float_is_refused(small_frame):
    huge = b"1" + b"0" * 400
    with pytest.raises(FrameFormatError, match="ratio_target"):
        unpack_frame(_with_metadata(small_frame, b'{"sampler":"knn","ratio_target":' + huge + b',"params":{}}'))
    params = b'{"shape":"square","alpha":0.5,"ratio":' + huge + b"}"
    with pytest.raises(FrameFormatError, match="ratio"):
        unpack_frame(_with_metadata(small_frame, b'{"sampler":"knn","ratio_target":0.2,"params":' + params + b"}"))


@st.composite
def acquisitions(draw):
    height, width = draw(st.integers(6, 28)), draw(st.integers(6, 28))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    depth = np.round(rng.random((height, width)) * 255) / 255
    depth[rng.random((height, width)) < draw(st.sampled_from([0.0, 0.1, 0.5]))] = np.nan
    if np.isnan(depth).all():
        depth[0, 0] = 0.5
    scene = scene_from_array(depth)
    name, params = draw(st.sampled_from([
        ("grid", {}), ("random", {}), ("knn", {"k": 4, "neighbourhood": "square"}),
        ("knn", {"k": 4, "neighbourhood": "diamond"}), ("knn", {"k": 8})]))
    ratio = draw(st.floats(0.1, 0.6))
    try:
        return sample(scene, name, ratio=ratio, rng=seed, **params)
    except ValueError:  # the image is too small for that grid: not a frame to store
        return None


@settings(max_examples=60, deadline=None)
@given(acq=acquisitions(), bits=st.integers(1, 16))
def test_round_trip_property(acq, bits):
    if acq is None:
        return
    data = pack_frame(acq, bits=bits)
    assert _payload_bytes(data) == -(-acq.memory_bits(bits) // 8)
    frame = unpack_frame(data)
    assert np.array_equal(np.sort(frame.indices), np.sort(acq.indices))
    expected = _value_at(acq, frame.indices)
    assert np.array_equal(frame.codes, quantize(expected, bits=bits, no_echo=bool(np.isnan(expected).any())))
    assert np.array_equal(np.isnan(frame.values), np.isnan(expected))
    assert pack_frame(frame.to_acquisition(), bits=bits) == data


@settings(max_examples=150, deadline=None)
@given(height=st.integers(1, 300), width=st.integers(1, 300), bits=st.integers(1, 16),
       kind=st.integers(0, 2), count=st.integers(0, 400), pattern_bits=st.integers(0, 3000),
       natural=st.booleans(),
       params=st.fixed_dictionaries({}, optional={
           "ratio": st.floats(1e-6, 0.999), "alpha": st.floats(0.05, 0.95),
           "pilot_ratio": st.floats(1e-6, 0.999), "shape": st.sampled_from(["square", "diamond", "8nn", "x"])}),
       seed=st.integers(0, 2**16))
def test_self_consistent_hostile_frames_decode_or_fail_cleanly(height, width, bits, kind, count,
                                                               pattern_bits, natural, params, seed):
    """Every size agrees with the bytes present and the CRC is valid; only the content lies.

    With ``natural`` the pattern size (and, where it follows from it, the count) is the one the
    header's kind and params imply, so that the frame reaches the position checks.
    """
    from sparsescan.sampling.kernel.grid import grid_positions

    rng = np.random.default_rng(seed)
    bitmap = None
    if natural:
        ratio = params.get("pilot_ratio", params.get("alpha", 0.5) * params.get("ratio", 0.2))
        axes = [grid_positions(n, ratio).size if ratio > 1e-4 else 0 for n in (height, width)]
        if kind == 0:
            pattern_bits = 0
            count = axes[0] * axes[1] if "ratio" in params else count
        elif kind == 2:
            pattern_bits = height * width
            bitmap = rng.random(pattern_bits) < rng.random() * min(1.0, 400 / pattern_bits)
            count = int(bitmap.sum())
        else:
            pattern_bits = max(axes[0] * axes[1], 1)
    # The sampler whose registry layout rebuilds this kind of pattern (an unknown one is refused).
    sampler = {0: "grid", 1: "knn-additive" if "pilot_ratio" in params else "knn", 2: "random"}[kind]
    metadata = json.dumps({"sampler": sampler, "ratio_target": 0.1, "params": params}).encode()
    used = pattern_bits + count * bits
    payload = rng.integers(0, 256, (used + 7) // 8, dtype=np.uint8)
    if bitmap is not None:
        stream = np.unpackbits(payload)[:used]
        stream[:pattern_bits] = bitmap
        payload = np.packbits(stream)
    if used % 8:  # zero padding, so that the frame gets past that check to the pattern's
        payload[-1] &= (0xFF << (8 - used % 8)) & 0xFF
    head = MAGIC + struct.pack(">HHIIBBHII", 1, FLAG_NO_ECHO * (seed % 2), height, width, bits, kind,
                               len(metadata), count, pattern_bits)
    try:
        frame = unpack_frame(_resign(head + metadata + payload.tobytes() + bytes(4)))
    except FrameFormatError:
        return
    assert frame.samples == count and frame.shape == (height, width)
    assert np.all((frame.indices >= 0) & (frame.indices < height * width))
    assert np.unique(frame.indices).size == frame.samples
    assert frame.codes.size == count and (frame.codes.max(initial=0) < (1 << bits))


@settings(max_examples=80, deadline=None)
@given(height=st.integers(4, 40), width=st.integers(4, 40), ratio=st.floats(0.05, 0.9),
       shape=st.sampled_from(["square", "diamond", "8nn"]), chunk=st.integers(1, 60),
       seed=st.integers(0, 2**16))
def test_banded_expansion_equals_the_one_shot_expansion(height, width, ratio, shape, chunk, seed):
    from sparsescan.container.positions import _representatives_positions
    from sparsescan.sampling.kernel.grid import grid_positions
    from sparsescan.sampling.kernel.expand import expand_representatives

    rows, cols = grid_positions(height, ratio), grid_positions(width, ratio)
    if rows.size < 2 or cols.size < 2:
        return
    rng = np.random.default_rng(seed)
    selected = rng.random(rows.size * cols.size) < rng.random()
    banded, pilot = _representatives_positions((height, width), shape, selected, rows, cols,
                                               chunk=chunk)
    one_shot = expand_representatives(selected, rows, cols, shape, (height, width))
    assert pilot == rows.size * cols.size
    assert np.array_equal(banded[pilot:], one_shot)


def test_expansion_is_refused_as_soon_as_it_outgrows_the_sample_count():
    from sparsescan.container.positions import _representatives_positions
    from sparsescan.sampling.kernel.grid import grid_positions

    rows, cols = grid_positions(400, 0.1), grid_positions(400, 0.1)
    selected = np.ones(rows.size * cols.size, dtype=bool)
    with pytest.raises(FrameFormatError, match="more positions"):
        _representatives_positions((400, 400), "8nn", selected, rows, cols,
                                   limit=rows.size * cols.size + 10, chunk=128)


def test_hostile_bitmap_of_ones_is_refused_without_expanding_it_all():
    # An S_eta of ones on a 2048 x 2048 image with 8-NN: a one-shot expansion would hold ~1e6 x 8
    # candidates; the banded one stops after the first band that passes the sample count.
    from sparsescan.sampling.kernel.grid import grid_positions

    height = width = 2048
    params = {"neighbourhood": "8nn", "pilot_ratio": 0.25}
    pattern_bits = grid_positions(height, 0.25).size * grid_positions(width, 0.25).size
    count = pattern_bits + 10
    metadata = json.dumps({"sampler": "knn-additive", "ratio_target": 0.3, "params": params}).encode()
    used = pattern_bits + count
    payload = b"\xff" * (pattern_bits // 8) + bytes((used + 7) // 8 - pattern_bits // 8)
    head = MAGIC + struct.pack(">HHIIBBHII", 1, 0, height, width, 1, 1, len(metadata), count, pattern_bits)
    with pytest.raises(FrameFormatError, match="more positions than the frame's"):
        unpack_frame(_resign(head + metadata + payload + bytes(4)))


@settings(max_examples=120, deadline=None)
@given(offset=st.integers(0, 40), bits=st.integers(1, 16), count=st.integers(0, 70), seed=st.integers(0, 2**16))
def test_code_unpacking_matches_the_bit_stream_definition(offset, bits, count, seed):
    # docs/container.md: codes are n-bit MSB-first integers after P pattern bits; the reference
    # reading is np.unpackbits of the whole stream.
    from sparsescan.container.codec import _unpack_codes

    rng = np.random.default_rng(seed)
    payload = rng.integers(0, 256, (offset + count * bits + 7) // 8, dtype=np.uint8)
    stream = np.unpackbits(payload)[offset:offset + count * bits].reshape(count, bits)
    expected = (stream.astype(np.uint32) << np.arange(bits - 1, -1, -1, dtype=np.uint32)).sum(axis=1)
    np.testing.assert_array_equal(_unpack_codes(payload, offset, count, bits), expected)


@settings(max_examples=60, deadline=None)
@given(height=st.integers(4, 60), width=st.integers(4, 60), ratio=st.floats(0.05, 0.95),
       shape=st.sampled_from(["square", "diamond", "8nn"]), chunk=st.integers(1, 80), seed=st.integers(0, 2**16))
def test_banded_expansion_is_the_same_with_either_engine(height, width, ratio, shape, chunk, seed):
    import sparsescan.container.positions as positions
    from sparsescan.engine import native_available
    from sparsescan.sampling.kernel.grid import grid_positions
    from sparsescan.sampling.kernel.expand import expand_representatives as numpy_expand

    if not native_available():
        pytest.skip("the native kernel is not built")
    rows, cols = grid_positions(height, ratio), grid_positions(width, ratio)
    if rows.size < 2 or cols.size < 2:
        return
    selected = np.random.default_rng(seed).random(rows.size * cols.size) < 0.6
    native, _ = positions._representatives_positions((height, width), shape, selected, rows, cols, chunk=chunk)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(positions, "_expander", lambda: numpy_expand)
        reference, _ = positions._representatives_positions((height, width), shape, selected, rows, cols,
                                                            chunk=chunk)
    np.testing.assert_array_equal(native, reference)


def test_more_samples_than_a_frame_holds_is_refused_at_the_header(small_frame):
    from sparsescan.container import MAX_SAMPLES

    with pytest.raises(FrameFormatError, match=f"more than a frame holds \\({MAX_SAMPLES}"):
        unpack_frame(_with_header(small_frame, height=8192, width=8192, sample_count=MAX_SAMPLES + 1))


def test_an_s_eta_larger_than_the_sample_count_is_refused_before_expanding(small_frame):
    # Move d samples of 8 bits into 8d pattern bits: every size still agrees with the bytes present.
    header = read_header(small_frame)
    assert header.pattern_code == 1 and header.bits == 8
    d = (header.sample_count - header.pattern_bits) // 9 + 1
    data = _with_header(small_frame, pattern_bits=header.pattern_bits + 8 * d, sample_count=header.sample_count - d)
    with pytest.raises(FrameFormatError, match="has as many pilot samples"):
        unpack_frame(data)


def test_pack_refuses_more_samples_than_a_frame_holds(monkeypatch, frames):
    import sparsescan.container.codec as codec

    acq = frames[0]
    monkeypatch.setattr(codec, "MAX_SAMPLES", acq.samples - 1)
    with pytest.raises(ValueError, match="a frame holds at most"):
        pack_frame(acq)
