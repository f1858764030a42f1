"""The `sparsescan` command line: a thin layer over the Python API.

The library logs through :mod:`logging` (one logger per module, under ``sparsescan``) and prints
nothing; the command line shows those records on stderr: warnings by default, ``-v`` adds what
the library reports as it works (``INFO``), ``-vv`` the details (``DEBUG``), ``-q`` leaves errors
only. Python warnings the library raises (``RuntimeWarning``, ``DeprecationWarning``, ...) are
shown the same way, as one ``WARNING:`` line without the source line warnings would print.
Records go out through ``tqdm.write``, so a progress bar on stderr is redrawn below them instead
of being broken.
"""

from __future__ import annotations

import logging
import sys
import warnings
from collections.abc import Callable

import click

from ._version import __version__
from .commands.common import CommandGroup
from .commands.data import data
from .commands.experiments import experiment, report, reproduce
from .commands.run import reconstruct_command, run
from .commands.sampling import budget, sample
from .commands.stream import stream
from .commands.system import pack, timing, unpack
from .sampling.engine import native_available

LIBRARY_LOGGER = "sparsescan"
#: The longest error message the command line prints; a longer one (a value repeated whole, a
#: path of thousands of characters) is cut in its middle.
MAX_ERROR_CHARS = 600


class RootGroup(CommandGroup):
    """The ``sparsescan`` group: every error line it lets out is at most MAX_ERROR_CHARS long."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except click.ClickException as exc:
            exc.message = bounded_message(exc.message)
            raise


def bounded_message(message: str) -> str:
    """``message`` on one line of at most MAX_ERROR_CHARS characters, cut in its middle."""
    message = " ".join(str(message).split())
    if len(message) <= MAX_ERROR_CHARS:
        return message
    half = MAX_ERROR_CHARS // 2 - 20
    return f"{message[:half]} [... {len(message) - 2 * half} characters cut ...] {message[-half:]}"


class ProgressSafeHandler(logging.Handler):
    """Writes each record on a line of its own on (the current) stderr, through ``tqdm.write``
    so that a progress bar drawn there is kept intact."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:  # noqa: BLE001 -- logging's contract: a failing handler reports, never raises
            self.handleError(record)


def log_level(verbose: int, quiet: int) -> int:
    """The level -v/-q ask for: WARNING by default, INFO (-v), DEBUG (-vv), ERROR (-q)."""
    if verbose and quiet:
        raise click.UsageError("give -v/--verbose or -q/--quiet, not both")
    if quiet:
        return logging.ERROR
    return {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)


def configure_logging(level: int) -> Callable[[], None]:
    """Show the library's records at ``level`` and above on stderr; returns an undo function
    (the command line runs in-process under tests and notebooks: it leaves logging as it was)."""
    logger = logging.getLogger(LIBRARY_LOGGER)
    handler = ProgressSafeHandler(level)
    detail = "%(levelname)s %(name)s: %(message)s" if level <= logging.DEBUG else "%(levelname)s: %(message)s"
    handler.setFormatter(logging.Formatter(detail))
    previous = logger.level
    logger.addHandler(handler)
    logger.setLevel(level)
    shown = warnings.showwarning

    def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
        # The user of a command wants the warning, not the library's source line it came from.
        logger.warning("%s", message)

    warnings.showwarning = show_warning

    def undo() -> None:
        logger.removeHandler(handler)
        logger.setLevel(previous)
        warnings.showwarning = shown

    return undo


@click.group(cls=RootGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="sparsescan", message="%(prog)s, version %(version)s" + (
    "" if native_available() else " (native kernel not built: numpy engine)"))
@click.option("-v", "--verbose", count=True, help="Also show what the library reports as it works; -vv: details.")
@click.option("-q", "--quiet", count=True, help="Show errors only (no warnings).")
@click.pass_context
def main(context: click.Context, verbose: int, quiet: int) -> None:
    """Adaptive depth acquisition for scanning LiDAR: sample, budget, reconstruct, reproduce."""
    context.call_on_close(configure_logging(log_level(verbose, quiet)))


for command in (sample, budget, run, reconstruct_command, pack, unpack, timing, stream, data, reproduce, report,
                experiment):
    main.add_command(command)
