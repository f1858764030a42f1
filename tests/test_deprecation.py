"""One deprecation table (sparsescan.deprecation) read by the library and the command line, and one
engine module that refuses a stale compiled kernel."""

import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner

import sparsescan as ss
from sparsescan._version import __version__
from sparsescan.cli import main
from sparsescan.deprecation import DEPRECATIONS, DeprecatedNameConflict, rename_deprecated
from sparsescan.engine import ABI_VERSION, REBUILD_COMMAND
from sparsescan.sampling.registry import SAMPLERS

ROOT = Path(__file__).resolve().parents[1]


def _version(text):
    return tuple(int(part) for part in text.split("."))


@pytest.mark.parametrize("old", sorted(DEPRECATIONS))
def test_every_deprecation_is_current_and_removed_on_time(old):
    entry = DEPRECATIONS[old]
    assert _version(entry.since) < _version(entry.until)
    # Once the package reaches the release that removes it, this fails: remove the old name.
    assert _version(__version__) < _version(entry.until), f"{old}= was due for removal in {entry.until}"


@pytest.mark.parametrize("old", sorted(name for name, entry in DEPRECATIONS.items() if entry.new != "method"))
def test_each_old_option_name_works_in_python_and_on_the_command_line(old):
    new = DEPRECATIONS[old].new
    entries = [entry for entry in SAMPLERS.values() if new in entry.option_names]
    assert entries, f"no sampler takes {new}"
    entry = entries[0]
    options = {"ratio": 0.2, "reconstructor": "nearest"} if entry.name.startswith("twostage") else {"ratio": 0.2}
    value = {"neighbourhood": "diamond", "draw": "deterministic", "alpha": 0.3}[new]
    with pytest.warns(DeprecationWarning, match=f"{old}= is deprecated since sparsescan {DEPRECATIONS[old].since}"):
        record = entry.options_from({**options, old: value})
    assert getattr(record, new) == value
    with pytest.raises(DeprecatedNameConflict, match=f"give {new}= only"):
        entry.options_from({**options, old: value, new: value})
    flag, new_flag = "--" + old.replace("_", "-"), "--" + new.replace("_", "-")
    extra = ["--intermediate-reconstructor", "nearest"] if entry.name.startswith("twostage") else []
    result = CliRunner().invoke(main, ["sample", "--sampler", entry.name, "--ratio", "0.2", flag, str(value), *extra])
    assert result.exit_code == 0, result.output
    assert f"{flag} is deprecated since sparsescan {DEPRECATIONS[old].since}" in result.stderr
    assert f"use {new_flag}" in result.stderr


def test_renaming_leaves_names_the_receiver_does_not_take():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert rename_deprecated({"shape": "square"}, ("ratio",)) == {"shape": "square"}


def test_no_module_but_the_table_raises_a_deprecation_warning():
    sources = [path for path in (ROOT / "src" / "sparsescan").rglob("*.py") if path.name != "deprecation.py"]
    raising = re.compile(r",\s*(warnings\.)?DeprecationWarning\s*[,)]")  # passed to warnings.warn / warn_at_caller
    assert not [path.name for path in sources if raising.search(path.read_text())]


def test_the_compiled_kernel_and_the_python_agree_on_the_abi_version():
    source = (ROOT / "native" / "python" / "src" / "lib.rs").read_text()
    assert int(re.search(r"const ABI_VERSION: u32 = (\d+);", source).group(1)) == ABI_VERSION
    if ss.engine.native_available():
        assert ss.engine.native_kernel().ABI_VERSION == ABI_VERSION


STALE = """
import sys, types
stale = types.ModuleType("sparsescan._native")
stale.ABI_VERSION = 0
sys.modules["sparsescan._native"] = stale
"""


def test_a_stale_kernel_fails_the_import_naming_the_rebuild_command():
    # The first module that needs an engine (the sensor, any sampler) imports sparsescan.engine.
    result = subprocess.run([sys.executable, "-c", STALE + "import sparsescan\nsparsescan.SimulatedLidar\n"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "StaleKernelError" in result.stderr and "stale build: its ABI version is 0" in result.stderr
    assert REBUILD_COMMAND in result.stderr


def test_the_command_line_refuses_a_stale_kernel_in_one_line():
    code = STALE + "sys.argv = ['sparsescan', '--version']\nfrom sparsescan.cli import main\nmain()\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert result.stderr.startswith("Error: the compiled kernel") and REBUILD_COMMAND in result.stderr


def test_the_kernel_stub_declares_what_the_compiled_kernel_has():
    stub = (ROOT / "src" / "sparsescan" / "_native.pyi").read_text()
    names = re.findall(r'^    "(\w+)",$', stub, flags=re.MULTILINE)
    assert "ABI_VERSION" in names
    if ss.engine.native_available():
        kernel = ss.engine.native_kernel()
        assert [name for name in names if not hasattr(kernel, name)] == []
