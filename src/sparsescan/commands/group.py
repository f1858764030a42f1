"""The command line's groups: each command listed with its whole one-line description, and the
top-level group that imports a command only when it is run or its help is asked for.

This module imports click and nothing of the library, so that ``sparsescan --help`` and
``sparsescan --version`` load neither the registries nor scipy.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import click


@dataclass(frozen=True)
class LazyCommand:
    """Where a top-level command lives (``module``, ``attribute``) and its line in the listing: the
    one place its short help is written (the group sets it on the command when it is loaded)."""

    module: str
    attribute: str
    short_help: str


def whole_short_help(command: click.Command) -> str:
    """The one-line description of ``command`` in its group's listing, never cut.

    Its ``short_help`` when it declares one, else the first paragraph of its help, whole. (Click
    itself cuts the help at the first word that ends in a period -- "Frame-time bounds (eq." -- or
    at the terminal's width with "...".)

    Parameters
    ----------
    command
        A command or group of the command line.

    Returns
    -------
    str
        The description on one line (whitespace runs collapsed); empty when it has no help.
    """
    if command.short_help:
        text = command.short_help
    else:
        paragraphs = inspect.cleandoc(command.help or "").split("\n\n")
        # "\b" alone on a line is click's mark for "do not rewrap the next paragraph".
        text = next((p for p in paragraphs if p.strip() not in ("", "\b")), "")
    return " ".join(text.split())


class CommandGroup(click.Group):
    """A group whose listing of commands shows each one's :func:`whole_short_help`, wrapped to the
    terminal's width instead of cut."""

    def listing(self, ctx: click.Context) -> list[tuple[str, str]]:
        """(name, one-line description) of each command the group lists."""
        rows = []
        for name in self.list_commands(ctx):
            command = self.get_command(ctx, name)
            if command is not None and not command.hidden:
                rows.append((name, whole_short_help(command)))
        return rows

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = self.listing(ctx)
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


class LazyCommandGroup(CommandGroup):
    """A :class:`CommandGroup` whose commands are imported on first use from ``commands_table``
    (name -> :class:`LazyCommand`)."""

    def __init__(self, *args: Any, commands_table: Mapping[str, LazyCommand], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.commands_table = dict(commands_table)

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*self.commands_table, *self.commands})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.commands and cmd_name in self.commands_table:
            entry = self.commands_table[cmd_name]
            command = getattr(importlib.import_module(entry.module), entry.attribute)
            if not isinstance(command, click.Command):
                raise TypeError(f"{entry.module}.{entry.attribute} is no click command")
            command.short_help = entry.short_help
            self.add_command(command, cmd_name)
        return self.commands.get(cmd_name)

    def listing(self, ctx: click.Context) -> list[tuple[str, str]]:
        # A table command's line is its table entry, so that listing imports no command; a loaded
        # one carries the same text (get_command sets it).
        return [(name, self.commands_table[name].short_help if name in self.commands_table
                 else whole_short_help(self.commands[name]))
                for name in self.list_commands(ctx)
                if name in self.commands_table or not self.commands[name].hidden]


__all__ = ["CommandGroup", "LazyCommand", "LazyCommandGroup", "whole_short_help"]
