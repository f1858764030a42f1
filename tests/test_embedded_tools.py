"""The host-side tools of the embedded harness (native/embedded, benchmarks/bench_embedded.py):
the frame blob's layout, the instruction counter's weighting of QEMU's trace, and the panic-path
walk over a disassembly. The harness itself runs under QEMU in `make embedded` (.ci/embedded.sh)."""

from __future__ import annotations

import importlib.util
import math
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


frame_blob = _load("frame_blob", ROOT / "native" / "embedded" / "frame_blob.py")
panic_paths = _load("panic_paths", ROOT / "native" / "embedded" / "panic_paths.py")
bench_embedded = _load("bench_embedded", ROOT / "benchmarks" / "bench_embedded.py")


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data, self.at = data, 0

    def take(self, n: int) -> bytes:
        chunk = self.data[self.at:self.at + n]
        self.at += n + (-n % 4)
        return chunk

    def u32(self) -> int:
        return struct.unpack("<I", self.take(4))[0]

    def f64(self) -> float:
        return struct.unpack("<d", self.take(8))[0]


def _disparity(height: int = 40, width: int = 52) -> np.ndarray:
    rows, cols = np.mgrid[0:height, 0:width]
    disc = (rows - height / 2) ** 2 + (cols - width / 3) ** 2 < (height / 4) ** 2
    values = np.where(disc, 200, 40 + cols).astype(np.uint8)
    values[3, 5] = 0  # an unknown pixel: a no-return in the pilot image
    return values


def test_the_blob_holds_the_frame_and_the_host_kernels_patterns_in_its_documented_layout():
    native = pytest.importorskip("sparsescan._native")
    disparity = _disparity()
    blob, lines = frame_blob.build_blob(disparity)
    reader = _Reader(blob)
    assert reader.take(4) == b"SSEB" and reader.u32() == frame_blob.VERSION
    height, width = reader.u32(), reader.u32()
    assert (height, width) == disparity.shape
    assert reader.take(height * width) == disparity.tobytes()
    cases = reader.u32()
    assert cases == len(lines) == len(frame_blob.RATIOS) * (len(frame_blob.SOLVERS) + 2)
    for _ in range(cases):
        kind, xi, pilot_ratio, count, solver = reader.u32(), reader.f64(), reader.f64(), reader.u32(), reader.u32()
        seed = reader.u32() | reader.u32() << 32
        iterations, given_flag, given_tau, tau = reader.u32(), reader.u32(), reader.f64(), reader.f64()
        nh, nw = reader.u32(), reader.u32()
        selected = np.unpackbits(np.frombuffer(reader.take(reader.u32()), np.uint8), bitorder="little")[:nh * nw]
        s2 = np.frombuffer(reader.take(4 * reader.u32()), "<u4").astype(np.int64)
        assert pilot_ratio == frame_blob.ALPHA * xi and seed == frame_blob.SEED
        rows, cols = native.grid_positions(height, pilot_ratio), native.grid_positions(width, pilot_ratio)
        assert (nh, nw) == (len(rows), len(cols))
        x1 = frame_blob.pilot_image(disparity, rows, cols)
        assert count == math.floor(0.25 * nh * nw + 0.5)
        if kind == 0:
            solver_name = {code: name for name, code in frame_blob.SOLVERS.items()}[solver]
            expected = native.refine_knn(x1, rows, cols, height, width, count=count, seed=seed, solver=solver_name,
                                         iterations=iterations)
        else:
            expected = native.stream_refine(x1, rows, cols, height, width, count=count, seed=seed,
                                            tau=given_tau if given_flag else None)
        assert np.array_equal(selected.astype(bool), expected[0])
        assert np.array_equal(s2, expected[1])
        assert tau == expected[2]
    assert reader.at == len(blob)


def test_the_pilot_image_reads_unknown_pixels_as_no_returns():
    disparity = np.array([[0, 51], [255, 102]], dtype=np.uint8)
    x1 = frame_blob.pilot_image(disparity, np.array([0, 1]), np.array([0, 1]))
    assert np.isnan(x1[0, 0])
    assert x1[0, 1] == 51 / 255 and x1[1, 0] == 1.0 and x1[1, 1] == 102 / 255


def test_corrupt_flips_one_bit_of_the_last_expected_index(tmp_path):
    pytest.importorskip("sparsescan._native")
    data = tmp_path / "middlebury" / "2005" / "Art"
    data.mkdir(parents=True)
    import imageio.v3 as iio

    iio.imwrite(data / "disp1.png", _disparity())
    good, bad = tmp_path / "good.blob", tmp_path / "bad.blob"
    assert frame_blob.main(["--data", str(tmp_path), "--out", str(good)]) == 0
    assert frame_blob.main(["--data", str(tmp_path), "--out", str(bad), "--corrupt"]) == 0
    difference = np.frombuffer(good.read_bytes(), np.uint8) ^ np.frombuffer(bad.read_bytes(), np.uint8)
    assert np.flatnonzero(difference).tolist() == [len(difference) - 4]
    assert difference[-4] == 1


def test_a_missing_data_folder_is_refused_naming_the_option(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        frame_blob.main(["--data", str(tmp_path), "--out", str(tmp_path / "x.blob")])
    assert exit_info.value.code == 2
    assert "--data: no Art disparity" in capsys.readouterr().err


def _log(blocks: dict[str, int], executed: list[str]) -> list[str]:
    """A QEMU log: each block translated (in_asm) before its first execution (exec)."""
    lines, translated = [], set()
    for pc in executed:
        if pc not in translated:
            translated.add(pc)
            lines += ["----------------\n", "IN: f\n"]
            lines += [f"0x{int(pc, 16) + 4 * i:08x}:  00000013          nop\n" for i in range(blocks[pc])]
            lines.append("\n")
        lines.append(f"Trace 0: 0x7f0000000000 [00000000/{pc}/00107600/00000200] f\n")
    return lines


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.sampled_from(["00001000", "00002000", "00003000"]), max_size=12), min_size=1, max_size=5))
def test_each_interval_counts_the_instructions_of_the_blocks_executed_inside_it(intervals):
    blocks = {"00001000": 3, "00002000": 7, "00003000": 1, "0000a000": 2, "0000b000": 2, "00009000": 5}
    executed = ["00009000"]
    for inside in intervals:
        executed += ["0000a000", *inside, "0000b000", "00009000"]
    counts = bench_embedded.count_intervals(_log(blocks, executed), "0000a000", "0000b000")
    assert counts == [sum(blocks[pc] for pc in inside) for inside in intervals]


RISCV_DISASSEMBLY = """
00010000 <sparsescan_embedded::api_refine_knn>:
; /k/src/pipeline.rs:60
   10000: 00 00 00 00 	auipc	ra, 0
   10004: 00 00 00 00 	jalr	32(ra)
   10008: 00 00 00 00 	beqz	a0, 0x10010 <.L0 >
   1000c: 00 00 00 00 	ret
00010010 <.L0 >:
   10010: 00 00 00 00 	j	0x10040 <core::panicking::panic_bounds_check>
00010020 <sparsescan_kernel::gradient::gradient_magnitude>:
   10020: 00 00 00 00 	ret
00010030 <sparsescan_embedded::api_pilot_axis>:
   10030: 00 00 00 00 	jal	0x10020 <sparsescan_kernel::gradient::gradient_magnitude>
   10034: 00 00 00 00 	ret
00010040 <core::panicking::panic_bounds_check>:
   10040: 00 00 00 00 	j	0x10040 <core::panicking::panic_bounds_check>
"""

ARM_DISASSEMBLY = """
00000100 <sparsescan_embedded::api_expand>:
     100: 00 00 00 00 	bl	0x200 <sparsescan_kernel::expand::expand_checked> @ imm = #252
     104: 00 00 00 00 	bx	lr
00000200 <sparsescan_kernel::expand::expand_checked>:
; /k/src/expand.rs:144
     200: 00 00 00 00 	cbz	r0, 0x20a <$t+0xa>
     202: 00 00 00 00 	blx	r3
     204: 00 00 00 00 	b.w	0x300 <core::panicking::panic_const::panic_const_div_by_zero> @ imm = #248
     208: d4 d4       	bmi	0x1b4 <sparsescan_embedded::api_expand+0x4> @ imm = #-88
00000300 <core::panicking::panic_const::panic_const_div_by_zero>:
     300: 00 00 00 00 	b	0x300 <core::panicking::panic_const::panic_const_div_by_zero>
"""


def test_the_walk_follows_auipc_jalr_pairs_and_local_labels_to_a_panic():
    functions = panic_paths.call_graph(RISCV_DISASSEMBLY)
    paths, indirect = panic_paths.panic_paths(functions, "sparsescan_embedded::api_refine_knn")
    assert [path[-1].split(" (")[0] for path in paths] == ["core::panicking::panic_bounds_check"]
    assert indirect == []
    assert panic_paths.panic_paths(functions, "sparsescan_embedded::api_pilot_axis") == ([], [])


def test_the_walk_reports_arm_calls_with_their_source_line_and_indirect_calls():
    functions = panic_paths.call_graph(ARM_DISASSEMBLY)
    paths, indirect = panic_paths.panic_paths(functions, "sparsescan_embedded::api_expand")
    assert len(paths) == 1 and "panic_const_div_by_zero (called at /k/src/expand.rs:144)" in paths[0][-1]
    assert len(indirect) == 1 and "blx r3" in indirect[0]


@pytest.mark.parametrize(("disassembly", "status", "expected"), [
    (RISCV_DISASSEMBLY, 1, "PANIC: api_refine_knn -> panic_bounds_check (called at /k/src/pipeline.rs:60)"),
    (ARM_DISASSEMBLY, 1, "indirect call (target unknown): sparsescan_kernel::expand::expand_checked: blx r3"),
    (RISCV_DISASSEMBLY.split("00010040 <core::panicking")[0].replace(
        "   10010: 00 00 00 00 \tj\t0x10040 <core::panicking::panic_bounds_check>\n", ""), 0, "api_refine_knn: no panic reachable"),
])
def test_any_panic_path_or_indirect_call_fails_the_check_and_none_passes(monkeypatch, capsys, disassembly, status, expected):
    # No allow list: one path from one entry point is enough to fail.
    monkeypatch.setattr(panic_paths, "disassemble", lambda objdump, elf: disassembly)
    assert panic_paths.main(["harness.elf"]) == status
    assert expected in capsys.readouterr().out
