"""Logging: the library logs through `logging` (a logger per module, no prints, no handlers of its
own); the command line shows the records on stderr at the level -v/-q ask for, without breaking a
progress bar, and leaves logging as it found it."""

from __future__ import annotations

import ast
import io
import logging
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import sparsescan
from sparsescan.cli import LIBRARY_LOGGER, ProgressSafeHandler, log_level, main

PACKAGE = Path(sparsescan.__file__).resolve().parent
#: Where output to the terminal belongs: the command line.
CLI_PARTS = ("cli.py", "commands")
LOGGING_CALLS = {"debug", "info", "warning", "warn", "error", "exception", "critical", "log"}


def _library_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] not in CLI_PARTS:
            yield relative, ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def test_the_library_prints_nothing():
    printing = [f"{relative}:{node.lineno}" for relative, tree in _library_modules() for node in ast.walk(tree)
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print"]
    assert not printing, f"print() outside the command line (log through a module logger instead): {printing}"


def test_library_modules_log_through_their_own_logger_and_configure_nothing():
    found = []
    for relative, tree in _library_modules():
        names = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
        if "logging" not in names:
            continue
        found.append(relative)
        root_calls, configuring, per_module = [], [], False
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                    isinstance(node.func.value, ast.Name) and node.func.value.id == "logging":
                if node.func.attr in LOGGING_CALLS:
                    root_calls.append(node.lineno)  # logging.info(...) logs on the root logger
                if node.func.attr == "basicConfig":
                    configuring.append(node.lineno)
                if node.func.attr == "getLogger" and [ast.unparse(arg) for arg in node.args] == ["__name__"]:
                    per_module = True
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "addHandler":
                configuring.append(node.lineno)
        assert per_module, f"{relative} imports logging but has no logging.getLogger(__name__)"
        assert not root_calls, f"{relative} logs on the root logger at lines {root_calls}"
        assert not configuring, f"{relative} configures logging (lines {configuring}); only the CLI does"
    assert len(found) >= 3  # the data layer and completion log what they do


def test_levels_asked_for_on_the_command_line():
    assert log_level(0, 0) == logging.WARNING
    assert log_level(1, 0) == logging.INFO
    assert log_level(2, 0) == log_level(5, 0) == logging.DEBUG
    assert log_level(0, 1) == logging.ERROR


def _invoke(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


@pytest.fixture()
def kitti_range(data_dir):
    if not (data_dir / "kitti/object/training/velodyne/000000.bin").is_file():
        pytest.skip("the KITTI frame is not in the test data")
    return ["sample", "kitti/000000/range", "--data-dir", str(data_dir), "--ratio", "0.1", "--sampler", "grid"]


def test_verbose_shows_what_the_library_reports_on_stderr_only(kitti_range):
    quiet_default = _invoke(*kitti_range)
    assert quiet_default.exit_code == 0 and quiet_default.stderr == ""
    verbose = _invoke("-v", *kitti_range)
    assert verbose.exit_code == 0
    assert "INFO: kitti/000000/range: 65x502" in verbose.stderr and "with a return" in verbose.stderr
    assert "INFO" not in verbose.stdout and verbose.stdout.splitlines()[0] == quiet_default.stdout.splitlines()[0]
    detailed = _invoke("-vv", "data", "fetch", "kitti/000000/range", "--data-dir", kitti_range[3])
    assert "DEBUG sparsescan.data.fetch: kitti/000000/range" not in detailed.stderr  # not downloadable: no fetch
    detailed = _invoke("-vv", "data", "fetch", "Aloe", "--data-dir", kitti_range[3])
    assert "DEBUG sparsescan.data.fetch: middlebury/2006/Aloe: already present" in detailed.stderr


def test_quiet_hides_warnings_but_not_errors(monkeypatch, kitti_range):
    import sparsescan.data.kitti as kitti

    def loud(*args, **kwargs):
        kitti.logger.warning("a warning the library gives")
        kitti.logger.error("an error the library logs")
        return original(*args, **kwargs)

    original = kitti.load_kitti_object
    monkeypatch.setattr(kitti, "load_kitti_object", loud)
    default = _invoke(*kitti_range)
    assert "WARNING: a warning the library gives" in default.stderr and "ERROR: an error" in default.stderr
    quiet = _invoke("-q", *kitti_range)
    assert "a warning" not in quiet.stderr and "ERROR: an error the library logs" in quiet.stderr
    both = CliRunner().invoke(main, ["-v", "-q", *kitti_range])
    assert both.exit_code == 2 and "not both" in both.output


def test_the_command_line_leaves_logging_as_it_found_it(kitti_range):
    logger = logging.getLogger(LIBRARY_LOGGER)
    handlers, level = list(logger.handlers), logger.level
    _invoke("-vv", *kitti_range)
    assert logger.handlers == handlers and logger.level == level


def test_a_record_does_not_break_a_progress_bar(monkeypatch):
    from tqdm import tqdm

    stderr = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stderr)
    handler = ProgressSafeHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    bar = tqdm(total=10, file=sys.stderr, desc="work", ascii=True, mininterval=0, miniters=1)
    bar.update(3)
    handler.emit(logging.LogRecord("sparsescan.test", logging.INFO, __file__, 1, "half way", None, None))
    bar.update(2)
    bar.close()
    text = stderr.getvalue()
    before, _, after = text.partition("INFO: half way\n")
    assert after and before.endswith(("\r", "\n")), f"the record is not on a line of its own: {text!r}"
    assert "3/10" in before and "5/10" in after  # the bar was drawn before and redrawn after the record


def test_a_python_warning_of_the_library_is_one_warning_line_and_quiet_hides_it():
    import warnings

    shown = warnings.showwarning
    default = _invoke("sample", "--sampler", "knn-streaming", "--ratio", "0.1")
    lines = [line for line in default.stderr.splitlines() if line.strip()]
    assert lines and lines[0].startswith("WARNING: knn-streaming spent")
    assert not any("registry.py" in line or "RuntimeWarning" in line for line in lines)
    quiet = _invoke("-q", "sample", "--sampler", "knn-streaming", "--ratio", "0.1")
    assert "knn-streaming spent" not in quiet.stderr
    assert warnings.showwarning is shown  # the command line leaves warnings as it found them
