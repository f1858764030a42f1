"""Scene families: every kind of scene source the library reads, one entry each.

A family (:class:`SceneFamily`) is what a scene name's first part selects -- ``middlebury`` in
``middlebury/2006/Aloe``, ``kitti`` in ``kitti/000001/camera``, ``synthetic/planes`` -- or, for a
path, the family that claims the file or folder by its layout (``file``, ``folder``, and the
drive folders of the sequence readers). Each entry gives its loader, its options record (the
query ``?key=value&...``, declared with :func:`sparsescan.options.option` as a sampler's options
are, so a bad query option reads like a bad sampler option) and, for a sequence, how many frames
it has and the frames in order.

:mod:`sparsescan.data.source` parses a name into a typed :class:`~sparsescan.data.source.SceneSource`
against this table and formats it back; ``load_scene``, ``sparsescan stream``, specs and reports
read scenes through it. Adding a family is one loader (with its options record) plus one
:func:`register_family` call (docs/scene-sources.md).
"""

from __future__ import annotations

import functools
import logging
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._validate import add_entry
from ..files import FileRefusedError, folder_entries, shown
from ..limits import MAX_FRAMES  # the most frames a sequence may have, checked before any frame is made
from ..options import OptionsRecord, option
from ..scene import Scene
from . import kitti, ouster, synthetic
from .kitti_odometry import KittiOdometrySequence, is_odometry_sequence
from .kitti_raw import KittiRawDrive, is_kitti_raw_drive
from .range_sequence import RangeSequenceOptions, sequence_loaders
from .errors import SceneNotFoundError
from .kitti import KittiCameraOptions, KittiRangeOptions
from .registry import REGISTRY, find_scene_file, lookup_scene, registry_names

logger = logging.getLogger(__name__)

#: (identifier, options record, data directory or None) -> the scene.
Loader = Callable[[str, Any, "Path | None"], Scene]


@dataclass(frozen=True)
class TextCodec:
    """How a query value that no option check describes is read from text and written back."""

    parse: Callable[[str], Any]
    format: Callable[[Any], str]
    #: What the text must look like, for the error message.
    expected: str


def _parse_shape(text: str) -> tuple[int, int]:
    match = re.fullmatch(r"\s*(\d+)\s*x\s*(\d+)\s*", text)
    if match is None:
        raise ValueError(text)
    return int(match.group(1)), int(match.group(2))


def _parse_pair(text: str) -> tuple[float, float]:
    low, high = text.split(",")
    return float(low), float(high)


#: An image shape ``HxW``.
SHAPE_CODEC = TextCodec(_parse_shape, lambda shape: f"{shape[0]}x{shape[1]}", "HEIGHTxWIDTH, e.g. 120x160")
#: A pair of numbers ``MIN,MAX``.
PAIR_CODEC = TextCodec(_parse_pair, lambda pair: f"{pair[0]:g},{pair[1]:g}", "MIN,MAX in degrees, e.g. -45,45")


@dataclass(frozen=True)
class SceneFamily:
    """Everything the library knows of one kind of scene source.

    Attributes
    ----------
    name:
        The family's name; a prefixed family's scene names start with it (``synthetic/planes``).
    options:
        Its options record (the query keys are its fields).
    load:
        ``(identifier, record, data_dir) -> Scene``; for a sequence the record's ``frame`` picks
        the frame.
    help:
        One line for listings and errors.
    identifiers:
        What an identifier looks like (``YEAR/SCENE``), for errors; "" where there is none.
    canonical:
        ``identifier -> identifier`` as the family writes it, raising ``ValueError`` (or
        :class:`SceneNotFoundError`) for one it does not have; None: taken as written.
    options_for:
        The record type of an identifier where it depends on it (a KITTI frame's view).
    codecs:
        How fields whose check says nothing about text (a shape, a pair) are parsed and written.
    prefixed:
        False for a path family: its names are paths, not ``family/identifier``.
    claims_path:
        A path family's test of a path (its layout): True when the family reads it.
    claim_priority:
        Path families are asked in decreasing priority (a drive folder before a plain folder).
    alias:
        ``name -> identifier`` for unprefixed names the family also reads (a bare ``Aloe``),
        or None.
    frame_count:
        A sequence: ``(identifier, record, data_dir) -> number of frames``; None for a still scene.
    title:
        ``identifier -> readable name`` for figures ("Aloe (Middlebury 2006)"), None for the
        family's name and the identifier in words; it may return None to fall back to a path's stem.
    frames:
        A sequence's frames in order, ``(identifier, record, data_dir) -> iterator of Scene``,
        where reading them in order is cheaper than one by one; None: ``load`` per frame.
    """

    name: str
    options: type[OptionsRecord]
    load: Loader
    help: str
    identifiers: str = ""
    canonical: Callable[[str], str] | None = None
    options_for: Callable[[str], type[OptionsRecord]] | None = None
    codecs: Mapping[str, TextCodec] = field(default_factory=dict)
    prefixed: bool = True
    claims_path: Callable[[Path], bool] | None = None
    claim_priority: int = 0
    alias: Callable[[str], str | None] | None = None
    frame_count: Callable[[str, Any, "Path | None"], int] | None = None
    frames: Callable[[str, Any, "Path | None"], Iterator[Scene]] | None = None
    title: Callable[[str], str | None] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not re.fullmatch(r"[a-z0-9][a-z0-9_.-]*(/[a-z0-9][a-z0-9_.-]*)*",
                                                               self.name):
            raise ValueError(f"family name must be lower-case words joined by '/'; got {self.name!r}")
        if not (isinstance(self.options, type) and issubclass(self.options, OptionsRecord)):
            raise TypeError(f"family {self.name!r}: options must be an OptionsRecord dataclass")
        if self.prefixed == (self.claims_path is not None):
            raise ValueError(f"family {self.name!r}: a path family (prefixed=False) claims paths by claims_path; "
                             "a prefixed one is named, not claimed")
        if self.frames is not None and self.frame_count is None:
            raise ValueError(f"family {self.name!r}: frames without frame_count; a sequence says how long it is")
        if self.is_sequence and "frame" not in self.options.field_names():
            raise ValueError(f"family {self.name!r}: a sequence's options record must have a 'frame' field "
                             "(the frame a single load picks)")

    @property
    def is_sequence(self) -> bool:
        """Whether the family's sources are sequences of frames."""
        return self.frame_count is not None

    def record_type(self, identifier: str) -> type[OptionsRecord]:
        """The options record an ``identifier`` of this family takes."""
        return self.options if self.options_for is None else self.options_for(identifier)


FAMILIES: dict[str, SceneFamily] = {}


def register_family(entry: SceneFamily) -> SceneFamily:
    """Add ``entry`` to :data:`FAMILIES`, where names, paths and ``stream`` find it from then on.

    A prefixed family is found by its name; a path family is asked, in decreasing
    ``claim_priority``, whether it claims a path (the generic ``folder`` asks last, at -100).
    Returns ``entry``; a TypeError for anything but a SceneFamily, a ValueError for a name taken.
    """
    return add_entry(FAMILIES, entry, kind=SceneFamily, what="scene family")


def family(name: str) -> SceneFamily:
    """The family ``name``; a ValueError lists the registered ones."""
    try:
        return FAMILIES[name]
    except (KeyError, TypeError):
        raise ValueError(f"scene family must be one of {', '.join(FAMILIES)}; got {name!r}") from None


def path_families() -> tuple[SceneFamily, ...]:
    """The families that claim paths, in the order they are asked (highest priority first)."""
    claimants = [entry for entry in FAMILIES.values() if entry.claims_path is not None]
    return tuple(sorted(claimants, key=lambda entry: -entry.claim_priority))


def sequence_families() -> tuple[SceneFamily, ...]:
    """The families whose sources are sequences."""
    return tuple(entry for entry in FAMILIES.values() if entry.is_sequence)


# --- Middlebury ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class NoOptions(OptionsRecord):
    """The record of a family that takes no option (besides every scene's size and resample)."""


def _middlebury_canonical(identifier: str) -> str:
    try:
        entry = lookup_scene(f"middlebury/{identifier}")
    except KeyError:
        raise SceneNotFoundError(f"no registered Middlebury scene {identifier!r}; registered: "
                                 f"{', '.join(n.split('/', 1)[1] for n in registry_names(collection='middlebury'))}"
                                 ) from None
    return f"{entry.year}/{entry.scene}"


def _middlebury_alias(name: str) -> str | None:
    try:
        entry = lookup_scene(name)
    except KeyError:
        return None
    return f"{entry.year}/{entry.scene}" if entry.collection == "middlebury" else None


def _middlebury_title(identifier: str) -> str | None:
    parts = identifier.split("/")
    return f"{parts[1]} (Middlebury {parts[0]})" if len(parts) == 2 else None


def _load_middlebury(identifier: str, record: NoOptions, data_dir: Path | None) -> Scene:
    from .png_depth import load_middlebury

    name = f"middlebury/{identifier}"
    return load_middlebury(find_scene_file(name, data_dir=data_dir), name=REGISTRY[name].name)


# --- KITTI object frames ---------------------------------------------------------------------------

_KITTI_VIEWS = {"range": KittiRangeOptions, "camera": KittiCameraOptions}


def _kitti_canonical(identifier: str) -> str:
    if re.fullmatch(r"\d{6}/(range|camera)", identifier) is None:
        raise ValueError(f"a KITTI object scene is kitti/FRAME/VIEW with FRAME six digits (000001) and VIEW "
                         f"range or camera; got kitti/{identifier}")
    return identifier


def _kitti_options(identifier: str) -> type[OptionsRecord]:
    return _KITTI_VIEWS[_kitti_canonical(identifier).split("/")[1]]


def _kitti_title(identifier: str) -> str | None:
    parts = identifier.split("/")
    if len(parts) != 2:
        return None
    return f"KITTI {parts[0]}, {_KITTI_VIEW_WORDS.get(parts[1], parts[1])}"


_KITTI_VIEW_WORDS = {"range": "range image", "camera": "camera plane"}


def _load_kitti(identifier: str, record: KittiRangeOptions | KittiCameraOptions, data_dir: Path | None) -> Scene:
    frame, view = identifier.split("/")
    return kitti.load_kitti_object(frame, view, record, data_dir=data_dir)


# --- synthetic scenes --------------------------------------------------------------------------------

def _synthetic(generator: Callable[..., Scene]) -> Loader:
    def load(identifier: str, record: OptionsRecord, data_dir: Path | None) -> Scene:
        return generator(**record.as_kwargs())
    return load


def _moving_planes_count(identifier: str, record: synthetic.MovingPlanesOptions, data_dir: Path | None) -> int:
    return record.frames


# --- files and folders ---------------------------------------------------------------------------------

#: Depth maps a file source may be (8/16-bit PNG, PFM, .npy).
DEPTH_SUFFIXES = (".png", ".pfm", ".npy")
#: Point clouds, loaded as their range image at the default layout.
POINT_CLOUD_SUFFIXES = (".bin", ".ply", ".pcd")
#: What a folder sequence takes as frames, in name order.
FRAME_SUFFIXES = DEPTH_SUFFIXES + POINT_CLOUD_SUFFIXES


def _claims_file(path: Path) -> bool:
    # A missing file with a known suffix is still a file source: its error is "not found".
    return (path.is_file() or path.suffix.lower() in FRAME_SUFFIXES
            or (path.is_dir() and (path / "disp1.png").is_file()))  # an unpacked 2-view scene folder


def _load_file(identifier: str, record: NoOptions, data_dir: Path | None) -> Scene:
    from .loaders import load_depth_file

    path = Path(identifier).expanduser()
    if path.suffix.lower() in POINT_CLOUD_SUFFIXES:
        from .pointcloud import read_point_cloud
        from .range_image import range_image_scene

        return range_image_scene(read_point_cloud(path))
    if path.is_dir():
        path = path / "disp1.png"
    return load_depth_file(path)


@dataclass(frozen=True)
class FolderOptions(OptionsRecord):
    """A folder of frames: which one a single load takes."""

    frame: int = option(0, help="The frame (in name order) a single load takes.", check="nonnegative_int")


def folder_frame_files(folder: str | Path, *, report_skipped: bool = False) -> tuple[Path, ...]:
    """The frames of a folder sequence: its depth maps and point clouds, in name order
    (:func:`sparsescan.files.folder_entries`: regular files only).

    Parameters
    ----------
    folder
        The folder.
    report_skipped
        Log one warning per entry skipped as no regular file (a pipe, a device, a dangling link,
        a loop of links), naming it and why, and the count of files of other extensions at INFO.

    Returns
    -------
    tuple of Path
        The frame files (at least one).

    Raises
    ------
    SceneNotFoundError
        When the folder holds no frame, or more than :data:`MAX_FRAMES`.
    """
    folder = Path(folder).expanduser()
    try:  # a huge folder is refused, not listed whole
        listing = folder_entries(folder, suffixes=FRAME_SUFFIXES, what="folder", max_entries=4 * MAX_FRAMES)
    except FileRefusedError as exc:
        raise SceneNotFoundError(str(exc)) from None
    if report_skipped:
        _report_skipped(str(folder), tuple((path.name, reason) for path, reason in listing.skipped),
                        len(listing.others))
    files = listing.files
    if not files:
        raise SceneNotFoundError(f"folder {str(folder)!r} holds no depth map ({', '.join(FRAME_SUFFIXES)})")
    if len(files) > MAX_FRAMES:
        raise SceneNotFoundError(f"folder {str(folder)!r} holds more than {MAX_FRAMES} frames")
    return files


@functools.lru_cache(maxsize=64)
def _report_skipped(folder: str, skipped: tuple[tuple[str, str], ...], others: int) -> None:
    """The warnings of :func:`folder_frame_files`, once per folder and listing (a stream counts
    its frames more than once)."""
    for name, reason in skipped:
        logger.warning("%s: skipped %s: %s", shown(folder), shown(name), reason)
    if others:
        logger.info("%s: skipped %d file(s) of another extension than %s", shown(folder), others,
                    ", ".join(FRAME_SUFFIXES))


def _folder_count(identifier: str, record: FolderOptions, data_dir: Path | None) -> int:
    return len(folder_frame_files(identifier, report_skipped=True))


def _load_folder_frame(identifier: str, record: FolderOptions, data_dir: Path | None) -> Scene:
    files = folder_frame_files(identifier)
    if record.frame >= len(files):
        raise ValueError(f"frame must be in [0, {len(files)}) for folder {identifier!r}; got {record.frame}")
    return _load_file(str(files[record.frame]), NoOptions(), data_dir)


def _folder_frames(identifier: str, record: FolderOptions, data_dir: Path | None) -> Iterator[Scene]:
    for path in folder_frame_files(identifier):
        yield _load_file(str(path), NoOptions(), data_dir)


# --- the built-in families -------------------------------------------------------------------------------

_raw_load, _raw_count, _raw_frames = sequence_loaders(KittiRawDrive)
_odometry_load, _odometry_count, _odometry_frames = sequence_loaders(KittiOdometrySequence)

for _entry in (
    SceneFamily("middlebury", NoOptions, _load_middlebury, identifiers="YEAR/SCENE",
                help="A registered Middlebury 2005/2006 scene (its disparity map and colour view).",
                canonical=_middlebury_canonical, alias=_middlebury_alias, title=_middlebury_title),
    SceneFamily("kitti", KittiRangeOptions, _load_kitti, identifiers="FRAME/VIEW",
                help="A KITTI object frame in the data directory: its scan as a range image or in the camera.",
                canonical=_kitti_canonical, options_for=_kitti_options, codecs={"fov": PAIR_CODEC}, title=_kitti_title),
    SceneFamily("synthetic/planes", synthetic.PlanesOptions, _synthetic(synthetic.piecewise_planar),
                help="Slanted planes with occlusion edges (the default scene).", codecs={"shape": SHAPE_CODEC}),
    SceneFamily("synthetic/ellipse", synthetic.EllipseOptions, _synthetic(synthetic.ellipse),
                help="The ellipses of Fig. 2.", codecs={"shape": SHAPE_CODEC}),
    SceneFamily("synthetic/fig6", synthetic.Fig6Options, _synthetic(synthetic.fig6_example),
                help="The 25 x 25 example of Fig. 6."),
    SceneFamily("synthetic/planes-moving", synthetic.MovingPlanesOptions, _synthetic(synthetic.moving_planes),
                help="A moving piecewise-planar sequence.", codecs={"shape": SHAPE_CODEC},
                frame_count=_moving_planes_count),
    SceneFamily("file", NoOptions, _load_file, prefixed=False, claims_path=_claims_file, claim_priority=10,
                help="A depth file (.png, .pfm, .npy), a point cloud (.bin, .ply, .pcd: its range image) or a "
                     "Middlebury scene folder holding disp1.png."),
    SceneFamily("kitti-raw", RangeSequenceOptions, _raw_load, prefixed=False, claims_path=is_kitti_raw_drive,
                claim_priority=30, frame_count=_raw_count, frames=_raw_frames, codecs={"fov": PAIR_CODEC},
                help="A KITTI raw drive folder (<date>_drive_<NNNN>_sync): its scans as range images in one "
                     "layout, with the OXTS poses and the sweeps' times."),
    SceneFamily("kitti-odometry", RangeSequenceOptions, _odometry_load, prefixed=False,
                claims_path=is_odometry_sequence, claim_priority=30, frame_count=_odometry_count,
                frames=_odometry_frames, codecs={"fov": PAIR_CODEC},
                help="A KITTI odometry sequence folder (sequences/NN): its scans as range images in one layout, "
                     "with poses/NN.txt and times.txt."),
    SceneFamily("ouster", ouster.OusterOptions, ouster.load_ouster_frame, prefixed=False,
                claims_path=ouster.is_ouster_recording, claim_priority=30, frame_count=ouster.count_ouster_frames,
                frames=ouster.ouster_frames,
                help="An Ouster recording (.pcap with its metadata JSON beside it; needs ouster-sdk): its "
                     "destaggered frames, RANGE in mm, in the sensor's layout."),
    SceneFamily("folder", FolderOptions, _load_folder_frame, prefixed=False, claims_path=Path.is_dir,
                claim_priority=-100, frame_count=_folder_count, frames=_folder_frames,
                help="A folder of depth maps or point clouds, one frame each, in name order."),
):
    register_family(_entry)


__all__ = ["DEPTH_SUFFIXES", "FAMILIES", "FRAME_SUFFIXES", "FolderOptions", "MAX_FRAMES", "NoOptions",
           "PAIR_CODEC", "POINT_CLOUD_SUFFIXES", "SHAPE_CODEC", "SceneFamily", "TextCodec", "family",
           "folder_frame_files", "path_families", "register_family",
           "sequence_families"]
