"""Frame container benchmark: a bounded fuzz run and the PSNR cost of quantising to n bits.

    SPARSESCAN_DATA=../shared/data .venv/bin/python benchmarks/bench_container.py \
        [--scene middlebury/2006/Aloe] [--ratio 0.1] [--fuzz-seconds 20] [--fuzz-iterations 20000]

Fuzz: mutations of valid frames (bit flips, byte overwrites, truncations, insertions, random header
fields re-signed with a valid CRC so that they get past the checksum, random tails, and frames whose
every size is self-consistent and CRC valid but whose pattern and params lie, which reach the
position-regeneration paths). Every input must
either decode or raise FrameFormatError; any other exception, a decode slower than 1 s, or a peak
allocation over 192x the input size (+1 MiB) is a failure (the int64 positions
and float64 values returned are alone 128 bytes per input byte for 1-bit samples). The run is bounded by both a wall-clock
budget and an iteration count.

Quantisation: for each sampler, the samples are packed at n = 4, 6, 8, 10, 12 bits, unpacked,
reconstructed with reconstruct(method="linear"), and scored by PSNR against the truth over the
scene's valid pixels, beside the reconstruction from the unquantised samples.
"""

from __future__ import annotations

import argparse
import math
import struct
import sys
import time
import tracemalloc
import zlib

import numpy as np

from sparsescan.container import HEADER_BYTES, MAGIC, FrameFormatError, pack_frame, unpack_frame
from sparsescan.data import load_scene
from sparsescan.metrics import psnr
from sparsescan.reconstruct import reconstruct
from sparsescan.sampling import sample

SAMPLERS = (("grid", {}), ("random", {}), ("oracle", {}), ("knn", {"k": 4, "neighbourhood": "square"}),
            ("knn", {"k": 8}))
BITS = (4, 6, 8, 10, 12)


def _resign(body: bytes) -> bytes:
    return body + struct.pack(">I", zlib.crc32(body))


def _consistent(frame: bytes, rng: np.random.Generator) -> bytes:
    """A frame whose every size agrees with its bytes and whose CRC is valid; only content lies."""
    length = struct.unpack_from(">H", frame, len(MAGIC) + 14)[0]
    metadata = frame[HEADER_BYTES:HEADER_BYTES + length]
    height, width = (int(v) for v in rng.integers(1, 400, 2))
    bits, kind = int(rng.integers(1, 17)), int(rng.integers(0, 3))
    size = height * width
    pattern_bits = {0: 0, 2: size}.get(kind, int(rng.integers(1, size + 1)))
    count = int(rng.integers(0, min(size, 4096) + 1))
    payload = rng.integers(0, 256, (pattern_bits + count * bits + 7) // 8, dtype=np.uint8)
    if kind == 2 and rng.random() < 0.5:  # a sparse map whose popcount might match the count
        payload = (payload & rng.integers(0, 256, payload.size, dtype=np.uint8)
                   & rng.integers(0, 256, payload.size, dtype=np.uint8))
    used = pattern_bits + count * bits
    if used % 8:  # zero padding, so that the frame reaches the pattern checks
        payload[-1] &= (0xFF << (8 - used % 8)) & 0xFF
    head = MAGIC + struct.pack(">HHIIBBHII", 1, int(rng.integers(0, 2)), height, width, bits, kind,
                               len(metadata), count, pattern_bits)
    return _resign(head + metadata + payload.tobytes())


def _mutate(frame: bytes, rng: np.random.Generator) -> bytes:
    kind = int(rng.integers(0, 8))
    if kind == 7:
        return _consistent(frame, rng)
    data = bytearray(frame)
    if kind == 0:  # flip a few bits anywhere
        for _ in range(int(rng.integers(1, 5))):
            position = int(rng.integers(0, len(data)))
            data[position] ^= 1 << int(rng.integers(0, 8))
        return bytes(data)
    if kind == 1:  # truncate
        return bytes(data[:int(rng.integers(0, len(data)))])
    if kind == 2:  # insert random bytes
        position = int(rng.integers(0, len(data)))
        return bytes(data[:position]) + rng.bytes(int(rng.integers(1, 64))) + bytes(data[position:])
    if kind == 3:  # random fixed-header fields, re-signed so that they pass the CRC
        fields = list(struct.unpack_from(">HHIIBBHII", data, len(MAGIC)))
        field = int(rng.integers(0, len(fields)))
        limits = (0xFFFF, 0xFFFF, 0xFFFFFFFF, 0xFFFFFFFF, 0xFF, 0xFF, 0xFFFF, 0xFFFFFFFF, 0xFFFFFFFF)
        small = rng.random() < 0.5
        fields[field] = int(rng.integers(0, 64 if small else limits[field] + 1, dtype=np.uint64))
        head = MAGIC + struct.pack(">HHIIBBHII", *fields)
        return _resign(head + bytes(data[HEADER_BYTES:-4]))
    if kind == 4:  # overwrite payload bytes, re-signed
        for _ in range(int(rng.integers(1, 8))):
            position = int(rng.integers(HEADER_BYTES, len(data) - 4))
            data[position] = int(rng.integers(0, 256))
        return _resign(bytes(data[:-4]))
    if kind == 5:  # magic plus noise
        return MAGIC + rng.bytes(int(rng.integers(0, 256)))
    # damage the metadata JSON, re-signed
    length = struct.unpack_from(">H", data, len(MAGIC) + 14)[0]
    if length:
        position = HEADER_BYTES + int(rng.integers(0, length))
        data[position] = int(rng.choice(list(b'{}[]",:0123456789eE.-nNaItrufl \xff')))
    return _resign(bytes(data[:-4]))


def fuzz(frames: list[bytes], *, seconds: float, iterations: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    counts = {"decoded": 0, "refused": 0}
    reasons: dict[str, int] = {}
    worst_time, worst_ratio, worst_peak = 0.0, 0.0, 0
    start = time.perf_counter()
    done = 0
    tracemalloc.start()
    try:
        while done < iterations and time.perf_counter() - start < seconds:
            frame = frames[int(rng.integers(0, len(frames)))]
            data = _mutate(frame, rng)
            tracemalloc.reset_peak()
            base = tracemalloc.get_traced_memory()[0]
            t0 = time.perf_counter()
            try:
                unpack_frame(data)
                counts["decoded"] += 1
            except FrameFormatError as exc:
                counts["refused"] += 1
                key = str(exc).split(":")[0][:48]
                reasons[key] = reasons.get(key, 0) + 1
            except Exception as exc:  # the point of the run: anything else is a bug
                raise SystemExit(f"FUZZ FAILURE: {type(exc).__name__}: {exc} on input of {len(data)} bytes "
                                 f"(head {data[:48].hex()})") from exc
            elapsed = time.perf_counter() - t0
            peak = tracemalloc.get_traced_memory()[1] - base
            worst_time = max(worst_time, elapsed)
            worst_ratio = max(worst_ratio, peak / max(len(data), 1))
            worst_peak = max(worst_peak, peak)
            if elapsed > 1.0:
                raise SystemExit(f"FUZZ FAILURE: decode took {elapsed:.2f} s on {len(data)} bytes")
            if peak > 192 * len(data) + (1 << 20):
                raise SystemExit(f"FUZZ FAILURE: decode allocated {peak} bytes for {len(data)} input bytes")
            done += 1
    finally:
        tracemalloc.stop()
    return {"iterations": done, "seconds": time.perf_counter() - start, **counts,
            "worst_decode_s": worst_time, "worst_peak_per_input_byte": worst_ratio,
            "worst_peak_bytes": worst_peak,
            "top_reasons": sorted(reasons.items(), key=lambda kv: -kv[1])[:8]}


def throughput(scene, *, ratio: float, seed: int, repeats: int = 15) -> list[tuple[str, int, float, float]]:
    """Median pack and unpack times (n = 8) per sampler: (label, bytes, pack s, unpack s)."""
    rows = []
    for name, options in SAMPLERS:
        acq = sample(scene, name, ratio=ratio, rng=seed, **options)
        packs, unpacks = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            data = pack_frame(acq, bits=8)
            t1 = time.perf_counter()
            unpack_frame(data)
            unpacks.append(time.perf_counter() - t1)
            packs.append(t1 - t0)
        rows.append((f"{name}{'(k=8)' if options.get('k') == 8 else ''}", len(data),
                     float(np.median(packs)), float(np.median(unpacks))))
    return rows


def quantisation_table(scene, *, ratio: float, seed: int) -> list[dict]:
    rows = []
    for name, options in SAMPLERS:
        acq = sample(scene, name, ratio=ratio, rng=seed, **options)
        label = name if not options else f"{name}(" + ",".join(f"{k}={v}" for k, v in options.items()) + ")"
        depth, _ = reconstruct(acq, method="linear")
        row = {"sampler": label, "samples": acq.samples,
               "unquantised": psnr(depth, scene.depth, mask=scene.valid)}
        for bits in BITS:
            data = pack_frame(acq, bits=bits)
            decoded = unpack_frame(data).to_acquisition()
            quantised, _ = reconstruct(decoded, method="linear")
            row[bits] = psnr(quantised, scene.depth, mask=scene.valid)
            row[f"bytes{bits}"] = len(data)
        rows.append(row)
    return rows


def _knn_frame(side: int, *, ratio: float, alpha: float, selected_share: float, bits: int, seed: int,
               count: int | None = None, height: int | None = None) -> bytes:
    """A k-NN (8nn) frame of ``height`` (default ``side``) x ``side`` built straight from its
    definition: a random S_eta with ``selected_share`` of the representatives set, random codes,
    every size consistent and the CRC valid. ``count`` makes the header claim that many samples
    instead of what the pattern gives: a hostile frame refused only while its positions are
    regenerated."""
    import json

    from sparsescan._native import expand_representatives
    from sparsescan.sampling.kernel.grid import grid_positions

    height = side if height is None else height
    rng = np.random.default_rng(seed)
    rows, cols = grid_positions(height, alpha * ratio), grid_positions(side, alpha * ratio)
    selected = rng.random((rows.size, cols.size)) < selected_share
    if count is None:
        count = int(rows.size * cols.size) + int(expand_representatives(selected, rows, cols, "8nn",
                                                                        (height, side)).size)
    metadata = json.dumps({"params": {"alpha": alpha, "k": 8, "neighbourhood": "8nn", "ratio": ratio},
                           "ratio_target": ratio, "sampler": "knn"}, sort_keys=True,
                          separators=(",", ":")).encode()
    return _frame_bytes(height, side, bits, 1, metadata, count, selected.ravel(), rng)


def _frame_bytes(height, width, bits, kind, metadata, count, pattern, rng) -> bytes:
    pattern_bits = int(pattern.size)
    used = pattern_bits + count * bits
    stream = np.zeros(((used + 7) // 8) * 8, dtype=np.uint8)
    stream[:pattern_bits] = pattern
    stream[pattern_bits:used] = rng.integers(0, 2, used - pattern_bits, dtype=np.uint8)
    head = MAGIC + struct.pack(">HHIIBBHII", 1, 0, height, width, bits, kind, len(metadata), count, pattern_bits)
    return _resign(head + metadata + np.packbits(stream).tobytes())


def _full_frame(side: int, count: int, *, bits: int, seed: int) -> bytes:
    """An irregular ('full') frame: an N-bit map of ``count`` random ones and their codes."""
    rng = np.random.default_rng(seed)
    bitmap = np.zeros(side * side, dtype=np.uint8)
    bitmap[rng.choice(side * side, count, replace=False)] = 1
    metadata = b'{"params":{},"ratio_target":0.0625,"sampler":"random"}'
    return _frame_bytes(side, side, bits, 2, metadata, count, bitmap, rng)


def large_frames(seed: int = 0, *, max_samples: int | None = None) -> list[tuple[str, int, float, float, int, str]]:
    """Decode time (best of 3, wall and CPU) and peak traced allocation (a 4th run) of the largest
    frames the format accepts and of hostile ones: (label, bytes, wall s, CPU s, peak bytes,
    outcome). ``max_samples`` overrides the container's MAX_SAMPLES (to time an older decoder,
    which has none, on the same frames)."""
    from sparsescan import container

    MAX_PIXELS = container.MAX_PIXELS
    MAX_SAMPLES = container.MAX_SAMPLES if max_samples is None else max_samples
    side = int(math.isqrt(MAX_PIXELS))
    dense = int(math.isqrt(MAX_SAMPLES))  # a step-2 pilot with every representative: M = N
    builders = [
        (f"{side}x{side} 8-NN, xi=0.1, 12.5% of S_eta, n=8 (the issue's frame)",
         lambda: _knn_frame(side, ratio=0.1, alpha=0.5, selected_share=0.125, bits=8, seed=seed)),
        (f"{side}x{side} 8-NN, xi=0.05, 12.5% of S_eta, n=8",
         lambda: _knn_frame(side, ratio=0.05, alpha=0.5, selected_share=0.125, bits=8, seed=seed)),
        (f"worst valid k-NN: {dense}x{dense} 8-NN, step-2 pilot, all of S_eta, n=16 (M = N = {MAX_SAMPLES})",
         lambda: _knn_frame(dense, ratio=0.5, alpha=0.5, selected_share=1.0, bits=16, seed=seed)),
        (f"worst valid full map: {side}x{side}, M = {MAX_SAMPLES}, n=16",
         lambda: _full_frame(side, MAX_SAMPLES, bits=16, seed=seed)),
        (f"hostile: {dense}x{dense} step-2, all of S_eta, n=1, claims M = N - 1",
         lambda: _knn_frame(dense, ratio=0.5, alpha=0.5, selected_share=1.0, bits=1, seed=seed,
                            count=dense * dense - 1)),
        (f"hostile: {side}x{side} step-2, all of S_eta, n=1, claims M = {MAX_SAMPLES}",
         lambda: _knn_frame(side, ratio=0.5, alpha=0.5, selected_share=1.0, bits=1, seed=seed,
                            count=MAX_SAMPLES)),
    ]
    rows = []
    for label, build in builders:
        data = build()
        times = []
        for _ in range(3):
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                frame = unpack_frame(data)
                outcome = f"decoded, {frame.samples} samples"
                del frame
            except FrameFormatError as exc:
                outcome = f"refused: {str(exc)[:70]}"
            times.append((time.perf_counter() - t0, time.process_time() - c0))
        tracemalloc.start()
        try:
            unpack_frame(data)
        except FrameFormatError:
            pass
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        wall, cpu = min(times)
        rows.append((label, len(data), wall, cpu, peak, outcome))
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="middlebury/2006/Aloe")
    parser.add_argument("--ratio", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fuzz-seconds", type=float, default=20.0)
    parser.add_argument("--fuzz-iterations", type=int, default=20000)
    parser.add_argument("--large-only", action="store_true",
                        help="Only time the decode of the largest frames the format accepts.")
    args = parser.parse_args(argv)

    print("decode of the largest frames (best of 3, wall / CPU; peak = traced allocation, output arrays included)")
    for label, size, wall, cpu, peak, outcome in large_frames(args.seed):
        print(f"  {label}: {size} bytes, {wall:.2f} s wall / {cpu:.2f} s CPU, peak {peak / 2**20:.0f} MiB; {outcome}")
    if args.large_only:
        return 0

    scene = load_scene(args.scene)
    print(f"scene {scene.name} {scene.shape[0]}x{scene.shape[1]}, ratio {args.ratio:g}, seed {args.seed}")

    print("\nPSNR (dB) of linear reconstruction from samples quantised to n bits")
    rows = quantisation_table(scene, ratio=args.ratio, seed=args.seed)
    header = f"{'sampler':<22}{'samples':>8}{'float64':>9}" + "".join(f"{'n=' + str(b):>8}" for b in BITS)
    print(header)
    for row in rows:
        print(f"{row['sampler']:<22}{row['samples']:>8}{row['unquantised']:>9.2f}"
              + "".join(f"{row[b]:>8.2f}" for b in BITS))
    print("frame bytes (n=8): " + ", ".join(f"{r['sampler']} {r['bytes8']}" for r in rows))

    print("\npack / unpack, n = 8, median of 15 (this machine)")
    for label, size, packed, unpacked in throughput(scene, ratio=args.ratio, seed=args.seed):
        print(f"{label:<12}{size:>8} bytes   pack {1e3 * packed:7.2f} ms   unpack {1e3 * unpacked:7.2f} ms")

    # Small frames fuzz fastest: a crop keeps every pattern kind, its sizes and its no-returns.
    crop = load_scene(args.scene, crop=(0, 0, min(64, scene.shape[0]), min(80, scene.shape[1])))
    frames = [pack_frame(sample(crop, name, ratio=0.2, rng=1, **options), bits=bits)
              for (name, options) in SAMPLERS for bits in (3, 8)]
    print(f"\nfuzz: {len(frames)} seed frames of {min(map(len, frames))}-{max(map(len, frames))} bytes, "
          f"budget {args.fuzz_seconds:g} s / {args.fuzz_iterations} iterations")
    result = fuzz(frames, seconds=args.fuzz_seconds, iterations=args.fuzz_iterations, seed=args.seed)
    print(f"fuzz: {result['iterations']} inputs in {result['seconds']:.1f} s: {result['refused']} refused "
          f"with FrameFormatError, {result['decoded']} decoded, 0 other exceptions; worst decode "
          f"{1e3 * result['worst_decode_s']:.2f} ms, worst peak allocation "
          f"{result['worst_peak_bytes']} bytes ({result['worst_peak_per_input_byte']:.0f} per input byte "
          "at worst, on the smallest inputs)")
    for reason, count in result["top_reasons"]:
        print(f"  {count:>6}  {reason}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
