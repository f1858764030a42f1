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

from corpus.build import SCENE, build_corpus
from sparsescan.cli import main

LONG = "9" * 160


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
    return cases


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
    result = CliRunner().invoke(main, argv, catch_exceptions=True)
    stderr = result.stderr
    assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit), (
        f"{argv}: {type(result.exception).__name__}: {result.exception}")
    assert result.exit_code != 0, f"{argv} succeeded: {result.output}"
    assert "Traceback" not in result.output, result.output
    lines = [line for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("Error:")]
    assert len(errors) == 1 and lines[-1] == errors[0], f"{argv}: not one error line:\n{stderr}"
    after = {**_files(corpus_root), **_files(tmp_path)}
    assert after == before, f"{argv} wrote or changed {sorted(set(after.items()) ^ set(before.items()))}"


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
