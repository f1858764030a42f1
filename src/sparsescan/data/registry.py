"""The dataset registry: the 27 Middlebury 2005/2006 ThirdSize scenes, the KITTI frame, and the
data directory.

Each scene is unpacked, as the official "2views" archive unpacks, to
``<data dir>/middlebury/<year>/<Scene>/{disp1.png, view1.png}``. The archive address follows the
pattern of the 2005 and 2006 pages on vision.middlebury.edu
(``scenes<year>/ThirdSize/zip-2views/<Scene>-2views.zip``).

The sha256 and size of each extracted ``disp1.png`` and ``view1.png`` come from the table in
``_middlebury_table.py`` (transcribed from the test data's MANIFEST.tsv); the ``view1.png`` is
the single illumination/exposure that the 2-view archive ships. No archive checksum is known --
none was computed from an official download -- so ``archive_sha256`` is None and a download is
verified by its extracted files instead.

The KITTI frame (object benchmark, training frame 000000) is registered twice, one entry per
scene made from it: ``kitti/000000/range`` (the scan as a range image, rows = beams) and
``kitti/000000/camera`` (the scan projected into the colour camera, with the colour view). Its
files, laid out as the benchmark unpacks under ``<data dir>/kitti/object/training/``, carry the
test data's MANIFEST.tsv checksums; KITTI's terms (CC BY-NC-SA 3.0, download after registering)
leave it without a download address: ``url`` is None and ``sparsescan data fetch`` says where to
put the files.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from ._middlebury_table import MIDDLEBURY_THIRDSIZE_TSV
from .errors import DataError, SceneNotFoundError

DATA_DIR_ENV = "SPARSESCAN_DATA"
MIDDLEBURY_BASE_URL = "https://vision.middlebury.edu/stereo/data/"

#: The paper's six testbeds (Sec. V): Aloe, Art, Baby2, Dolls, Moebius and Rocks1 ("Rocks").
PAPER_TESTBEDS = ("middlebury/2006/Aloe", "middlebury/2005/Art", "middlebury/2006/Baby2",
                  "middlebury/2005/Dolls", "middlebury/2005/Moebius", "middlebury/2006/Rocks1")


@dataclass(frozen=True)
class RegistryFile:
    """One file an archive unpacks, with the checksum it must have."""

    name: str
    sha256: str
    size_bytes: int
    width: int | None
    height: int | None


@dataclass(frozen=True)
class RegistryScene:
    """A registered scene: where its archive lives and what it must unpack to."""

    name: str
    collection: str
    year: int | None
    scene: str
    url: str | None
    files: tuple[RegistryFile, ...]
    archive_sha256: str | None = None
    archive_size_bytes: int | None = None
    #: The folder under the data directory, when it is not ``collection/year/scene``.
    directory: str | None = None
    #: KITTI: which scene the frame makes ("range" or "camera"); None for Middlebury.
    view: str | None = None
    #: The scene's (H, W) when no file of it has that shape (a range image); else None.
    scene_shape: tuple[int, int] | None = None

    @property
    def relative_dir(self) -> Path:
        if self.directory is not None:
            return Path(self.directory)
        return Path(self.collection, str(self.year), self.scene)

    @property
    def downloadable(self) -> bool:
        return self.url is not None

    @property
    def disparity_file(self) -> str:
        return "disp1.png"

    @property
    def color_file(self) -> str:
        return "view1.png"

    @property
    def shape(self) -> tuple[int, int]:
        if self.scene_shape is not None:
            return self.scene_shape
        # An image file records both sides (the table gives width and height together).
        first = next(f for f in self.files if f.width is not None and f.height is not None)
        assert first.width is not None and first.height is not None
        return first.height, first.width

    def file(self, stem: str) -> RegistryFile:
        """The registered file whose path starts with ``stem`` (e.g. "velodyne/")."""
        return next(f for f in self.files if f.name.startswith(stem))

    def local_dir(self, data_dir: str | os.PathLike[str] | None = None) -> Path:
        return resolve_data_dir(data_dir) / self.relative_dir

    def archive_url(self, *, mirror: str | None = None) -> str:
        """The archive address, or the same path under ``mirror`` instead of the official site."""
        if self.url is None:
            raise DataError(
                f"{self.name} cannot be downloaded (its terms ask each user to register): put its files "
                f"{', '.join(f.name for f in self.files)} under <data dir>/{self.relative_dir.as_posix()}/"
            )
        if mirror is None:
            return self.url
        if not isinstance(mirror, str) or not mirror:
            raise ValueError(f"mirror must be a non-empty base URL string or None; got {mirror!r}")
        return mirror.rstrip("/") + "/" + self.url[len(MIDDLEBURY_BASE_URL):]


def _middlebury_url(year: int, scene: str) -> str:
    return f"{MIDDLEBURY_BASE_URL}scenes{year}/ThirdSize/zip-2views/{scene}-2views.zip"


def _load_registry() -> dict[str, RegistryScene]:
    lines = [line for line in MIDDLEBURY_THIRDSIZE_TSV.splitlines() if line]
    header = lines[0].split("\t")
    files: dict[tuple[int, str], list[RegistryFile]] = {}
    for line in lines[1:]:
        row = dict(zip(header, line.split("\t"), strict=True))
        key = (int(row["year"]), row["scene"])
        files.setdefault(key, []).append(RegistryFile(
            name=row["file"], sha256=row["sha256"], size_bytes=int(row["bytes"]),
            width=int(row["width"]), height=int(row["height"]),
        ))
    registry = {}
    for (year, scene), scene_files in sorted(files.items()):
        name = f"middlebury/{year}/{scene}"
        registry[name] = RegistryScene(
            name=name, collection="middlebury", year=year, scene=scene,
            url=_middlebury_url(year, scene), files=tuple(sorted(scene_files, key=lambda f: f.name)),
        )
    return registry


#: Where the KITTI object benchmark's training frames lie under the data directory.
KITTI_OBJECT_DIR = "kitti/object/training"
#: The KITTI object benchmark frame in the test data: (path under kitti/object/training, sha256,
#: bytes, width, height), from MANIFEST.tsv.
_KITTI_FRAME_FILES = (
    ("calib/000000.txt", "29b89ca9fa49b2cad778bf73910ff7210c7998badae39796cf29666081992d7f", 1616, None, None),
    ("image_2/000000.png", "bf103e7a67c33549053fd3faa22b4c079434acc967b24995da3bdc7f8ece8c65", 893783, 1224, 370),
    ("velodyne/000000.bin", "0e09c85e3f6078ecbdd1e706ee9624519f1bd29417437167a9ed7fbe6f54b4b1", 1846144, None, None),
)
#: The range image of that frame at the default layout (65 sweeps x the front 90 degrees at the
#: scan's own azimuth step), as measured by ``load_scene("kitti/000000/range")``.
_KITTI_RANGE_SHAPE = (65, 502)


def _kitti_entries() -> dict[str, RegistryScene]:
    files = tuple(RegistryFile(name=n, sha256=h, size_bytes=b, width=w, height=ht)
                  for n, h, b, w, ht in _KITTI_FRAME_FILES)
    entries = {}
    for view, shape in (("range", _KITTI_RANGE_SHAPE), ("camera", None)):
        name = f"kitti/000000/{view}"
        entries[name] = RegistryScene(name=name, collection="kitti", year=None, scene="000000", url=None, files=files,
                                      directory=KITTI_OBJECT_DIR, view=view, scene_shape=shape)
    return entries


REGISTRY: dict[str, RegistryScene] = {**_load_registry(), **_kitti_entries()}


def registry_names(*, collection: str | None = None) -> tuple[str, ...]:
    """Every registered scene name (``middlebury/<year>/<Scene>``, then ``kitti/<frame>/<view>``),
    or those of one ``collection`` ("middlebury", "kitti")."""
    return tuple(name for name, entry in REGISTRY.items() if collection is None or entry.collection == collection)


def lookup_scene(name: str) -> RegistryScene:
    """The registry entry for ``"middlebury/2006/Aloe"``, ``"2006/aloe"`` or a bare ``"Aloe"``
    (case-insensitive). Raises ``KeyError`` listing the known names when there is none."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a str; got {type(name).__name__}")
    wanted = name.strip().strip("/").lower()
    for key, entry in REGISTRY.items():
        aliases = (key.lower(),) if entry.year is None else (
            key.lower(), f"{entry.year}/{entry.scene}".lower(), entry.scene.lower())
        if wanted in aliases:
            return entry
    known = [e.scene if e.year is not None else e.name for e in REGISTRY.values()]
    raise KeyError(f"no registered scene named {name!r}; known: {', '.join(known)}")


def default_data_dir() -> Path:
    """The per-user data directory: ``$XDG_DATA_HOME/sparsescan`` or ``~/.local/share/sparsescan``."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base, "sparsescan")


def resolve_data_dir(data_dir: str | os.PathLike[str] | None = None) -> Path:
    """The data directory: ``data_dir`` if given, else ``$SPARSESCAN_DATA``, else the per-user default."""
    if data_dir is not None:
        if not isinstance(data_dir, (str, os.PathLike)):
            raise TypeError(f"data_dir must be a str, os.PathLike or None; got {type(data_dir).__name__}")
        return Path(data_dir).expanduser()
    from_env = os.environ.get(DATA_DIR_ENV)
    if from_env:
        return Path(from_env).expanduser()
    return default_data_dir()


def sha256_file(path: str | os.PathLike[str], *, chunk_bytes: int = 1 << 20) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(chunk_bytes), b""):
            digest.update(chunk)
    return digest.hexdigest()


@dataclass(frozen=True)
class SceneStatus:
    """What the data directory holds of one registered scene."""

    entry: RegistryScene
    directory: Path
    missing: tuple[str, ...]
    mismatched: tuple[str, ...]
    verified: bool

    @property
    def present(self) -> bool:
        return not self.missing

    @property
    def state(self) -> str:
        if self.missing:
            return "missing" if len(self.missing) == len(self.entry.files) else "incomplete"
        if self.mismatched:
            return "corrupt"
        return "ok" if self.verified else "present"


def scene_status(name: str, *, data_dir: str | os.PathLike[str] | None = None, verify: bool = False) -> SceneStatus:
    """Which of a scene's files are present, and (``verify=True``) whether their sha256 match.

    A file of another size than the registry's is a mismatch without being read (a sparse file
    of enormous apparent size costs nothing); only a file of the right size is hashed."""
    entry = lookup_scene(name)
    directory = entry.local_dir(data_dir)
    missing, mismatched = [], []
    for file in entry.files:
        path = directory / file.name
        if not path.is_file():
            missing.append(file.name)
        elif verify and (path.stat().st_size != file.size_bytes or sha256_file(path) != file.sha256):
            mismatched.append(file.name)
    return SceneStatus(entry=entry, directory=directory, missing=tuple(missing),
                       mismatched=tuple(mismatched), verified=verify)


def find_scene_file(name: str, *, data_dir: str | os.PathLike[str] | None = None) -> Path:
    """The disparity file of a registered scene (a KITTI frame's scan), or an error naming the
    directory searched."""
    entry = lookup_scene(name)
    path = entry.local_dir(data_dir) / (entry.disparity_file if entry.view is None else entry.file("velodyne/").name)
    if not path.is_file():
        if entry.view is not None:
            raise SceneNotFoundError(
                f"scene {entry.name} is not in the data directory {resolve_data_dir(data_dir)} (looked for "
                f"{path}); KITTI frames are not downloaded: put the object benchmark's files there or set "
                f"{DATA_DIR_ENV}"
            )
        raise SceneNotFoundError(
            f"scene {entry.name} is not in the data directory {resolve_data_dir(data_dir)} "
            f"(looked for {path}); run `sparsescan data fetch {entry.scene}` or set {DATA_DIR_ENV}"
        )
    return path
