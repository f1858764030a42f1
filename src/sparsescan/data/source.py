"""A scene source as a typed value: :class:`SceneSource` (family, identifier, options), parsed
from a scene name and formatted back, in this one module.

A name is ``FAMILY/IDENTIFIER?key=value&...`` (``middlebury/2006/Aloe``, ``kitti/000001/camera?max_depth=80``,
``synthetic/planes?seed=3``) or a path (a file, a folder, a drive folder), which the path
families (:func:`sparsescan.data.family.path_families`) claim by its layout. The query's keys are
the fields of the family's options record, checked by that record as a sampler's options are;
``size=`` and ``resample=`` (data/resize.py) are taken by every family. A bare registered name
(``Aloe``, ``2006/Aloe``) is read by the family that claims it (Middlebury).

>>> source = parse_source("synthetic/planes-moving?frames=4&seed=1")
>>> source.family, source.frame_count()
('synthetic/planes-moving', 4)
>>> format_source(source)
'synthetic/planes-moving?frames=4&seed=1'
"""

from __future__ import annotations

import dataclasses
import itertools
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import Any

from ..options import OptionsRecord
from ..scene import Scene
from .errors import SceneNotFoundError
from .family import FAMILIES, MAX_FRAMES, SceneFamily, family, path_families, sequence_families
from .registry import registry_names
from .resize import RESAMPLE_KERNELS, ResizeRequest, parse_size, resize_scene

#: The query keys every family takes: the resize before sampling (data/resize.py).
RESIZE_KEYS = ("size", "resample")
#: The sequence a frame loop streams when none is named: the built-in moving scene.
DEFAULT_SEQUENCE = "synthetic/planes-moving?frames=60&seed=0"


@dataclass(frozen=True)
class SceneSource:
    """A scene source: which family reads it, what it names there, and its checked options.

    Attributes
    ----------
    family:
        The family's name (:data:`sparsescan.data.family.FAMILIES`).
    identifier:
        What the source names in its family (``2006/Aloe``, ``000001/camera``; a path for a path
        family; "" for a synthetic scene).
    options:
        The family's options record, every field checked.
    given:
        The options the name wrote (in its order): what :func:`format_source` writes back.
    resize:
        The resize before sampling (``size=``, ``resample=``), or None.
    """

    family: str
    identifier: str
    options: OptionsRecord
    given: tuple[str, ...] = ()
    resize: ResizeRequest | None = None

    def __post_init__(self) -> None:
        entry = family(self.family)
        expected = entry.record_type(self.identifier)
        if type(self.options) is not expected:
            raise TypeError(f"options of a {self.family} source must be a {expected.__name__}; "
                            f"got {type(self.options).__name__}")
        stray = [name for name in self.given if name not in expected.field_names()]
        if stray:
            raise ValueError(f"given names options {', '.join(stray)} that {self.family} does not take")
        if self.resize is not None and not isinstance(self.resize, ResizeRequest):
            raise TypeError(f"resize must be a ResizeRequest or None; got {type(self.resize).__name__}")

    @property
    def entry(self) -> SceneFamily:
        """The source's family."""
        return FAMILIES[self.family]

    @property
    def is_sequence(self) -> bool:
        """Whether the source is a sequence of frames."""
        return self.entry.is_sequence

    def with_options(self, **options: Any) -> SceneSource:
        """The source with ``options`` changed (checked by the record) and marked as given
        (``source.with_options(frame=3)``)."""
        record = self.entry.record_type(self.identifier).from_options(
            {**self.options.as_kwargs(), **options}, owner=f"scene family {self.family!r}")
        given = self.given + tuple(name for name in options if name not in self.given)
        return dataclasses.replace(self, options=record, given=given)

    def load(self, *, data_dir: str | os.PathLike[str] | None = None) -> Scene:
        """The scene (a sequence's ``frame``), resized when the source says so.

        Parameters
        ----------
        data_dir
            Where registered scenes live (default ``$SPARSESCAN_DATA``).

        Returns
        -------
        Scene
            The scene as its family loads it (unknown pixels masked; crop and policy are the
            caller's, :func:`sparsescan.data.load_scene`).
        """
        scene = self.entry.load(self.identifier, self.options, _data_dir(data_dir))
        return scene if self.resize is None else resize_scene(scene, self.resize)

    def frame_count(self, *, data_dir: str | os.PathLike[str] | None = None) -> int:
        """The number of frames of a sequence source.

        Raises
        ------
        ValueError
            When the source is not a sequence, or has more than ``MAX_FRAMES`` frames.
        """
        entry = self.entry
        if entry.frame_count is None:
            raise ValueError(f"scene {format_source(self)!r} is not a sequence; sequences: "
                             f"{_sequence_hint()}")
        count = entry.frame_count(self.identifier, self.options, _data_dir(data_dir))
        if not 1 <= count <= MAX_FRAMES:
            raise ValueError(f"frames must be in [1, {MAX_FRAMES}]; {format_source(self)!r} has {count}")
        return count

    def frames(self, *, data_dir: str | os.PathLike[str] | None = None) -> Iterator[Scene]:
        """A sequence's frames in order, each loaded when it is reached (resized if asked); at
        most :meth:`frame_count` of them.

        Raises
        ------
        ValueError
            When the source is not a sequence (now, before any frame is read).
        """
        count = self.frame_count(data_dir=data_dir)
        entry = self.entry
        folder = _data_dir(data_dir)
        scenes: Iterator[Scene]
        if entry.frames is not None:
            scenes = itertools.islice(entry.frames(self.identifier, self.options, folder), count)
        else:
            scenes = (entry.load(self.identifier, dataclasses.replace(self.options, frame=index), folder)
                      for index in range(count))
        return scenes if self.resize is None else (resize_scene(scene, self.resize) for scene in scenes)

    def __str__(self) -> str:
        return format_source(self)


def _data_dir(data_dir: str | os.PathLike[str] | None) -> Path | None:
    if data_dir is None:
        return None
    if not isinstance(data_dir, (str, os.PathLike)):
        raise TypeError(f"data_dir must be a str, os.PathLike or None; got {type(data_dir).__name__}")
    return Path(data_dir).expanduser()


def _sequence_hint() -> str:
    return ", ".join(f"{entry.name} ({entry.help.rstrip('.')})" if not entry.prefixed else entry.name
                     for entry in sequence_families())


# --- parse ---------------------------------------------------------------------------------------

def parse_source(text: str | os.PathLike[str] | SceneSource) -> SceneSource:
    """The typed source a scene name or path stands for.

    Parameters
    ----------
    text : str, os.PathLike or SceneSource
        ``FAMILY/IDENTIFIER?key=value&...``, a bare registered name, or a path (a query may
        follow a path too); a SceneSource is returned as it is.

    Returns
    -------
    SceneSource
        The source, its options checked by its family's record.

    Raises
    ------
    ValueError
        An option the family does not take, a value it does not allow, or a query that is not
        ``key=value`` pairs (naming the option and what is allowed).
    SceneNotFoundError
        No family reads the name (the families and registered scenes are listed).
    """
    if isinstance(text, SceneSource):
        return text
    if isinstance(text, os.PathLike):
        return _claimed(Path(text), str(Path(text)), "", str(text))
    if not isinstance(text, str):
        raise TypeError(f"a scene source must be a str, an os.PathLike or a SceneSource; got {type(text).__name__}")
    written = text.strip()
    base, query = split_name(written)
    path = Path(base).expanduser()
    named = _named_family(base)
    if named is not None and not path.is_file():  # a file that is there is read as the file
        return _build(named[0], named[1], query, written)
    for entry in path_families():
        assert entry.claims_path is not None  # path_families() holds only claimants
        if entry.claims_path(path):
            return _build(entry, base, query, written)
    for entry in FAMILIES.values():
        identifier = entry.alias(base) if entry.alias is not None else None
        if identifier is not None:
            return _build(entry, identifier, query, written)
    raise SceneNotFoundError(
        f"source {written!r} is neither a file, a folder nor the name of a scene family: "
        f"{', '.join(_family_forms())}; registered: "
        f"{', '.join(n.rsplit('/', 1)[1] for n in registry_names(collection='middlebury'))}")


def parse_sequence(text: str | os.PathLike[str] | SceneSource | None = None) -> SceneSource:
    """The sequence source ``text`` names (None: :data:`DEFAULT_SEQUENCE`), to stream whole.

    Parameters
    ----------
    text : str, os.PathLike, SceneSource or None
        A sequence's name or path: a folder of frames, ``synthetic/planes-moving?frames=N&seed=S``,
        or any family that is a sequence (:func:`sparsescan.data.family.sequence_families`).

    Returns
    -------
    SceneSource
        The source, a sequence.

    Raises
    ------
    ValueError
        When ``text`` names no sequence (a still scene, a file, nothing at all; the sequence
        families are listed), or picks one frame with ``frame=``.
    """
    try:
        source = parse_source(DEFAULT_SEQUENCE if text is None else text)
    except SceneNotFoundError:
        source = None
    if source is None or not source.is_sequence:
        absent = " (no such file or folder)" if source is None and not os.path.lexists(str(text)) else ""
        raise ValueError(f"{str(text)!r} is neither a folder of frames nor a sequence{absent}; "
                         f"sequences: {_sequence_hint()}")
    if "frame" in source.given:
        raise ValueError(f"{str(text)!r} takes no frame= here: a sequence is streamed whole, every frame "
                         "(frame= picks one frame of it for load_scene)")
    return source


def split_name(text: str) -> tuple[str, str]:
    """A scene name's base and its query as written (``"synthetic/planes?seed=2"`` ->
    ``("synthetic/planes", "seed=2")``; the query "" when there is none). The one place the
    name syntax is cut; it reads names of scenes that need not exist here (a store's)."""
    if not isinstance(text, str):
        raise TypeError(f"a scene name must be a str; got {type(text).__name__}")
    base, _, query = text.partition("?")
    return base, query


def query_pairs(query: str) -> list[tuple[str, str]]:
    """The ``key=value`` pairs of a query as written, in order (a part without ``=`` is refused)."""
    pairs = []
    for part in filter(None, query.split("&")):
        key, equals, value = part.partition("=")
        if not equals or not key:
            raise ValueError(f"query part {part!r} must be key=value")
        pairs.append((key, value))
    return pairs


def _named_family(base: str) -> tuple[SceneFamily, str] | None:
    """The prefixed family a name's base starts with (the longest), with the identifier after it."""
    lowered = base.lower().rstrip("/")
    prefixed = sorted((entry for entry in FAMILIES.values() if entry.prefixed), key=lambda e: -len(e.name))
    for entry in prefixed:
        if lowered == entry.name or lowered.startswith(entry.name + "/"):
            return entry, base.strip("/")[len(entry.name):].strip("/")
    return None


def readable_name(name: str) -> str:
    """A scene's name for a reader: "Aloe (Middlebury 2006)", "KITTI 000000, range image",
    "synthetic planes (seed 2, n_planes 4)", a file's stem; the query's options follow in
    brackets. Only the text is read (the scene need not exist here).

    Parameters
    ----------
    name : str
        A scene's name (``Scene.name``) or source.

    Returns
    -------
    str
        The readable name.
    """
    base, query = split_name(str(name))
    try:
        pairs = query_pairs(query)
    except ValueError:
        pairs = [(query, "")]
    options = ", ".join(f"{key} {value}".strip() for key, value in pairs)
    named = _named_family(base)
    readable = None
    if named is not None:
        entry, identifier = named
        if entry.title is not None:
            readable = entry.title(identifier)
        else:
            readable = " ".join([*entry.name.split("/"), identifier]).strip()
    if readable is None:
        readable = PurePath(base).stem or base
    return f"{readable} ({options})" if options else readable


def _claimed(path: Path, identifier: str, query: str, written: str) -> SceneSource:
    for entry in path_families():
        assert entry.claims_path is not None
        if entry.claims_path(path):
            return _build(entry, identifier, query, written)
    raise SceneNotFoundError(f"no file or folder at {str(path)!r}")


def _family_forms() -> list[str]:
    return [entry.name + (f"/{entry.identifiers}" if entry.identifiers else "")
            for entry in FAMILIES.values() if entry.prefixed]


def _build(entry: SceneFamily, identifier: str, query: str, written: str) -> SceneSource:
    if entry.prefixed and not entry.identifiers and identifier:
        raise SceneNotFoundError(f"unknown scene {written!r}: {entry.name} takes no identifier after its name; "
                                 f"families: {', '.join(_family_forms())}")
    if entry.prefixed and entry.identifiers and not identifier:
        raise SceneNotFoundError(f"scene {written!r} names no {entry.name} scene: write "
                                 f"{entry.name}/{entry.identifiers}")
    if entry.canonical is not None:
        identifier = entry.canonical(identifier)
    record_type = entry.record_type(identifier)
    fields = {item.name: item for item in dataclasses.fields(record_type)}
    values: dict[str, Any] = {}
    resize: dict[str, str] = {}
    try:
        pairs = query_pairs(query)
    except ValueError as exc:
        raise ValueError(f"scene {written!r}: {exc} with key one of {', '.join(_keys(record_type))}") from None
    for key, text in pairs:
        if key in values or key in resize:
            raise ValueError(f"scene {written!r}: {key} must be given once, as {key}=VALUE")
        if key in RESIZE_KEYS:
            resize[key] = text
            continue
        if key not in fields:
            raise ValueError(f"scene {written!r}: {key} is not an option of scene family {entry.name!r}; it takes "
                             f"{', '.join(_keys(record_type))}")
        values[key] = _from_text(entry, fields[key], text, written)
    if "resample" in resize and "size" not in resize:
        raise ValueError(f"scene {written!r}: resample needs a size (e.g. size=512x512)")
    request = None if "size" not in resize else parse_size(resize["size"],
                                                           resample=resize.get("resample", RESAMPLE_KERNELS[0]))
    try:
        record = record_type.from_options(values, owner=f"scene family {entry.name!r}")
    except (ValueError, TypeError) as exc:
        raise ValueError(f"scene {written!r}: {exc}") from None
    return SceneSource(entry.name, identifier, record, tuple(values), request)


def _keys(record_type: type[OptionsRecord]) -> tuple[str, ...]:
    return record_type.field_names() + RESIZE_KEYS


def _from_text(entry: SceneFamily, item: dataclasses.Field[Any], text: str, written: str) -> Any:
    """A query value in the field's own type (the record then checks its range)."""
    codec = entry.codecs.get(item.name)
    check = item.metadata["check"]
    if item.metadata.get("optional") and text.lower() == "none":
        return None
    try:
        if codec is not None:
            return codec.parse(text)
        if check in ("positive_int", "nonnegative_int"):
            return int(text)
        if check in ("fraction", "positive", "nonnegative"):
            return float(text)
        if check == "flag":
            return {"true": True, "1": True, "false": False, "0": False}[text.lower()]
        if check == "choice":
            return next(choice for choice in item.metadata["choices"] if str(choice) == text)
    except (ValueError, KeyError, StopIteration):
        expected = _EXPECTED.get(check, "a value it allows") if codec is None else codec.expected
        if check == "choice":
            expected = "one of " + ", ".join(str(choice) for choice in item.metadata["choices"])
        raise ValueError(f"scene {written!r}: {item.name} must be {expected}; got {text!r}") from None
    return text


_EXPECTED = {"positive_int": "an integer", "nonnegative_int": "an integer", "fraction": "a number",
             "positive": "a number", "nonnegative": "a number", "flag": "true or false"}


# --- format ---------------------------------------------------------------------------------------

def format_source(source: SceneSource) -> str:
    """The name of ``source``: what :func:`parse_source` reads back as the same source.

    Parameters
    ----------
    source : SceneSource
        The source.

    Returns
    -------
    str
        ``FAMILY/IDENTIFIER?key=value&...`` (a path family: the path), the options it was given
        in their order, then ``size`` and ``resample``.
    """
    if not isinstance(source, SceneSource):
        raise TypeError(f"source must be a SceneSource; got {type(source).__name__}")
    entry = source.entry
    if entry.prefixed:
        base = entry.name + (f"/{source.identifier}" if source.identifier else "")
    else:
        base = source.identifier
    parts = [f"{name}={_to_text(entry, name, getattr(source.options, name))}" for name in source.given]
    if source.resize is not None:
        parts += [f"size={source.resize.size_text}", f"resample={source.resize.resample}"]
    return base + ("?" + "&".join(parts) if parts else "")


def _to_text(entry: SceneFamily, name: str, value: Any) -> str:
    codec = entry.codecs.get(name)
    if codec is not None and value is not None:
        return codec.format(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if value != int(value) else f"{value:g}"
    return str(value)


__all__ = ["DEFAULT_SEQUENCE", "RESIZE_KEYS", "SceneSource", "format_source", "parse_sequence", "parse_source",
           "query_pairs", "readable_name", "split_name"]
