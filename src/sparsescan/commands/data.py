"""`sparsescan data fetch` and `sparsescan data list`."""

from __future__ import annotations

import json

import click

from .group import CommandGroup

_DATA_DIR_HELP = "Data directory (default: $SPARSESCAN_DATA, then ~/.local/share/sparsescan)."


def data_folder_or_fail(data_dir: str | None):
    """The data directory (:func:`sparsescan.data.registry.resolve_data_dir`): a folder or a name
    not yet taken; anything else (a file, /dev/null, a link loop) is one error line."""
    from ..data.registry import resolve_data_dir
    from ..files import FileRefusedError, check_output_folder

    root = resolve_data_dir(data_dir)
    try:
        check_output_folder(root if not root.is_symlink() else root.resolve(), what="data directory")
    except (FileRefusedError, OSError, RuntimeError) as exc:
        raise click.BadParameter(str(exc), param_hint="--data-dir") from None
    return root


@click.group(cls=CommandGroup)
def data() -> None:
    """Fetch the registered scenes (the Middlebury 2005/2006 ThirdSize ones; the KITTI frame is
    placed by hand) and list what the data directory holds."""


@data.command(short_help="Download scenes into the data directory, checking each sha256.")
@click.argument("scenes", nargs=-1)
@click.option("--data-dir", type=click.Path(file_okay=False), default=None, help=_DATA_DIR_HELP)
@click.option("--paper", is_flag=True, help="Fetch the paper's six testbeds (Aloe Art Baby2 Dolls Moebius Rocks1).")
@click.option("--mirror", default=None, help="Base URL of a copy laid out like vision.middlebury.edu/stereo/data/.")
@click.option("--timeout", type=float, default=60.0, show_default=True,
              help="Seconds to wait for each read from the server (at most 3600).")
@click.option("--deadline", type=float, default=1800.0, show_default=True,
              help="Seconds one archive may take to arrive in all (at most 86400).")
@click.option("--force", is_flag=True, help="Download again even when the files are present and intact.")
def fetch(scenes: tuple[str, ...], data_dir: str | None, paper: bool, mirror: str | None, timeout: float,
          deadline: float, force: bool) -> None:
    """Download and unpack SCENES (names such as Aloe or middlebury/2005/Art; every downloadable
    scene -- the 27 Middlebury ones -- when none are given) into the data directory, checking every
    file's sha256. The KITTI frame cannot be downloaded (its terms ask each user to register):
    naming it says where its files go."""
    from ..data import PAPER_TESTBEDS, DataError, OfflineError, fetch_scene, lookup_scene, registry_names
    from ..data.fetch import MAX_DEADLINE_S, MAX_TIMEOUT_S, check_seconds, check_mirror

    if scenes and paper:
        raise click.UsageError("give scene names or --paper, not both")
    for option, check in (("--timeout", lambda: check_seconds(timeout, name="timeout", maximum=MAX_TIMEOUT_S)),
                          ("--deadline", lambda: check_seconds(deadline, name="deadline", maximum=MAX_DEADLINE_S)),
                          ("--mirror", lambda: mirror is None or check_mirror(mirror))):
        try:
            check()
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint=option) from None
    names = PAPER_TESTBEDS if paper else (scenes or registry_names())
    try:
        entries = [lookup_scene(name) for name in names]
    except KeyError as exc:
        raise click.BadParameter(exc.args[0], param_hint="SCENES") from None
    skipped = []
    if not scenes and not paper:  # "everything" means everything that can be downloaded
        skipped = [entry for entry in entries if not entry.downloadable]
        entries = [entry for entry in entries if entry.downloadable]
    root = data_folder_or_fail(data_dir)
    click.echo(f"data directory: {root}")
    for folder in sorted({entry.relative_dir.as_posix() for entry in skipped}):
        names_there = ", ".join(entry.name for entry in skipped if entry.relative_dir.as_posix() == folder)
        click.echo(f"  skipped {names_there}: not downloadable (its terms ask each user to register); "
                   f"put its files under {root / folder}/")
    failures = 0
    for entry in entries:
        try:
            result = fetch_scene(entry.name, data_dir=root, mirror=mirror, timeout=timeout, deadline=deadline,
                                 force=force)
        except OfflineError as exc:
            # Every later scene would fail the same way: stop with the one clear message.
            raise click.ClickException(str(exc)) from None
        except (DataError, OSError) as exc:
            failures += 1
            click.echo(f"  {entry.name}: FAILED: {exc}", err=True)
            continue
        verb = "already present" if result.status == "present" else f"fetched from {result.url}"
        click.echo(f"  {entry.name}: {verb}")
    if failures:
        raise click.ClickException(f"{failures} of {len(entries)} scenes could not be fetched")


@data.command(name="list", short_help="Show the registered scenes and which are present.")
@click.option("--data-dir", type=click.Path(file_okay=False), default=None, help=_DATA_DIR_HELP)
@click.option("--verify", is_flag=True, help="Check every present file against its sha256.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object per scene.")
def list_scenes(data_dir: str | None, verify: bool, as_json: bool) -> None:
    """Show the registered scenes and which are present in the data directory."""
    from ..data import registry_names, scene_status, synthetic_names

    root = data_folder_or_fail(data_dir)
    statuses = [scene_status(name, data_dir=root, verify=verify) for name in registry_names()]
    if as_json:
        for status in statuses:
            click.echo(json.dumps({
                "name": status.entry.name, "state": status.state, "directory": str(status.directory),
                "width": status.entry.shape[1], "height": status.entry.shape[0], "url": status.entry.url,
                "missing": list(status.missing), "mismatched": list(status.mismatched),
            }, sort_keys=True))
        return
    present = sum(status.present for status in statuses)
    click.echo(f"data directory: {root} ({present} of {len(statuses)} scenes present)")
    for status in statuses:
        height, width = status.entry.shape
        detail = ""
        if status.missing and status.state == "incomplete":
            detail = f"  missing {', '.join(status.missing)}"
        elif status.mismatched:
            detail = f"  sha256 mismatch: {', '.join(status.mismatched)}"
        click.echo(f"  {status.entry.name:<24} {height}x{width}  {status.state}{detail}")  # HxW, as everywhere
    click.echo(f"built in (no download): {', '.join(synthetic_names())}")
    if present < len(statuses):
        click.echo("fetch the missing ones with `sparsescan data fetch [SCENES]`")
