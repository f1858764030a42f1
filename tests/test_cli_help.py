"""Every command's help stands on its own in an installed package: it points at no repository
file (the wheel carries none of docs/, README.md, ...), and each group lists every command with a
whole sentence, never one cut by click ("timing  Frame-time bounds (eq.") or by the width ("...")."""

from __future__ import annotations

import re

import click
import pytest
from click.testing import CliRunner

from sparsescan.cli import main
from sparsescan.commands.group import CommandGroup, whole_short_help
from sparsescan.experiments.spec import load_spec

# A path into the source tree: docs/x.md, README.md, benchmarks/..., tests/..., a .py file.
REPOSITORY_PATH = re.compile(r"\b(docs|benchmarks|tests|native|examples)/|\b[\w-]+\.(md|py|rs)\b|README|NAMES")
WIDTHS = (60, 80, 120)


def _commands(group: click.Group, path: tuple[str, ...] = ()):
    """(argv path, command) of ``group`` and of every command under it, depth first."""
    yield path, group
    context = click.Context(group)
    for name in group.list_commands(context):
        command = group.get_command(context, name)
        if isinstance(command, click.Group):
            yield from _commands(command, path + (name,))
        else:
            yield path + (name,), command


COMMANDS = list(_commands(main))
GROUPS = [(path, command) for path, command in COMMANDS if isinstance(command, click.Group)]


def _help(path: tuple[str, ...], width: int = 80) -> str:
    result = CliRunner().invoke(main, [*path, "--help"], terminal_width=width, prog_name="sparsescan")
    assert result.exit_code == 0, result.output
    return result.output


def _listing(text: str) -> dict[str, str]:
    """The Commands section of a group's help: command name -> its text, wrapped lines joined."""
    section = text.split("\nCommands:\n", 1)[1]
    rows: dict[str, str] = {}
    name = None
    for line in section.splitlines():
        if not line.strip():
            break
        match = re.match(r"^  (\S+)\s{2,}(.*)$", line)
        if match:
            name = match.group(1)
            rows[name] = match.group(2).strip()
        else:  # the wrapped rest of the previous command's text
            assert name is not None, line
            rows[name] += " " + line.strip()
    return rows


def _balanced(text: str) -> bool:
    depth = 0
    for char in text:
        depth += {"(": 1, ")": -1}.get(char, 0)
        if depth < 0:
            return False
    return depth == 0


def test_the_walk_finds_every_command():
    names = {" ".join(path) for path, _ in COMMANDS}
    assert {"sample", "budget", "run", "reconstruct", "pack", "unpack", "timing", "report", "reproduce",
            "experiment", "data", "data fetch", "data list"} <= names


@pytest.mark.parametrize("path", [path for path, _ in COMMANDS], ids=lambda path: " ".join(path) or "main")
def test_help_points_at_no_repository_file(path):
    text = _help(path)
    found = REPOSITORY_PATH.findall(text)
    assert not found, f"`sparsescan {' '.join(path)} --help` names a file the wheel does not carry: {found}"


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("path", [path for path, _ in GROUPS], ids=lambda path: " ".join(path) or "main")
def test_each_listed_command_reads_as_a_whole_sentence(path, width):
    group = main if not path else main.get_command(click.Context(main), path[0])
    context = click.Context(group)
    listed = _listing(_help(path, width))
    assert set(listed) == set(group.list_commands(context))
    for name, text in listed.items():
        assert text == whole_short_help(group.get_command(context, name)), (name, text)
        assert text.endswith(".") and not text.endswith("..."), (name, text)
        assert _balanced(text), (name, text)
        assert text[0].isupper(), (name, text)


def test_the_group_lists_a_help_click_would_cut_whole():
    """The rule itself: click's own default cuts this help at "(eq." and a long one with "..."."""

    @click.group(cls=CommandGroup)
    def toy():
        """A toy group."""

    @toy.command()
    def bounds():
        """Frame-time bounds (eq. 9-11) of each sampler on SCENE and whether they fit T = 1/fps (eq. 12).

        Second paragraph, not listed."""

    @toy.command(short_help="Declared short help.")
    def declared():
        """A long help that the declared short help replaces in the listing."""

    assert bounds.get_short_help_str(70) == "Frame-time bounds (eq."  # what click alone would show
    listed = _listing(CliRunner().invoke(toy, ["--help"], terminal_width=60).output)
    assert listed == {"bounds": "Frame-time bounds (eq. 9-11) of each sampler on SCENE and whether they "
                                "fit T = 1/fps (eq. 12).",
                      "declared": "Declared short help."}


def test_the_top_level_help_and_version_import_no_command(tmp_path):
    """`sparsescan --help` and `--version` list the commands from the table alone: no command
    module, registry or scipy is imported (issue 19: the light import)."""
    import subprocess
    import sys

    probe = ("import sys; from click.testing import CliRunner; from sparsescan.cli import main; "
             "r = CliRunner().invoke(main, [sys.argv[1]]); assert r.exit_code == 0, r.output; "
             "print(sorted(m for m in sys.modules if m.startswith(('scipy', 'sparsescan.commands.', "
             "'sparsescan.sampling', 'matplotlib', 'tqdm')) and m != 'sparsescan.commands.group'))")
    for flag in ("--help", "--version"):
        result = subprocess.run([sys.executable, "-c", probe, flag], capture_output=True, text=True, check=True)
        assert result.stdout.strip() == "[]", (flag, result.stdout)


def test_a_loaded_command_takes_its_short_help_from_the_table():
    from sparsescan.cli import COMMANDS

    context = click.Context(main)
    for name, entry in COMMANDS.items():
        assert main.get_command(context, name).short_help == entry.short_help


def test_the_experiment_example_in_the_help_is_a_valid_spec(tmp_path):
    """The TOML shown by `sparsescan experiment --help` (its unwrapped block) loads as a spec."""
    text = _help(("experiment",))
    block = text.split("A small SPEC_FILE:\n\n", 1)[1].split("\n\n", 1)[0]
    spec_file = tmp_path / "example.toml"
    spec_file.write_text("\n".join(line.strip() for line in block.splitlines()) + "\n", encoding="utf-8")
    spec = load_spec(spec_file)
    assert spec.name == "my-comparison" and spec.trials == 4
    assert [sampler.name for sampler in spec.samplers] == ["grid", "knn"]
    assert [budget.value for budget in spec.budgets] == [0.1, 0.2]
