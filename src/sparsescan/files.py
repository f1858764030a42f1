"""Files from outside: every path sparsescan reads or writes is checked for what it is before any work.

One rule each, used by every reader and writer (docs/limits.md, "Files"):

- **An output** is a new name, or an existing regular file, in a folder that exists: never a
  symbolic link (even one to a regular file), a device, a pipe, a socket or a folder. It is written
  to a fresh file beside it and moved onto its name when complete (:func:`written_output`), so a
  link or a special file put there meanwhile is replaced, never written through, and a failed
  write leaves nothing behind.
- **An input** is a regular file once links are followed (a link loop, a pipe, a device, a socket
  or a folder is refused) of at most the bytes its reader takes. :func:`open_input` opens it
  without blocking and checks the open descriptor again, so a pipe swapped in after the check
  cannot stall the reader.
- **A name** is at most :data:`MAX_PATH_CHARS` characters, each part at most
  :data:`MAX_NAME_BYTES` bytes (the POSIX ``PATH_MAX`` and ``NAME_MAX``); a longer one is a
  one-line refusal, never ``OSError: File name too long``.
- **A folder of inputs** (:func:`folder_entries`) gives the regular files it holds and, for each
  entry it skips, the reason.

Every refusal is a :class:`FileRefusedError` (a ``ValueError``) of one line.

This module is a leaf of the ground floor: it imports nothing from sparsescan.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

#: The longest path accepted, in characters (POSIX PATH_MAX).
MAX_PATH_CHARS = 4096
#: The longest part of a path (a file or folder name), in bytes once encoded (POSIX NAME_MAX).
MAX_NAME_BYTES = 255
#: How much of a path an error message shows; a longer one is cut in its middle.
MAX_SHOWN_PATH_CHARS = 120

PathLike = str | os.PathLike


class FileRefusedError(ValueError):
    """A path that is not what its reader or writer accepts. ``reason`` is one of "missing",
    "kind" (not a regular file), "link", "size", "name", "folder" (an output's folder)."""

    def __init__(self, message: str, *, reason: str):
        super().__init__(message)
        self.reason = reason


def shown(path: PathLike) -> str:
    """``path`` for a message: quoted, and cut in the middle past MAX_SHOWN_PATH_CHARS characters."""
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else repr(path)
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    if len(text) > MAX_SHOWN_PATH_CHARS:
        half = MAX_SHOWN_PATH_CHARS // 2 - 2
        text = f"{text[:half]}...{text[-half:]} ({len(text)} characters)"
    return repr(text)


def check_name(path: object, *, what: str) -> Path:
    """``path`` as a Path when it is a non-empty str or os.PathLike of a length the system takes.

    Parameters
    ----------
    path
        The name given.
    what
        What it names, for the message ("output", "samples file", ...).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    TypeError
        ``path`` is not a str or os.PathLike.
    FileRefusedError
        An empty name, a NUL character, a name over MAX_PATH_CHARS, or a part over MAX_NAME_BYTES.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{what} must be a path (str or os.PathLike); got {type(path).__name__}")
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if not text:
        raise FileRefusedError(f"{what}: the name is empty; give a file name", reason="name")
    if "\x00" in text:
        raise FileRefusedError(f"{what} {shown(text)}: a name cannot hold a NUL character", reason="name")
    if len(text) > MAX_PATH_CHARS:
        raise FileRefusedError(f"{what} {shown(text)} is longer than the {MAX_PATH_CHARS} characters a path "
                               "may have", reason="name")
    for part in Path(text).parts:
        if len(os.fsencode(part)) > MAX_NAME_BYTES:
            raise FileRefusedError(f"{what} {shown(text)} has a part of {len(os.fsencode(part))} bytes; a file "
                                   f"or folder name may have at most {MAX_NAME_BYTES}", reason="name")
    return Path(text)


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a link")):
        if test(mode):
            return name
    return "not a regular file"


def _stat(path: Path, *, what: str, follow: bool) -> os.stat_result | None:
    """os.stat (or lstat); None when nothing is there; one-line errors for loops and the rest."""
    try:
        return path.stat() if follow else path.lstat()
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise FileRefusedError(f"{what} {shown(path)} is a loop of symbolic links", reason="link") from None
        if exc.errno == errno.ENOTDIR:
            return None
        if exc.errno == errno.ENAMETOOLONG:
            raise FileRefusedError(f"{what} {shown(path)}: the name is too long for this system",
                                   reason="name") from None
        raise FileRefusedError(f"{what} {shown(path)}: cannot inspect it ({exc.strerror or exc})",
                               reason="kind") from None


# --- outputs -------------------------------------------------------------------------------------

def check_output(path: object, *, what: str = "output", suffixes: Sequence[str] | None = None) -> Path:
    """Refuse, before any work, an output that is not a new file or a regular file in a folder
    that exists.

    Parameters
    ----------
    path
        The file to write.
    what
        What it is, for the message ("-o/--output", "--store", ...).
    suffixes
        The extensions the writer takes (lower case, with the dot), or None for any.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    FileRefusedError
        An empty or overlong name, an extension not in ``suffixes``, a folder that does not exist,
        or a name that is a symbolic link, a folder, a pipe, a device or a socket.
    """
    target = check_name(path, what=what)
    if suffixes is not None and target.suffix.lower() not in suffixes:
        raise FileRefusedError(f"{what} must end in {' or '.join(suffixes)}; got {shown(target)}", reason="name")
    folder = target.parent
    folder_status = _stat(folder, what=f"{what}'s folder", follow=True)
    if folder_status is None or not stat.S_ISDIR(folder_status.st_mode):
        state = "does not exist" if folder_status is None else "is not a folder"
        raise FileRefusedError(f"{what}: the folder {shown(folder)} of {shown(target)} {state}; create it first",
                               reason="folder")
    found = _stat(target, what=what, follow=False)
    if found is not None and not stat.S_ISREG(found.st_mode):
        kind = _kind(found.st_mode)
        hint = "; give a file name" if kind == "a folder" else (
            "; sparsescan writes only regular files, never through a link" if kind == "a link" else
            "; sparsescan writes only regular files")
        raise FileRefusedError(f"{what} {shown(target)} is {kind}{hint}", reason="link" if kind == "a link" else "kind")
    return target


def check_output_folder(path: object, *, what: str = "output folder") -> Path:
    """An output folder: a new name (created by the writer) or an existing folder, never a link.

    Parameters
    ----------
    path
        The folder to write into.
    what
        What it is, for the message.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    FileRefusedError
        An empty or overlong name, a symbolic link, or an existing entry that is not a folder.
    """
    target = check_name(path, what=what)
    found = _stat(target, what=what, follow=False)
    if found is not None and not stat.S_ISDIR(found.st_mode):
        raise FileRefusedError(f"{what} {shown(target)} is {_kind(found.st_mode)}, not a folder", reason="kind")
    return target


@contextlib.contextmanager
def written_output(path: PathLike, *, what: str = "output") -> Iterator[Path]:
    """A fresh file beside ``path`` (same extension) to write; moved onto ``path`` when the block
    ends without an exception, removed otherwise.

    Parameters
    ----------
    path
        The output, checked by :func:`check_output` now and again before the move.
    what
        What it is, for the message.

    Yields
    ------
    Path
        The file to write (it exists, empty, created with the umask's permissions).

    Raises
    ------
    FileRefusedError
        ``path`` is refused by :func:`check_output`.
    """
    target = check_output(path, what=what)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(16):
        scratch = target.with_name(f".{target.stem[:64]}.{secrets.token_hex(6)}.part{target.suffix}")
        try:
            os.close(os.open(scratch, flags, 0o666))
            break
        except FileExistsError:
            continue
    else:  # pragma: no cover - 16 collisions of 48 random bits
        raise FileRefusedError(f"{what} {shown(target)}: cannot create a file beside it", reason="folder")
    try:
        yield scratch
        check_output(target, what=what)  # a link or special file put there meanwhile is refused
        os.replace(scratch, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(scratch)


def write_output_bytes(path: PathLike, data: bytes, *, what: str = "output") -> int:
    """Write ``data`` to ``path`` by :func:`written_output`; returns the bytes written."""
    with written_output(path, what=what) as scratch:
        scratch.write_bytes(data)
    return len(data)


def write_output_text(path: PathLike, text: str, *, what: str = "output") -> int:
    """Write ``text`` as UTF-8 to ``path`` by :func:`written_output`; returns the bytes written."""
    return write_output_bytes(path, text.encode("utf-8"), what=what)


# --- inputs --------------------------------------------------------------------------------------

def check_input(path: object, *, what: str, max_bytes: int | None = None) -> Path:
    """``path`` when it is a regular file (links followed) of at most ``max_bytes`` bytes.

    Parameters
    ----------
    path
        The file to read.
    what
        What it is, for the message ("samples file", "PFM file", ...).
    max_bytes
        The most bytes its reader takes, or None for no bound.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    FileRefusedError
        Missing ("missing"), a folder, pipe, device or socket ("kind"), a link loop ("link"),
        larger than ``max_bytes`` ("size"), or an overlong name ("name").
    """
    source = check_name(path, what=what)
    found = _stat(source, what=what, follow=True)
    if found is None:
        raise FileRefusedError(f"{what} {shown(source)} not found: it does not exist", reason="missing")
    _check_regular(found, source, what=what, max_bytes=max_bytes)
    return source


def _check_regular(found: os.stat_result, source: Path, *, what: str, max_bytes: int | None) -> None:
    if not stat.S_ISREG(found.st_mode):
        raise FileRefusedError(f"{what} {shown(source)} is {_kind(found.st_mode)}; sparsescan reads only "
                               "regular files", reason="kind")
    if max_bytes is not None and found.st_size > max_bytes:
        raise FileRefusedError(f"{what} {shown(source)} is {found.st_size} bytes, more than the {max_bytes} bytes "
                               "sparsescan reads for it (docs/limits.md)", reason="size")


def open_input(path: object, *, what: str, max_bytes: int | None = None) -> BinaryIO:
    """``path`` opened for reading in binary, once :func:`check_input` accepts it; the open file is
    checked again (a pipe or device swapped in after the check is refused, never read).

    Parameters
    ----------
    path
        The file to read.
    what
        What it is, for the message.
    max_bytes
        The most bytes its reader takes, or None for no bound.

    Returns
    -------
    BinaryIO
        The open file; the caller closes it.

    Raises
    ------
    FileRefusedError
        As :func:`check_input`.
    """
    source = check_input(path, what=what, max_bytes=max_bytes)
    try:
        descriptor = os.open(source, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise FileRefusedError(f"{what} {shown(source)}: cannot open it ({exc.strerror or exc})",
                               reason="kind") from None
    try:
        _check_regular(os.fstat(descriptor), source, what=what, max_bytes=max_bytes)
        if hasattr(os, "set_blocking"):
            os.set_blocking(descriptor, True)
        return os.fdopen(descriptor, "rb")
    except BaseException:
        os.close(descriptor)
        raise


def read_input(path: object, *, what: str, max_bytes: int) -> bytes:
    """The bytes of ``path`` (see :func:`open_input`), never more than ``max_bytes``.

    Parameters
    ----------
    path
        The file to read.
    what
        What it is, for the message.
    max_bytes
        The most bytes its reader takes.

    Returns
    -------
    bytes
        Its content.

    Raises
    ------
    FileRefusedError
        As :func:`check_input`, or a file that grew past ``max_bytes`` while it was read.
    """
    source = check_name(path, what=what)
    with open_input(source, what=what, max_bytes=max_bytes) as handle:
        data = handle.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise FileRefusedError(f"{what} {shown(source)} grew past {max_bytes} bytes while it was read", reason="size")
    return data


# --- folders of inputs -----------------------------------------------------------------------------

@dataclass(frozen=True)
class FolderEntries:
    """What :func:`folder_entries` found: the files to read, in name order; each entry skipped as
    no regular file, with the reason; and the regular files of another extension."""

    files: tuple[Path, ...]
    skipped: tuple[tuple[Path, str], ...]
    others: tuple[Path, ...] = ()


def folder_entries(folder: PathLike, *, suffixes: Sequence[str], what: str = "folder",
                   max_entries: int = 1 << 20) -> FolderEntries:
    """The regular files of ``folder`` whose extension is one of ``suffixes``, and the skipped rest.

    Parameters
    ----------
    folder
        The folder to list.
    suffixes
        The extensions read (lower case, with the dot).
    what
        What it is, for the message.
    max_entries
        The most entries listed; a folder with more is refused.

    Returns
    -------
    FolderEntries
        The files in name order, each skipped entry with why (a folder, a pipe, a device, a
        socket, a dangling link or a loop of links), and the files of another extension.

    Raises
    ------
    FileRefusedError
        ``folder`` is not a folder, cannot be listed, or holds more than ``max_entries`` entries.
    """
    root = check_name(folder, what=what)
    found = _stat(root, what=what, follow=True)
    if found is None or not stat.S_ISDIR(found.st_mode):
        raise FileRefusedError(f"{what} {shown(root)} is not a folder", reason="kind")
    files, skipped, others = [], [], []
    try:
        with os.scandir(root) as listing:
            for count, entry in enumerate(listing):
                if count >= max_entries:
                    raise FileRefusedError(f"{what} {shown(root)} holds more than {max_entries} entries",
                                           reason="size")
                path = Path(entry.path)
                try:
                    status = path.stat()
                except OSError as exc:
                    reason = ("a loop of symbolic links" if exc.errno == errno.ELOOP else
                              "a link to nothing" if exc.errno == errno.ENOENT else f"unreadable ({exc.strerror})")
                    skipped.append((path, reason))
                    continue
                if not stat.S_ISREG(status.st_mode):
                    skipped.append((path, _kind(status.st_mode) if not entry.is_symlink()
                                    else f"a link to {_kind(status.st_mode)}"))
                elif path.suffix.lower() not in suffixes:
                    others.append(path)
                else:
                    files.append(path)
    except OSError as exc:
        raise FileRefusedError(f"{what} {shown(root)}: cannot list it ({exc.strerror or exc})", reason="kind") from None
    return FolderEntries(tuple(sorted(files)), tuple(sorted(skipped)), tuple(sorted(others)))


__all__ = ["MAX_NAME_BYTES", "MAX_PATH_CHARS", "FileRefusedError", "FolderEntries", "check_input", "check_name",
           "check_output", "check_output_folder", "folder_entries", "open_input", "read_input", "shown",
           "write_output_bytes", "write_output_text", "written_output"]
