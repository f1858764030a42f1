"""Download registered scenes into the data directory.

Each archive is downloaded (urllib, with a timeout on each read and a deadline on the whole
download, and never more bytes than :func:`archive_byte_bound` allows) to a temporary file inside
the data directory,
the files the registry lists are extracted to a temporary folder and checked against their sha256,
and only then moved into place; a failure at any step leaves the data directory as it was. A scene
whose files are already present with the right checksums is skipped.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import socket
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
import zipfile
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable, Iterable
from contextlib import AbstractContextManager
from typing import IO, Any

from .._validate import check_positive_real, short_repr
from .errors import ChecksumError, CorruptFileError, DataError, OfflineError
from .registry import RegistryScene, lookup_scene, registry_names, resolve_data_dir, scene_status, sha256_file

logger = logging.getLogger(__name__)

#: The longest wait for one read from the server, in seconds (``timeout`` must lie in (0, this]).
MAX_TIMEOUT_S = 3600.0
#: The longest a whole archive may take to arrive, in seconds (``deadline`` must lie in (0, this]).
MAX_DEADLINE_S = 24 * 3600.0
#: A 2-view archive holds the two disparity maps and the two views of which the registry lists
#: one each (disp1.png, view1.png), plus small text files: it is bounded by this many times the
#: listed files' bytes (when the registry knows no archive size) plus 1 MiB of zip overhead.
ARCHIVE_BOUND_FACTOR = 4
#: ``opener(url, timeout=seconds)`` returns a readable binary file object (urllib's ``urlopen``).
Opener = Callable[..., AbstractContextManager[IO[bytes]]]


@dataclass(frozen=True)
class FetchResult:
    name: str
    directory: Path
    status: str  # "present" (already there, checksums match) or "fetched"
    url: str | None = None


def fetch_scene(name: str, *, data_dir: str | os.PathLike[str] | None = None, mirror: str | None = None,
                timeout: float = 60.0, deadline: float = 1800.0, force: bool = False,
                opener: Opener | None = None) -> FetchResult:
    """Download and unpack one registered scene; skip it when it is already present and intact.

    Parameters
    ----------
    name:
        A registry name (``"middlebury/2006/Aloe"``, ``"Aloe"``, ...).
    data_dir:
        Target data directory (default: ``$SPARSESCAN_DATA``, then the per-user default).
    mirror:
        A base URL to use instead of ``https://vision.middlebury.edu/stereo/data/`` (a mirror, or a
        ``file://`` folder laid out like the official site).
    timeout:
        Seconds to wait for each read from the server before giving up, in (0, MAX_TIMEOUT_S].
    deadline:
        Seconds the whole archive may take to arrive (a server that trickles is stopped), in
        (0, MAX_DEADLINE_S].
    force:
        Download again even when the files are present and intact.
    opener:
        Replaces ``urllib.request.urlopen`` (tests, proxies).
    """
    entry = lookup_scene(name)
    timeout = check_seconds(timeout, name="timeout", maximum=MAX_TIMEOUT_S)
    deadline = check_seconds(deadline, name="deadline", maximum=MAX_DEADLINE_S)
    if mirror is not None:
        check_mirror(mirror)
    if not entry.downloadable:
        if scene_status(entry.name, data_dir=data_dir, verify=True).state == "ok":
            return FetchResult(name=entry.name, directory=entry.local_dir(data_dir), status="present")
        entry.archive_url()  # raises the error that says where the files go
    url = entry.archive_url(mirror=mirror)
    if not isinstance(force, bool):
        raise TypeError(f"force must be a bool; got {force!r}")
    root = resolve_data_dir(data_dir)
    target = entry.local_dir(root)
    status = scene_status(entry.name, data_dir=root, verify=True)
    if status.state == "ok" and not force:
        logger.debug("%s: already present and intact in %s", entry.name, target)
        return FetchResult(name=entry.name, directory=target, status="present")
    logger.info("%s: downloading %s", entry.name, url)
    created = not root.exists()
    root.mkdir(parents=True, exist_ok=True)
    try:
        with tempfile.TemporaryDirectory(prefix=".sparsescan-fetch-", dir=root) as scratch:
            archive = Path(scratch, "archive.zip")
            _download(url, archive, timeout=timeout, deadline=deadline, max_bytes=archive_byte_bound(entry),
                      opener=opener or urllib.request.urlopen)
            if entry.archive_sha256 is not None and sha256_file(archive) != entry.archive_sha256:
                raise ChecksumError(f"archive {url} has sha256 {sha256_file(archive)}; "
                                    f"expected {entry.archive_sha256}")
            extracted = Path(scratch, "extracted")
            _extract_verified(archive, entry, extracted, url=url)
            target.mkdir(parents=True, exist_ok=True)
            for file in entry.files:
                os.replace(extracted / file.name, target / file.name)  # same file system: atomic
    except BaseException:
        if created:  # a failed first fetch leaves no empty data directory behind
            with contextlib.suppress(OSError):
                root.rmdir()
        raise
    logger.info("%s: %d files checked (sha256) and in place in %s", entry.name, len(entry.files), target)
    return FetchResult(name=entry.name, directory=target, status="fetched", url=url)


def fetch_scenes(names: Iterable[str] | None = None, **options: Any) -> list[FetchResult]:
    """:func:`fetch_scene` for each name (every downloadable registered scene when ``names`` is None)."""
    if names is None:
        names = tuple(name for name in registry_names() if lookup_scene(name).downloadable)
    names = tuple(names)
    return [fetch_scene(name, **options) for name in names]


def check_mirror(mirror: object) -> str:
    """A mirror's base URL: a non-empty http, https or file URL that urllib can parse.

    Parameters
    ----------
    mirror
        The base URL given.

    Returns
    -------
    str
        ``mirror``.

    Raises
    ------
    ValueError
        Anything else (an empty string, another scheme, a malformed address such as ``http://[::1``).
    """
    if not isinstance(mirror, str) or not mirror.strip():
        raise ValueError(f"mirror must be a non-empty base URL string or None; got {short_repr(mirror)}")
    try:
        parts = urllib.parse.urlsplit(mirror)
        parts.port  # noqa: B018 -- parsing the port is what refuses "http://host:99999"
    except ValueError as exc:
        raise ValueError(f"mirror {short_repr(mirror, limit=200)} is not a valid URL ({exc})") from None
    if parts.scheme not in ("http", "https", "file") or (parts.scheme != "file" and not parts.netloc):
        raise ValueError(f"mirror must be an http://, https:// or file:// base URL; "
                         f"got {short_repr(mirror, limit=200)}")
    return mirror


def archive_byte_bound(entry: RegistryScene) -> int:
    """The most bytes a download of ``entry``'s archive may bring: its registered size when the
    registry knows it, else ARCHIVE_BOUND_FACTOR times the registered files' bytes plus 1 MiB.

    Parameters
    ----------
    entry
        A downloadable registry scene.

    Returns
    -------
    int
        The bound, in bytes.
    """
    if entry.archive_size_bytes is not None:
        return int(entry.archive_size_bytes)
    return ARCHIVE_BOUND_FACTOR * sum(file.size_bytes for file in entry.files) + (1 << 20)


def check_seconds(value: object, *, name: str, maximum: float) -> float:
    seconds = check_positive_real(value, name=name)
    if seconds > maximum:
        raise ValueError(f"{name} must be at most {maximum:g} seconds; got {short_repr(value)}")
    return seconds


def _download(url: str, destination: Path, *, timeout: float, deadline: float, max_bytes: int,
              opener: Opener) -> None:
    """Copy ``url`` into ``destination``: at most ``max_bytes`` bytes, within ``deadline`` seconds
    overall (each read waits at most ``timeout``)."""
    host = urllib.parse.urlsplit(url).netloc or url
    stop_at = time.monotonic() + deadline
    try:
        with opener(url, timeout=timeout) as response, open(destination, "wb") as out:
            announced = getattr(response, "headers", None)
            length = announced.get("Content-Length") if announced is not None else None
            if length is not None and length.strip().isdigit() and int(length) > max_bytes:
                raise DataError(f"cannot download {url}: the server announces {int(length)} bytes, more than the "
                                f"{max_bytes} bytes its archive can hold; refusing it")
            read = getattr(response, "read1", response.read)  # read1: what one recv brings, never a trickle's sum
            received = 0
            while True:
                chunk = read(1 << 16)
                if not chunk:
                    break
                received += len(chunk)
                if received > max_bytes:
                    raise DataError(f"cannot download {url}: the server sent more than {max_bytes} bytes, more than "
                                    "its archive can hold; stopped and removed it")
                out.write(chunk)
                if time.monotonic() > stop_at:
                    raise DataError(f"cannot download {url}: it took longer than the deadline of {deadline:g} s "
                                    f"({received} bytes arrived); try again, pass --deadline, or use --mirror")
    except urllib.error.HTTPError as exc:  # the server answered: not an offline problem
        raise DataError(f"cannot download {url}: HTTP {exc.code} {exc.reason}") from exc
    except (urllib.error.URLError, socket.timeout, TimeoutError, ConnectionError) as exc:
        reason = getattr(exc, "reason", exc)
        raise OfflineError(
            f"offline or cannot reach {host} ({reason}) while downloading {url}; check the network, "
            f"or pass --mirror with a reachable copy of the archives"
        ) from exc


def _extract_verified(archive: Path, entry: RegistryScene, extracted: Path, *, url: str) -> None:
    """Extract the registry's files from the archive (wherever the archive keeps them) and check them."""
    try:
        with zipfile.ZipFile(archive) as zipped:
            members = {}
            for info in zipped.infolist():
                base = info.filename.rstrip("/").rsplit("/", 1)[-1]
                parents = info.filename.split("/")[:-1]
                # The 2-view archive holds <Scene>/disp1.png; prefer that over any other folder.
                if not info.is_dir() and (base not in members or parents[-1:] == [entry.scene]):
                    members[base] = info
            extracted.mkdir(parents=True)
            for file in entry.files:
                if file.name not in members:
                    raise CorruptFileError(f"archive {url} does not contain {file.name} for {entry.name}")
                if members[file.name].file_size != file.size_bytes:
                    # Checked before extracting, so a wrong (or enormous) member is never written out.
                    raise ChecksumError(
                        f"{file.name} in {url} is {members[file.name].file_size} bytes; the registry expects "
                        f"{file.size_bytes} for {entry.name}; refusing to install it"
                    )
                # Write by our own name, never the member's path: no path traversal from the archive.
                with zipped.open(members[file.name]) as source, open(extracted / file.name, "wb") as out:
                    shutil.copyfileobj(source, out)
    except zipfile.BadZipFile as exc:
        raise CorruptFileError(f"archive {url} is not a valid zip file ({exc})") from exc
    for file in entry.files:
        digest = sha256_file(extracted / file.name)
        if digest != file.sha256:
            raise ChecksumError(
                f"{file.name} from {url} has sha256 {digest}; the registry expects {file.sha256} "
                f"for {entry.name}; refusing to install it"
            )
