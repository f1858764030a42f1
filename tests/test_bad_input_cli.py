"""Every CLI verb against every bad file and option of the corpus (tests/corpus/build.py).

Each case must end in a one-line error (one ``Error:`` line, last; no traceback), a non-zero exit,
and no file written anywhere: not in the output folder, not beside the inputs, not in the
working directory. A verb added to ``sparsescan --help`` without a case here fails
``test_every_verb_has_bad_input_cases``.
"""

from __future__ import annotations

import click

import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from corpus.build import SCENE, STORE_DAMAGE, build_corpus
from sparsescan.cli import main

LONG = "9" * 160
#: The longest error line a case may print (the CLI cuts at 600 characters).
MAX_ERROR_LINE = 700
#: Seconds a case may take: a refusal comes before any work.
CASE_SECONDS = 10


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    return build_corpus(tmp_path_factory.mktemp("corpus"))


def _cases():
    """(verb, argument builder, id): each builder takes (corpus, out folder) and gives the argv."""
    cases = []

    def add(verb, build, name):
        cases.append(pytest.param(verb, build, id=f"{verb}-{name}"))

    # reconstruct: every damaged samples file, and -o into a missing folder / a wrong extension
    for name in ("empty", "text", "truncated", "truncated-to-header", "flipped-bytes", "npy-renamed",
                 "pickle-renamed", "random-bytes", "pickled-member", "pickled-shape", "huge-shape",
                 "overflowing-shape", "uint64-shape", "negative-shape", "float-shape", "declares-1e12-indices",
                 "declares-huge-values", "short-member", "bad-npy-header", "missing-values", "2d-indices",
                 "complex-values", "values-above-range", "values-below-range", "values-inf", "index-outside",
                 "repeated-index", "no-samples"):
        add("reconstruct", lambda c, o, n=name: ["reconstruct", str(c["samples"][n]), "--reconstructor", "linear",
                                                  "-o", str(o / "depth.npy")], name)
    for name, target in (("missing-folder", "missing/depth.npy"), ("extension", "depth.tiff"), ("folder", ".")):
        add("reconstruct", lambda c, o, t=target: ["reconstruct", str(c["valid"]["samples"]), "--reconstructor",
                                                    "linear", "-o", str(o / t)], f"output-{name}")

    # unpack: every damaged frame, and bad outputs
    for name in ("empty", "truncated", "flipped-bit", "npz-renamed", "random-bytes", "huge-image",
                 "too-many-samples", "trailing-bytes", "lying-params"):
        add("unpack", lambda c, o, n=name: ["unpack", str(c["frames"][n]), "-o", str(o / "samples.npz")], name)
    for name, target in (("missing-folder", "missing/s.npz"), ("extension", "s.txt")):
        add("unpack", lambda c, o, t=target: ["unpack", str(c["valid"]["frame"]), "-o", str(o / t)], f"output-{name}")

    # the verbs that read a SCENE: every damaged depth file
    scene_verbs = {
        "sample": lambda scene, o: ["sample", scene, "--ratio", "0.2", "-o", str(o / "pattern.png")],
        "run": lambda scene, o: ["run", scene, "--ratio", "0.2", "--reconstructor", "linear",
                                 "-o", str(o / "run.png")],
        "pack": lambda scene, o: ["pack", scene, "--ratio", "0.2", "-o", str(o / "frame.ssf")],
        "timing": lambda scene, o: ["timing", scene, "--sampler", "grid"],
    }
    for verb, build in scene_verbs.items():
        for name in ("random-png", "empty-png", "huge-png", "long-side-png", "truncated-png", "huge-npy",
                     "pickled-npy", "huge-pfm", "overflowing-pfm", "short-pfm", "text-npy", "unknown-suffix",
                     "missing", "folder"):
            add(verb, lambda c, o, b=build, n=name: b(str(c["scenes"][n]), o), name)
        add(verb, lambda c, o, b=build: b("no/such/registry-name", o), "unknown-name")
        add(verb, lambda c, o, b=build: b("synthetic/planes?shape=30000x30000", o), "huge-synthetic")
    # -o into a missing folder or with an extension nothing writes
    for verb, suffix in (("sample", "png"), ("run", "png"), ("pack", "ssf")):
        build = scene_verbs[verb]
        add(verb, lambda c, o, b=build, s=suffix: _with_output(b(SCENE, o), str(o / "missing" / f"x.{s}")),
            "output-missing-folder")
        add(verb, lambda c, o, b=build: _with_output(b(SCENE, o), str(o / "x.unsupported")), "output-extension")
    # sampler options out of range
    for name, extra in (("ratio-above-one", ["--ratio", "2"]), ("ratio-nan", ["--ratio", "nan"]),
                        ("ratio-negative", ["--ratio", "-0.1"]), ("seed-2^70", ["--seed", str(2**70)]),
                        ("seed-negative", ["--seed", "-1"]), ("k-3", ["--k", "3"]),
                        ("alpha-0.1", ["--alpha", "0.1"])):
        add("sample", lambda c, o, e=extra: ["sample", SCENE, "--ratio", "0.2", *e], name)
    add("sample", lambda c, o: ["sample", SCENE, "--ratio", "0.2", "--bits", "0"], "bits-0")
    add("pack", lambda c, o: ["pack", SCENE, "--ratio", "0.2", "--bits", "17", "-o", str(o / "f.ssf")], "bits-17")

    # budget: every bad option
    for name, extra in (("chi-empty", ["--chi", ""]), ("chi-commas", ["--chi", ",,"]), ("chi-text", ["--chi", "abc"]),
                        ("chi-negative", ["--chi", "-0.1"]), ("chi-nan", ["--chi", "nan"]),
                        ("size-160-digits", ["--size", f"{LONG}x{LONG}"]), ("size-zero", ["--size", "0x5"]),
                        ("size-one-side", ["--size", "512"]), ("size-huge", ["--size", "30000x30000"]),
                        ("alpha-0.1", ["--alpha", "0.1"]), ("alpha-2", ["--alpha", "2"]),
                        ("bits-0", ["--bits", "0"]), ("bits-99", ["--bits", "99"])):
        add("budget", lambda c, o, e=extra: ["budget", *e], name)
    # timing: bad scanner options
    for name, extra in (("fps-0", ["--fps", "0"]), ("fps-nan", ["--fps", "nan"]), ("fov-text", ["--fov", "abc"]),
                        ("depth-range-one", ["--depth-range", "5"]), ("settle-negative", ["--settle-us", "-1"])):
        add("timing", lambda c, o, e=extra: ["timing", SCENE, "--sampler", "grid", *e], name)

    # stream: bad sequences and options
    for name in ("random-png", "truncated-png", "huge-npy", "pickled-npy", "missing"):
        add("stream", lambda c, o, n=name: ["stream", str(c["scenes"][n]), "--ratio", "0.2"], name)
    add("stream", lambda c, o: ["stream", str(o), "--ratio", "0.2"], "empty-folder")
    add("stream", lambda c, o: ["stream", "synthetic/planes-moving?frames=0", "--ratio", "0.2"], "zero-frames")
    add("stream", lambda c, o: ["stream", "synthetic/planes-moving?frames=10**9", "--ratio", "0.2"], "frames-text")
    for name, extra in (("fps-0", ["--fps", "0"]), ("fps-nan", ["--fps", "nan"]), ("ratio-2", ["--ratio", "2"]),
                        ("bits-0", ["--bits", "0"])):
        add("stream", lambda c, o, e=extra: ["stream", "synthetic/planes-moving?frames=2", "--ratio", "0.2", *e], name)
    add("stream", lambda c, o: ["stream", "synthetic/planes-moving?frames=2", "--ratio", "0.2",
                                "-o", str(o / "missing" / "plot.png")], "output-missing-folder")
    add("stream", lambda c, o: ["stream", "synthetic/planes-moving?frames=2", "--ratio", "0.2",
                                "-o", str(o / "plot.unsupported")], "output-extension")
    add("stream", lambda c, o: ["stream", "synthetic/planes-moving?frames=2", "--ratio", "0.2",
                                "--points", str(o / "cloud.ply")], "points-without-geometry")

    # complete: every damaged PNG as SPARSE, --truth or --image; no return; bad outputs
    for name in ("random-png", "empty-png", "huge-png", "long-side-png", "truncated-png", "missing", "folder",
                 "colour-png", "no-returns-depth"):
        add("complete", lambda c, o, n=name: ["complete", str(c["scenes"][n]), "-o", str(o / "d.png")], name)
    for option, names in (("--truth", ("random-png", "truncated-png", "colour-png", "no-returns-depth")),
                          ("--image", ("random-png", "small-colour-png", "no-returns-depth"))):
        for name in names:
            add("complete", lambda c, o, p=option, n=name: ["complete", str(c["valid"]["depth_png"]), "-o",
                                                             str(o / "d.png"), p, str(c["scenes"][n])],
                f"{option[2:]}-{name}")
    for name, target in (("missing-folder", "missing/d.png"), ("extension", "d.npy")):
        add("complete", lambda c, o, t=target: ["complete", str(c["valid"]["depth_png"]), "-o", str(o / t)],
            f"output-{name}")

    # experiment, reproduce, report: damaged specs and stores
    for name in ("not-toml", "empty", "binary"):
        add("experiment", lambda c, o, n=name: ["experiment", str(c["specs"][n]), "--store", str(o / "s.sqlite")],
            name)
    for name in ("random-bytes", "empty", "npz"):
        add("report", lambda c, o, n=name: ["report", str(c["stores"][n]), "-o", str(o / "report")], name)
    for name in ("random-bytes", "npz"):
        add("reproduce", lambda c, o, n=name: ["reproduce", "table1", "--quick", "--store", str(c["stores"][n])], name)
    add("reproduce", lambda c, o: ["reproduce", "table99"], "unknown-table")
    # data: a file given as the data folder, an unknown scene (refused before any download)
    add("data", lambda c, o: ["data", "list", "--data-dir", str(c["valid"]["samples"])], "data-dir-is-a-file")
    add("data", lambda c, o: ["data", "fetch", "NoSuchScene", "--data-dir", str(o / "data")], "fetch-unknown")
    _hostile_cases(add)
    return cases


def _link(folder: Path, name: str, target) -> str:
    """A symbolic link ``folder/name`` to ``target``, made by the case in its own output folder."""
    link = folder / name
    os.symlink(target, link)
    return str(link)


def _hostile_cases(add) -> None:
    """Issue 23's kinds: writes through links and into devices, inputs that never end, sizes past
    the memory budget, work without a bound, values that overflowed into tracebacks, and the
    cases that were silently accepted."""
    run = ["--ratio", "0.2", "--reconstructor", "nearest"]
    valid_frame = lambda c: str(c["valid"]["frame"])  # noqa: E731
    valid_samples = lambda c: str(c["valid"]["samples"])  # noqa: E731
    # outputs: a link to a file elsewhere (even one that exists), a dangling link, a pipe, a device
    outputs = {
        "sample": lambda c, target: ["sample", SCENE, "--ratio", "0.2", "-o", target],
        "run": lambda c, target: ["run", SCENE, *run, "-o", target],
        "pack": lambda c, target: ["pack", SCENE, "--ratio", "0.2", "-o", target],
        "unpack": lambda c, target: ["unpack", valid_frame(c), "-o", target],
        "reconstruct": lambda c, target: ["reconstruct", valid_samples(c), "--reconstructor", "nearest", "-o", target],
        "stream": lambda c, target: ["stream", "synthetic/planes-moving?frames=2&shape=24x32", "--ratio", "0.2",
                                     "-o", target],
    }
    suffixes = {"sample": ".png", "run": ".png", "pack": ".ssf", "unpack": ".npz", "reconstruct": ".npy",
                "stream": ".png"}
    for verb, build in outputs.items():
        suffix = suffixes[verb]
        add(verb, lambda c, o, b=build, s=suffix: b(c, _link(o, "x" + s, c["hostile"]["elsewhere"])), "output-link")
        # a dangling link into another folder that exists: followed, it would create a file there
        add(verb, lambda c, o, b=build, s=suffix: b(c, _link(o, "x" + s, c["hostile"]["elsewhere-folder"] / f"new{s}")),
            "output-dangling-link")
        add(verb, lambda c, o, b=build: b(c, str(o / ("x" * 5000 + ".png"))), "output-name-5000-characters")
    for verb, suffix in (("unpack", ".npz"), ("pack", ".ssf"), ("reconstruct", ".npy")):
        add(verb, lambda c, o, b=outputs[verb], s=suffix: b(c, str(c["hostile"][f"pipe{s}"])), "output-pipe")
    add("pack", lambda c, o: outputs["pack"](c, _link(o, "null.ssf", "/dev/null")), "output-link-to-dev-null")
    complete = lambda c, sparse, target: ["complete", sparse, "--reconstructor", "nearest", "-o", target]  # noqa: E731
    add("complete", lambda c, o: complete(c, str(c["valid"]["depth_png"]),
                                          _link(o, "d.png", c["hostile"]["elsewhere"])), "output-link")
    add("complete", lambda c, o: complete(c, str(c["hostile"]["pipe.png"]), str(o / "d.png")), "sparse-pipe")
    add("complete", lambda c, o: complete(c, str(c["hostile"]["zero.npy"]), str(o / "d.png")), "sparse-link-to-device")
    add("run", lambda c, o: ["run", "kitti/000000/range", *run, "--points", str(c["hostile"]["pipe.ply"])],
        "points-pipe")  # with SPARSESCAN_DATA the scan loads and --points is refused; without, the scene is
    for verb in ("reproduce", "experiment"):
        spec = (lambda c: ["reproduce", "table1", "--quick"]) if verb == "reproduce" else (
            lambda c: ["experiment", str(c["specs"]["valid"])])
        for name, store in (("dev-zero", lambda c, o: "/dev/zero"),
                            ("pipe", lambda c, o: str(c["hostile"]["pipe.sqlite"])),
                            ("link", lambda c, o: _link(o, "s.sqlite", c["hostile"]["elsewhere"]))):
            add(verb, lambda c, o, s=spec, st=store: [*s(c), "--store", st(c, o)], f"store-{name}")
    add("report", lambda c, o: ["report", str(c["stores"]["sound"]), "-o", ""], "output-empty-name")
    add("report", lambda c, o: ["report", str(c["stores"]["sound"]), "-o",
                                _link(o, "r", c["hostile"]["elsewhere-folder"])], "output-link-to-folder")
    add("reproduce", lambda c, o: ["reproduce", "table1", "--quick", "--report", "", "--store",
                                   str(o / "s.sqlite")], "report-empty-name")
    # inputs that never end: pipes, devices, link loops
    add("unpack", lambda c, o: ["unpack", str(c["hostile"]["pipe.ssf"])], "pipe")
    for name in ("pipe.npz", "zero.npz", "urandom.npz", "loop.npz"):
        add("reconstruct", lambda c, o, n=name: ["reconstruct", str(c["hostile"][n]), "--reconstructor", "nearest",
                                                 "-o", str(o / "d.npy")], name.replace(".npz", ""))
    add("report", lambda c, o: ["report", str(c["hostile"]["pipe.sqlite"]), "-o", str(o / "r")], "pipe")
    add("experiment", lambda c, o: ["experiment", str(c["hostile"]["pipe.toml"]), "--store", str(o / "s.sqlite")],
        "pipe")
    for name in ("pipe.png", "zero.npy", "pipe.ply"):
        add("sample", lambda c, o, n=name: ["sample", str(c["hostile"][n]), "--ratio", "0.2"], f"scene-{name}")
    add("stream", lambda c, o: ["stream", str(c["hostile"]["hostile-frames"]), "--ratio", "0.2"],
        "folder-of-pipes-and-loops")
    for name, folder in (("dev-null", lambda c: "/dev/null"), ("pipe", lambda c: str(c["hostile"]["pipe.npz"]))):
        add("data", lambda c, o, f=folder: ["data", "list", "--data-dir", f(c)], f"data-dir-{name}")
    # sizes past the limits, or past the memory budget
    for name, scene in (("resize-2^28", "synthetic/planes?shape=24x32&size=16384x16384"),
                        ("resize-2^26", "synthetic/planes?shape=24x32&size=16384x4096"),
                        ("synthetic-8192x8192", "synthetic/planes?shape=8192x8192")):
        add("sample", lambda c, o, s=scene: ["sample", s, "--ratio", "0.2"], name)
    # work without a bound
    for name, extra in (("biharmonic-iterations-2^31", ["--reconstructor", "biharmonic", "--biharmonic-iterations",
                                                        "2147483648"]),
                        ("max-iterations-2^63", ["--reconstructor", "l1-tv2", "--max-iterations", str(2**63)]),
                        ("wavelet-levels-100", ["--reconstructor", "admm-wt", "--wavelet-levels", "100"]),
                        ("wavelet-levels-2^63-1", ["--reconstructor", "admm-wt", "--wavelet-levels", str(2**63 - 1)]),
                        ("gamma-1e308", ["--reconstructor", "admm-wt", "--gamma", "1e308", "--max-iterations", "3"])):
        add("run", lambda c, o, e=extra: ["run", SCENE, "--ratio", "0.2", *e], name)
    add("sample", lambda c, o: ["sample", SCENE, "--ratio", "0.2", "--iterations", str(2**63)], "iterations-2^63")
    for name, extra in (("jobs-2^63", ["--jobs", str(2**63)]), ("dask-workers-2^63", ["--dask-workers", str(2**63)])):
        add("reproduce", lambda c, o, e=extra: ["reproduce", "table1", "--quick", *e, "--store", str(o / "s.sqlite")],
            name)
    add("experiment", lambda c, o: ["experiment", str(c["specs"]["1001-scenes"]), "--store", str(o / "s.sqlite")],
        "1001-scenes")
    # values that ended in tracebacks
    for verb in ("timing", "stream"):
        scene = SCENE if verb == "timing" else "synthetic/planes-moving?frames=2&shape=24x32"
        add(verb, lambda c, o, v=verb, s=scene: [v, s, "--ratio", "0.2", "--fps", "5e-324"], "fps-5e-324")
    for name, extra in (("timeout-0", ["--timeout", "0"]), ("timeout-nan", ["--timeout", "nan"]),
                        ("timeout-negative", ["--timeout", "-1"]), ("timeout-inf", ["--timeout", "inf"]),
                        ("timeout-1e308", ["--timeout", "1e308"]), ("deadline-0", ["--deadline", "0"]),
                        ("mirror-empty", ["--mirror", ""]), ("mirror-bad-ipv6", ["--mirror", "http://[::1"]),
                        ("mirror-bad-port", ["--mirror", "http://127.0.0.1:99999/"]),
                        ("mirror-ftp", ["--mirror", "ftp://127.0.0.1/"])):
        add("data", lambda c, o, e=extra: ["data", "fetch", "Aloe", *e, "--data-dir", str(o / "data")], f"fetch-{name}")
    add("sample", lambda c, o: ["sample", "a" * 100_000 + ".png", "--ratio", "0.2"], "scene-name-100000-characters")
    for name in STORE_DAMAGE:
        add("report", lambda c, o, n=name: ["report", str(c["stores"][n]), "-o", str(o / "r")], f"store-{name}")
    # silently accepted before
    for name, scene in (("seed-twice", "synthetic/planes?seed=1&seed=2&shape=24x32"),
                        ("columns-twice", "kitti/000000/range?columns=5&columns=6")):
        add("sample", lambda c, o, s=scene: ["sample", s, "--ratio", "0.2"], f"query-{name}")
    add("budget", lambda c, o: ["budget", "--chi", "0.1,,0.2"], "chi-empty-item")
    add("budget", lambda c, o: ["budget", "--size", ""], "size-empty")
    for name in ("seed-2^64", "k-5", "draw-unknown"):
        add("unpack", lambda c, o, n=name: ["unpack", str(c["frames"][n]), "-o", str(o / "s.npz")], name)
    add("reconstruct", lambda c, o: ["reconstruct", str(c["samples"]["duplicate-member"]), "--reconstructor",
                                     "nearest", "-o", str(o / "d.npy")], "duplicate-member")


def _with_output(argv: list[str], output: str) -> list[str]:
    argv = list(argv)
    argv[argv.index("-o") + 1] = output
    return argv


CASES = _cases()


def _files(root: Path) -> dict[str, tuple[int, int]]:
    return {str(path): (path.stat().st_size, path.stat().st_mtime_ns)
            for path in root.rglob("*") if path.is_file()}


@pytest.mark.parametrize("verb, build", CASES)
def test_bad_input_gives_one_line_error_and_writes_nothing(corpus, tmp_path, monkeypatch, verb, build):
    out = tmp_path / "out"
    out.mkdir()
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    corpus_root = corpus["valid"]["samples"].parent
    before = {**_files(corpus_root), **_files(tmp_path)}
    argv = build(corpus, out)
    before = {**before, **_files(tmp_path)}  # the links a case makes in its own folder
    result, seconds = _invoke_bounded(argv)
    assert seconds < CASE_SECONDS, f"{_shown(argv)} took {seconds:.1f} s"
    stderr = result.stderr
    assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit), (
        f"{argv}: {type(result.exception).__name__}: {result.exception}")
    assert result.exit_code != 0, f"{argv} succeeded: {result.output}"
    assert "Traceback" not in result.output, result.output
    lines = [line for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("Error:")]
    assert len(errors) == 1 and lines[-1] == errors[0], f"{argv}: not one error line:\n{stderr}"
    assert len(errors[0]) <= MAX_ERROR_LINE, f"{_shown(argv)}: an error line of {len(errors[0])} characters"
    after = {**_files(corpus_root), **_files(tmp_path)}
    assert after == before, f"{argv} wrote or changed {sorted(set(after.items()) ^ set(before.items()))}"


def _invoke_bounded(argv):
    """``main(argv)`` in this process, stopped by SIGALRM if it blocks (a pipe opened for reading
    waits forever); returns the result and the seconds it took."""
    import signal
    import time

    def hung(signum, frame):
        raise TimeoutError(f"{_shown(argv)} still running after {2 * CASE_SECONDS} s")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(2 * CASE_SECONDS)
    start = time.monotonic()
    try:
        result = CliRunner().invoke(main, argv, catch_exceptions=True)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert not isinstance(result.exception, TimeoutError), str(result.exception)
    return result, time.monotonic() - start


def _shown(argv) -> list[str]:
    return [item if len(item) <= 80 else f"{item[:40]}...({len(item)} characters)" for item in map(str, argv)]


def test_every_verb_has_bad_input_cases():
    covered = {param.values[0] for param in CASES}
    assert covered == set(main.list_commands(click.Context(main))), f"verbs without bad-input cases: {set(main.list_commands(click.Context(main))) - covered}"


def test_a_bad_input_in_a_real_process_prints_no_traceback(corpus, tmp_path):
    # CliRunner runs in-process; one real process proves the installed entry point behaves alike.
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    completed = subprocess.run(
        [sys.executable, "-c", "from sparsescan.cli import main; main()", "reconstruct",
         str(corpus["samples"]["huge-shape"]), "--reconstructor", "linear", "-o", str(tmp_path / "d.npy")],
        capture_output=True, text=True, env=env, timeout=120)
    assert completed.returncode != 0
    assert completed.stderr.strip().splitlines() == [completed.stderr.strip()]
    assert "30000x30000" in completed.stderr and "sparsescan.limits" in completed.stderr
    assert not (tmp_path / "d.npy").exists()


def test_a_folder_of_frames_streams_its_maps_and_names_each_entry_it_skips(tmp_path):
    import numpy as np

    frames = tmp_path / "frames"
    frames.mkdir()
    np.save(frames / "a.npy", np.linspace(0.2, 0.8, 24 * 32).reshape(24, 32))
    os.mkfifo(frames / "b.png")
    os.symlink(frames / "c.npy", frames / "c.npy")
    os.symlink("/dev/zero", frames / "d.npy")
    result, seconds = _invoke_bounded(["stream", str(frames), "--ratio", "0.2", "--reconstructor", "nearest"])
    assert result.exit_code == 0, result.output
    skipped = [line for line in result.stderr.splitlines() if "skipped" in line]
    assert [line.split("skipped ")[1] for line in skipped] == [
        "'b.png': a named pipe", "'c.npy': a loop of symbolic links", "'d.npy': a link to a device"]
    assert seconds < CASE_SECONDS


#: Extreme values every numeric option is tried with (issue 23: overflows to inf or 0, huge ints).
EXTREME_FLOATS = ("inf", "-inf", "nan", "0", "-1", "5e-324", "1e308")
EXTREME_INTS = ("0", "-1", str(2**31), str(2**63), "9" * 400)


def _numeric_option_cases():
    """(argv prefix, flag, value) for every numeric option of sample, run and stream that the
    registries generate, given to a sampler or reconstructor that takes it, and for the
    hand-written numeric options of budget, timing, pack and stream."""
    from sparsescan.commands.common import RECONSTRUCTOR_OPTIONS, SAMPLER_OPTIONS

    tiny_run = ["--ratio", "0.2"]
    cases = []
    for option in SAMPLER_OPTIONS + RECONSTRUCTOR_OPTIONS:
        check = option.field.metadata["check"]
        if check not in ("fraction", "positive", "nonnegative", "positive_int", "nonnegative_int"):
            continue  # choices, flags and text are refused by click or the record by name
        values = EXTREME_INTS if check.endswith("_int") else EXTREME_FLOATS
        owner = option.owners[0]
        if option in SAMPLER_OPTIONS:
            prefix = ["sample", SCENE, "--sampler", owner, *tiny_run]
        else:
            prefix = ["run", SCENE, "--sampler", "grid", *tiny_run, "--reconstructor", owner]
            if owner.startswith(("admm", "l1-tv2")) and option.name != "max_iterations":
                prefix += ["--max-iterations", "3"]
        cases += [pytest.param(prefix, option.flag, value, id=f"{prefix[0]}-{owner}-{option.flag}={value[:12]}")
                  for value in values]
    for prefix, flags in ((["budget"], {"--bits": EXTREME_INTS, "--alpha": EXTREME_FLOATS}),
                          (["timing", SCENE, "--sampler", "grid", "--ratio", "0.2"],
                           {"--fps": EXTREME_FLOATS, "--settle-us": EXTREME_FLOATS}),
                          (["stream", "synthetic/planes-moving?frames=2&shape=24x32", "--ratio", "0.2"],
                           {"--fps": EXTREME_FLOATS, "--bits": EXTREME_INTS}),
                          (["sample", SCENE], {"--ratio": EXTREME_FLOATS, "--seed": EXTREME_INTS}),
                          (["pack", SCENE, "--ratio", "0.2", "-o", "f.ssf"], {"--bits": EXTREME_INTS}),
                          (["reproduce", "table1", "--quick", "--store", "s.sqlite"],
                           {"--jobs": EXTREME_INTS, "--dask-workers": EXTREME_INTS}),
                          (["data", "fetch", "Aloe", "--data-dir", "data", "--mirror", "http://127.0.0.1:9/"],
                           {"--timeout": EXTREME_FLOATS, "--deadline": EXTREME_FLOATS})):
        cases += [pytest.param(prefix, flag, value, id=f"{prefix[0]}{flag}={value[:12]}")
                  for flag, values in flags.items() for value in values]
    return cases


@pytest.mark.parametrize("prefix, flag, value", _numeric_option_cases())
def test_every_numeric_option_at_any_value_gives_a_result_or_one_error_line(tmp_path, monkeypatch, prefix, flag,
                                                                           value):
    monkeypatch.chdir(tmp_path)
    argv = [*prefix, flag, value]
    result, seconds = _invoke_bounded(argv)
    assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit), (
        f"{_shown(argv)}: {type(result.exception).__name__}: {str(result.exception)[:300]}")
    assert "Traceback" not in result.output
    assert seconds < CASE_SECONDS, f"{_shown(argv)} took {seconds:.1f} s"
    if result.exit_code != 0:
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        errors = [line for line in lines if line.startswith("Error:")]
        assert len(errors) == 1 and lines[-1] == errors[0], f"{_shown(argv)}: not one error line:\n{result.stderr}"
        assert len(errors[0]) <= MAX_ERROR_LINE
        assert list(tmp_path.iterdir()) == [], f"{_shown(argv)} failed and left {list(tmp_path.iterdir())}"
