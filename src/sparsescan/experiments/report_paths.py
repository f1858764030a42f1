"""Names in a report: a unique readable label for every scene of a spec, and file names built
from store content (a spec's name) that cannot leave the output folder.

A store is something people hand each other, so nothing read from it reaches a path unchecked:
:func:`file_stems` keeps a spec name's safe characters (and marks any change with a hash), and
:func:`output_file` refuses a path that does not resolve to a file directly inside the folder.
"""

from __future__ import annotations

import hashlib
import re
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path


def _registry_name(source: str) -> str | None:
    """The registry name of a source that is one ("2006/aloe" -> "middlebury/2006/Aloe") or a path
    to a registered scene's disparity file (".../middlebury/2005/Art/disp1.png"); else None."""
    from ..data.registry import REGISTRY, lookup_scene
    from ..data.source import split_name

    if split_name(source)[1]:
        return None
    try:
        return lookup_scene(source).name
    except (KeyError, TypeError):
        pass
    parts = [p for p in source.replace("\\", "/").split("/") if p]
    for name, entry in REGISTRY.items():
        if entry.year is None:
            continue
        folder = entry.relative_dir.parts
        if len(parts) > len(folder) and parts[-1] == entry.disparity_file and tuple(parts[-1 - len(folder):-1]) == folder:
            return name
    return None


def paper_image(source: str) -> str | None:
    """The image name the paper's tables use for a scene source ("Aloe").

    Parameters
    ----------
    source
        A scene source of a spec (a registry name, or a path to a registered scene's file).

    Returns
    -------
    str or None
        The image's name; None for a scene that is not one of the registered Middlebury images
        (no published value can belong to it).
    """
    from ..data.registry import REGISTRY

    name = _registry_name(source)
    return REGISTRY[name].scene if name is not None and REGISTRY[name].year is not None else None


def image_labels(scenes: Iterable[str]) -> dict[str, str]:
    """A unique, readable label for every scene source of a spec.

    A source that names a registered scene (or is a path to one's disparity file) is read as its
    registry name; each label is then the shortest trailing run of path components that no other
    scene shares ("Aloe"; "Art/disp1.png" beside "Wood2/disp1.png"; a file name keeps its folder).
    A query (``synthetic/planes?seed=2``) stays on the last component.
    Sources that are the same scene written twice keep their own text. Never two equal labels,
    so no result is merged into another one's row.

    Parameters
    ----------
    scenes
        The spec's scene sources.

    Returns
    -------
    dict
        Source -> label.
    """
    from ..data.source import split_name

    sources = list(dict.fromkeys(scenes))

    def components(source):
        base, query = split_name(source)
        readable = _registry_name(source) or base
        parts = [p for p in readable.replace("\\", "/").split("/") if p] or [base or source]
        parts[-1] += f"?{query}" if query else ""
        return parts

    parts = {s: components(s) for s in sources}
    labels = {}
    for source in sources:
        mine = parts[source]
        # A file name alone ("disp1.png") says little: start from its folder when it has one.
        shortest = 2 if len(mine) > 1 and "." in split_name(mine[-1])[0] and _registry_name(source) is None else 1
        for length in range(shortest, len(mine) + 1):
            label = "/".join(mine[-length:])
            if all("/".join(parts[o][-length:]) != label for o in sources if o != source):
                break
        else:
            label = source  # another source reads as the very same scene: keep what was written
        labels[source] = label
    counts: defaultdict[str, int] = defaultdict(int)
    for label in labels.values():
        counts[label] += 1
    return {s: (label if counts[label] == 1 else s) for s, label in labels.items()}


#: Names the report itself writes; a spec may not take them.
_RESERVED_STEMS = {"index", "readme", "table4"}
#: Names Windows refuses whatever the extension.
_DEVICE_STEMS = {"con", "prn", "aux", "nul"} | {f"{d}{i}" for d in ("com", "lpt") for i in range(1, 10)}
#: Characters of a spec name's file stem; anything else becomes "_".
_STEM_CHARACTERS = re.compile(r"[^A-Za-z0-9._-]+")
_STEM_MAX = 80


def file_stems(names: Iterable[str]) -> dict[str, str]:
    """The file stem of every spec name: letters, digits, ``.``, ``_`` and ``-`` only, not
    starting with a dot, at most 80 characters, none of the report's own names, none ending in a
    suffix the report appends (``_cells``), no two alike (case-insensitively). A stem that had to
    change carries 8 hex digits of the name's sha256, so ``../escaped`` becomes
    ``escaped-<hash>``.

    Parameters
    ----------
    names
        The spec names of a store.

    Returns
    -------
    dict
        Name -> stem.
    """
    stems, taken = {}, set()
    for name in dict.fromkeys(names):
        stem = _STEM_CHARACTERS.sub("_", name).strip("._-")[:_STEM_MAX].rstrip("._-") or "spec"
        lower = stem.lower()
        # "<stem>_cells.csv" sits beside a preset's "<stem>.csv": no stem may end like that.
        if stem != name or lower in _RESERVED_STEMS | _DEVICE_STEMS or lower in taken or lower.endswith("_cells"):
            digest, salt = stem, 0
            while True:  # a hashed stem may still meet another spec's name written just like it
                salted = name if salt == 0 else f"{name}\0{salt}"
                stem = f"{digest}-{hashlib.sha256(salted.encode('utf-8')).hexdigest()[:8]}"
                if stem.lower() not in taken:
                    break
                salt += 1
        stems[name] = stem
        taken.add(stem.lower())
    return stems


def output_file(out: Path, filename: str) -> Path:
    """``out / filename``, refused unless it resolves to a file directly inside ``out`` (a
    sanitised name cannot leave it; a symbolic link planted in the folder could).

    Parameters
    ----------
    out
        The report's folder.
    filename
        A file name (no folder part).

    Returns
    -------
    pathlib.Path
        The path to write.

    Raises
    ------
    ValueError
        The path would lie outside ``out``.
    """
    folder = out.resolve()
    target = (out / filename).resolve()
    if target.parent != folder or filename != target.name:
        raise ValueError(f"report file {filename!r} would be written outside the output folder {out}; refused")
    return target


__all__ = ["file_stems", "image_labels", "output_file", "paper_image"]
