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

try:
    import click
except ImportError:  # the library was installed without its command line
    raise SystemExit("sparsescan's command line needs the 'cli' extra: pip install 'sparsescan[cli]'") from None

from ._version import __version__
from .commands.group import LazyCommand, LazyCommandGroup

LIBRARY_LOGGER = "sparsescan"
#: The longest error message the command line prints; a longer one (a value repeated whole, a
#: path of thousands of characters) is cut in its middle.
MAX_ERROR_CHARS = 600


class RootGroup(LazyCommandGroup):
    """The ``sparsescan`` group: every error line it lets out is at most MAX_ERROR_CHARS long."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except click.ClickException as exc:
            # click types ``message`` as final; the one line it prints is what is bounded here
            setattr(exc, "message", bounded_message(exc.message))  # noqa: B010
            raise


def bounded_message(message: str) -> str:
    """``message`` on one line of at most MAX_ERROR_CHARS characters, cut in its middle."""
    message = " ".join(str(message).split())
    if len(message) <= MAX_ERROR_CHARS:
        return message
    half = MAX_ERROR_CHARS // 2 - 20
    return f"{message[:half]} [... {len(message) - 2 * half} characters cut ...] {message[-half:]}"


#: Every top-level command: where it lives and its line in `sparsescan --help` (its one short help).
COMMANDS = {
    "sample": LazyCommand("sparsescan.commands.sampling", "sample", "Sample SCENE and report the acquisition."),
    "budget": LazyCommand("sparsescan.commands.sampling", "budget", "The largest xi each sampler affords at each chi (Table IV)."),
    "run": LazyCommand("sparsescan.commands.run", "run", "Sample SCENE, reconstruct it and score it against the truth."),
    "reconstruct": LazyCommand("sparsescan.commands.run", "reconstruct_command", "Reconstruct dense depth from a samples file (.npz)."),
    "complete": LazyCommand("sparsescan.commands.complete", "complete", "Complete a KITTI sparse depth PNG (and score it on a ground-truth PNG)."),
    "pack": LazyCommand("sparsescan.commands.system", "pack", "Sample SCENE and write the frame to an .ssf file."),
    "unpack": LazyCommand("sparsescan.commands.system", "unpack", "Decode and check an .ssf frame; optionally save its samples."),
    "timing": LazyCommand("sparsescan.commands.system", "timing", "Frame-time bounds of each sampler and whether they fit 1/fps."),
    "stream": LazyCommand("sparsescan.commands.stream", "stream", "Run a sequence frame by frame: sample, pack, unpack, reconstruct, score."),
    "data": LazyCommand("sparsescan.commands.data", "data", "Fetch scenes; list what the data directory holds."),
    "reproduce": LazyCommand("sparsescan.commands.experiments", "reproduce", "Reproduce a table or figure of the paper."),
    "report": LazyCommand("sparsescan.commands.experiments", "report", "Write the tables, figures and index.html of a results store."),
    "experiment": LazyCommand("sparsescan.commands.experiments", "experiment", "Run the experiment a TOML file declares, into a results store."),
}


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


def _version_message() -> str:
    try:  # sparsescan.engine loads the compiled kernel and refuses a stale build
        from .engine import native_available, native_kernel
    except ImportError as exc:
        raise SystemExit(f"Error: {exc}") from None
    if not native_available():
        return "%(prog)s, version %(version)s (native kernel not built: numpy engine)"
    # Which variant the refinement runs (native/python/src/isa.rs): what a timing depends on.
    return f"%(prog)s, version %(version)s (native kernel, {native_kernel().instruction_set()} refinement)"


# The commands are imported when one is run (or its --help asked for), not for `sparsescan --help`
# or `--version`: each pulls in the registries, and so scipy (commands.COMMANDS).
@click.group(cls=RootGroup, commands_table=COMMANDS, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="sparsescan", message=_version_message())
@click.option("-v", "--verbose", count=True, help="Also show what the library reports as it works; -vv: details.")
@click.option("-q", "--quiet", count=True, help="Show errors only (no warnings).")
@click.pass_context
def main(context: click.Context, verbose: int, quiet: int) -> None:
    """Adaptive depth acquisition for scanning LiDAR: sample, budget, reconstruct, reproduce."""
    context.call_on_close(configure_logging(log_level(verbose, quiet)))

