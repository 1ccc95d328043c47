"""The dataset version registry: atomic publish, immutable versions with parent and content hash, list/show/diff,
pinned opening for trainers, and (optionally) a push to the Hugging Face Hub.

Layout of a registry root::

    ROOT/registry.json                 marker (format wbdata.dataset_registry/1)
    ROOT/.lock                         held (flock) by the one process publishing
    ROOT/.staging/<name>-<version>-*/  versions being written (invisible; removed by the next publish)
    ROOT/<name>/<X.Y.Z>/               a published version = a LeRobot v3.0 dataset root, plus
        README.md                      its data card (wbdata/dataset/cards.py)
        wbdata_version.json            its version record: name, version, parent, content hash, file hashes, summary

Atomicity: a version is written completely inside ``.staging`` (data, metadata, card, record, every file fsynced),
made read-only, and becomes visible with one ``rename`` of its directory to ``ROOT/<name>/<X.Y.Z>``. A crash at any
point before the rename leaves only an invisible staging directory; published versions are never written again. A
rename onto an existing version fails, so a version cannot be published twice, even by two racing processes.

Content hash: sha256 over the sorted (path, sha256, size) of the dataset's files (everything but README.md and the
record). It depends only on the data and its lineage, not on the name, version, parent or time of publishing, so two
versions with equal hashes hold the same dataset.

Hub tags: a version is tagged ``data-X.Y.Z`` on the Hub. LeRobot parses any ref that reads as a version number (v3.0,
1.2.0, v1.2) as a *codebase* version and picks revisions by it; ``data-1.2.0`` is not a valid PEP 440 version, so
LeRobot never mistakes it for one. Trainers pin ``revision="data-X.Y.Z"``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import hashlib
import json
import os
import re
import stat
import signal
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

from wbdata import __version__
from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import (
    IntegrityError,
    RegistryError,
    VersionExistsError,
    VersionNotFoundError,
)
from wbdata.dataset.features import DEFAULT_FEATURES, FeatureSpec, load_feature_spec
from wbdata.dataset.lerobot import LINEAGE_PATH, LeRobotReader, LeRobotWriter
from wbdata.io import atomic_write_bytes, sha256_file
from wbdata.safefs import UnsafePathError, check_dir, clean_dir, ensure_dir, safe_rmtree

REGISTRY_FORMAT = "wbdata.dataset_registry/1"
#: 2: ``files`` lists every file of the version but the record itself (the card included) with its size, sha256
#: and mtime_ns; 1 (still readable): data files only (no card), sizes and hashes, no mtimes.
RECORD_FORMAT = "wbdata.dataset_version/2"
RECORD_FORMATS = ("wbdata.dataset_version/1", RECORD_FORMAT)
MARKER_FILE = "registry.json"
RECORD_FILE = "wbdata_version.json"
CARD_FILE = "README.md"
STAGING_DIR = ".staging"
LOCK_FILE = ".lock"
HUB_TAG_PREFIX = "data-"
#: Files of a version that are not part of its content hash (they describe the version, not the data). The card is
#: still hashed and checked (record format 2); the record cannot list itself.
UNHASHED = (CARD_FILE, RECORD_FILE)
#: Test hook: publishing kills its own process (SIGKILL) after this many completed files/steps (crash tests).
KILL_AFTER_ENV = "WBDATA_PUBLISH_KILL_AFTER_FILES"

NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")
VERSION_RE = re.compile(r"^(0|[1-9][0-9]*)\.(0|[1-9][0-9]*)\.(0|[1-9][0-9]*)$")


class _Latest:
    def __repr__(self) -> str:
        return "LATEST"


#: ``publish(parent=LATEST)`` (the default): the parent is the newest published version of the same name, if any.
LATEST: Any = _Latest()


# --------------------------------------------------------------------------------------------- references
@dataclass(frozen=True, order=True)
class VersionRef:
    """``NAME@X.Y.Z``."""

    name: str
    version: str

    @property
    def key(self) -> tuple[str, tuple[int, int, int]]:
        return self.name, version_tuple(self.version)

    def __str__(self) -> str:
        return f"{self.name}@{self.version}"

    @classmethod
    def parse(cls, text: str, default_name: str | None = None) -> "VersionRef":
        """Parse ``NAME@X.Y.Z`` (or ``X.Y.Z`` when ``default_name`` is given).

        Raises:
            RegistryError: malformed name or version.
        """
        name, sep, version = str(text).partition("@")
        if not sep:
            if default_name is None:
                raise RegistryError(f"'{text}': expected NAME@X.Y.Z (e.g. g1_walks@1.0.0)")
            name, version = default_name, text
        check_name(name)
        check_version(version)
        return cls(name, version)


def check_name(name: str) -> str:
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        raise RegistryError(
            f"dataset name {name!r}: use letters, digits, '_', '-', '.' (starting with a letter or "
            "digit, at most 100 characters)"
        )
    return name


def check_version(version: str) -> str:
    if not isinstance(version, str) or not VERSION_RE.fullmatch(version):
        raise RegistryError(
            f"version {version!r}: expected X.Y.Z (three non-negative integers, e.g. 1.2.0); "
            "no 'v' prefix (LeRobot reads v-prefixed refs as codebase versions)"
        )
    return version


def version_tuple(version: str) -> tuple[int, int, int]:
    major, minor, patch = check_version(version).split(".")
    return int(major), int(minor), int(patch)


def hub_tag(version: str) -> str:
    """The Hub tag of a data version: ``data-X.Y.Z`` (never parsed by LeRobot as a codebase version)."""
    return HUB_TAG_PREFIX + check_version(version)


# --------------------------------------------------------------------------------------------- published versions
@dataclass(frozen=True)
class PublishedVersion:
    """A published, immutable dataset version.

    Attributes:
        ref: NAME@X.Y.Z.
        path: its directory: a LeRobot v3.0 dataset root (``LeRobotDataset(repo_id, root=path)``).
        record: the version record (``wbdata_version.json``).
    """

    ref: VersionRef
    path: Path
    record: Mapping[str, Any]
    #: set by :func:`list_versions` when the cheap integrity check failed (the one-line reason), else None.
    problem: str | None = None

    @property
    def name(self) -> str:
        return self.ref.name

    @property
    def version(self) -> str:
        return self.ref.version

    @property
    def content_hash(self) -> str:
        return str(self.record["content_hash"])

    @property
    def parent(self) -> str | None:
        return self.record.get("parent")

    def reader(self) -> LeRobotReader:
        """Our pyarrow reader of the dataset."""
        return LeRobotReader(self.path)

    def check(self) -> None:
        """The cheap integrity check, run on every open (no file is read unless its mtime changed).

        Refuses (IntegrityError naming the file) a link or a non-regular file anywhere inside the version, a file
        missing or not in the record, and a size that differs. Record format 2 also stores each file's mtime_ns: a
        file whose mtime differs is hashed (a copied registry still opens, hashing what its copy re-stamped).
        Format-1 records (no mtimes, no card entry): sizes only; their hashes are checked by :meth:`verify`.
        """
        self._compare(full=False)

    def verify(self) -> None:
        """Recompute every file hash (the card's too); IntegrityError naming the first file that differs, is
        missing, extra or a link. Trainers call this (``open_version(ref, root, verify=True)``) before training."""
        self._compare(full=True)
        if _content_hash(self.record["files"]) != self.content_hash:
            raise IntegrityError(f"{self.ref}: the record's content hash does not match its file list")

    def _compare(self, *, full: bool) -> None:
        recorded = self.record["files"]
        actual = _scan_version(self.ref, self.path)
        if CARD_FILE not in recorded:  # format 1: the card was not recorded
            actual.pop(CARD_FILE, None)
        for rel in sorted(set(recorded) | set(actual)):
            if rel not in actual:
                raise IntegrityError(f"{self.ref}: file {rel} is missing ({self.path})")
            if rel not in recorded:
                raise IntegrityError(f"{self.ref}: file {rel} was added after publishing ({self.path})")
            st, entry = actual[rel], recorded[rel]
            if st.st_size != entry["bytes"]:
                raise IntegrityError(
                    f"{self.ref}: file {rel} was modified after publishing (size {st.st_size}, "
                    f"recorded {entry['bytes']}) ({self.path})"
                )
            stamped = entry.get("mtime_ns")
            if full or (stamped is not None and stamped != st.st_mtime_ns):
                if sha256_file(self.path / rel) != entry["sha256"]:
                    raise IntegrityError(
                        f"{self.ref}: file {rel} was modified after publishing (sha256 differs) ({self.path})"
                    )

    def summary_line(self) -> dict[str, Any]:
        r = self.record
        return {
            "name": self.name,
            "version": self.version,
            "path": str(self.path),
            "episodes": r["episodes"],
            "frames": r["frames"],
            "content_hash": self.content_hash,
            "problem": self.problem,
        }


def _scan_version(ref: VersionRef, directory: Path) -> dict[str, os.stat_result]:
    """relpath -> lstat of every file of a version directory but its record, never following a link.

    Raises:
        IntegrityError: the directory, or anything inside it, is a link or neither a file nor a directory.
    """

    def refuse(path: Path, what: str) -> IntegrityError:
        return IntegrityError(
            f"{ref}: {path.relative_to(directory).as_posix() or '.'} is {what}; a published "
            f"version holds only regular files and directories ({directory})"
        )

    if directory.is_symlink():
        raise refuse(directory, "a symbolic link")
    out: dict[str, os.stat_result] = {}
    pending = [directory]
    while pending:
        current = pending.pop()
        with os.scandir(current) as entries:
            for entry in entries:
                path = Path(entry.path)
                st = entry.stat(follow_symlinks=False)
                if stat.S_ISLNK(st.st_mode):
                    raise refuse(path, f"a symbolic link (to {os.readlink(path)})")
                if stat.S_ISDIR(st.st_mode):
                    pending.append(path)
                elif stat.S_ISREG(st.st_mode):
                    rel = path.relative_to(directory).as_posix()
                    if rel != RECORD_FILE:
                        out[rel] = st
                else:
                    raise refuse(path, "not a regular file")
    return dict(sorted(out.items()))


def _dataset_files(directory: Path) -> dict[str, dict[str, Any]]:
    """relpath -> {"bytes"} of the hashed files (sha256 filled in by :func:`_hash_files`)."""
    out = {}
    for path in sorted(directory.rglob("*")):
        if path.is_file():
            rel = path.relative_to(directory).as_posix()
            if rel not in UNHASHED:
                out[rel] = {"bytes": path.stat().st_size}
    return out


def _hash_files(directory: Path) -> dict[str, dict[str, Any]]:
    files = _dataset_files(directory)
    for rel, entry in files.items():
        entry["sha256"] = sha256_file(directory / rel)
    return files


def _data_files(files: Mapping[str, Any]) -> dict[str, Any]:
    """The entries of a record's ``files`` that make up the content (everything but the card)."""
    return {rel: entry for rel, entry in files.items() if rel not in UNHASHED}


def _content_hash(files: Mapping[str, Mapping[str, Any]]) -> str:
    files = _data_files(files)
    listing = [[rel, files[rel]["sha256"], files[rel]["bytes"]] for rel in sorted(files)]
    return hashlib.sha256(json.dumps(listing, separators=(",", ":")).encode()).hexdigest()


def content_hash_of(directory: str | Path) -> str:
    """The content hash of a dataset directory (see the module docstring)."""
    return _content_hash(_hash_files(Path(directory)))


# --------------------------------------------------------------------------------------------- registry access
def _marker(root: Path) -> Path:
    return root / MARKER_FILE


def _check_registry(root: Path, *, create: bool) -> None:
    marker = _marker(root)
    if marker.is_file():
        try:
            data = json.loads(marker.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise RegistryError(f"{marker}: unreadable registry marker: {exc}") from None
        if data.get("format") != REGISTRY_FORMAT:
            raise RegistryError(f"{marker}: unsupported registry format {data.get('format')!r}")
        return
    if not create:
        raise RegistryError(f"{root} is not a dataset registry (no {MARKER_FILE}; publish a version into it first)")
    if root.exists() and any(p.name not in (LOCK_FILE, STAGING_DIR) for p in root.iterdir()):
        raise RegistryError(f"{root} is a non-empty directory that is not a dataset registry")
    root.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(marker, json.dumps({"format": REGISTRY_FORMAT, "wbdata_version": __version__}).encode())


@contextlib.contextmanager
def _publisher_lock(root: Path) -> Iterator[None]:
    """The registry's publisher lock (wbdata/workspace/lock.py): fail fast, never inherited, stale ones taken over;
    reentrant in the thread that holds it (``publisher_lock`` around ``publish``)."""
    from wbdata.workspace.lock import exclusive_lock

    def busy(holder: str) -> RegistryError:
        return RegistryError(f"{root} is in use by another publisher{holder} (try again when it has finished)")

    with exclusive_lock(root / LOCK_FILE, busy, reentrant=True):
        yield


@contextlib.contextmanager
def publisher_lock(root: str | Path) -> Iterator[Path]:
    """Hold ``root``'s publisher lock for a whole publish, planning included (creates the registry if needed).

    Take it before any expensive work (hashing inputs): a second publisher then fails at once. ``publish`` inside
    the block reuses it. Yields the absolute root. RegistryError if ``root`` is not a registry or is in use.
    """
    root = Path(root).absolute()
    _check_registry(root, create=True)
    with _publisher_lock(root):
        yield root


def _read_record(path: Path) -> dict[str, Any]:
    try:
        record = json.loads((path / RECORD_FILE).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise RegistryError(f"{path / RECORD_FILE}: unreadable version record: {exc}") from None
    if record.get("format") not in RECORD_FORMATS:
        raise RegistryError(f"{path / RECORD_FILE}: unsupported record format {record.get('format')!r}")
    return record


def list_versions(root: str | Path, name: str | None = None) -> list[PublishedVersion]:
    """Published versions under ``root`` (all names, or one), sorted by name then version number."""
    root = Path(root)
    if not root.exists():
        return []
    _check_registry(root, create=False)
    out = []
    names = (
        [check_name(name)]
        if name is not None
        else sorted(p.name for p in root.iterdir() if p.is_dir() and NAME_RE.fullmatch(p.name))
    )
    for n in names:
        base = root / n
        if not base.is_dir():
            continue
        for vdir in base.iterdir():
            if vdir.is_dir() and VERSION_RE.fullmatch(vdir.name) and (vdir / RECORD_FILE).is_file():
                version = PublishedVersion(VersionRef(n, vdir.name), vdir, _read_record(vdir))
                out.append(dataclasses.replace(version, problem=_problem(root, version)))
    return sorted(out, key=lambda v: v.ref.key)


def _problem(root: Path, version: PublishedVersion) -> str | None:
    """The cheap integrity check's one-line reason (None when it passes)."""
    try:
        _check_inside(root, version)
        version.check()
    except (IntegrityError, OSError) as exc:
        return str(exc)
    return None


def _check_inside(root: Path, version: PublishedVersion) -> None:
    """The version directory is reached from ``root`` without a link (ROOT/NAME or ROOT/NAME/X.Y.Z)."""
    try:
        check_dir(version.path, root)
    except UnsafePathError as exc:
        raise IntegrityError(f"{version.ref}: {exc}") from None


def latest_version(root: str | Path, name: str) -> PublishedVersion | None:
    """The newest published version of ``name`` (None if none); IntegrityError if it fails the cheap check."""
    versions = list_versions(root, name)
    if versions and versions[-1].problem:
        raise IntegrityError(versions[-1].problem)
    return versions[-1] if versions else None


def open_version(ref: str | VersionRef, root: str | Path, *, verify: bool = False) -> PublishedVersion:
    """A pinned published version, for trainers: ``open_version("g1_walks@1.2.0", root).path`` is the LeRobot root.

    Args:
        ref: ``NAME@X.Y.Z`` (an exact version; there is no "latest" for a trainer).
        verify: recompute every file hash against the record (trainers: before training). Without it, the cheap
            check of :meth:`PublishedVersion.check` (links, extra/missing files, sizes, mtimes) runs.

    Raises:
        VersionNotFoundError: no such version (the message lists the published ones of that name).
        IntegrityError: the version was modified after publishing (names the file).
    """
    ref = ref if isinstance(ref, VersionRef) else VersionRef.parse(ref)
    root = Path(root)
    path = root / ref.name / ref.version
    if not (path / RECORD_FILE).is_file():
        known = [v.version for v in list_versions(root, ref.name)] if root.exists() else []
        raise VersionNotFoundError(
            f"no version {ref} in {root} (published {ref.name} versions: {', '.join(known) or 'none'})"
        )
    _check_registry(root, create=False)
    version = PublishedVersion(ref, path, _read_record(path))
    _check_inside(root, version)
    version.verify() if verify else version.check()
    return version


# --------------------------------------------------------------------------------------------- publish
class _KillSwitch:
    """The crash-test hook: counts completed files/steps and SIGKILLs the process at the N-th (``$KILL_AFTER_ENV``)."""

    def __init__(self) -> None:
        value = os.environ.get(KILL_AFTER_ENV)
        self.after = int(value) if value else None
        self.count = 0

    def __call__(self, _path: Any = None) -> None:
        self.count += 1
        if self.after is not None and self.count >= self.after:
            os.kill(os.getpid(), signal.SIGKILL)


def code_version() -> dict[str, Any]:
    """wbdata's version, plus the git commit (and whether the tree had local changes) when run from a checkout."""
    out: dict[str, Any] = {"wbdata": __version__}
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
        )
        if commit.returncode == 0:
            out["git_commit"] = commit.stdout.strip()
            status = subprocess.run(
                ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                timeout=10,
            )
            out["git_dirty"] = bool(status.stdout.strip()) if status.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def _resolve_parent(root: Path, ref: VersionRef, parent: Any) -> str | None:
    if parent is LATEST:
        latest = latest_version(root, ref.name)
        parent_ref = latest.ref if latest else None
    elif parent is None or parent == "":
        return None
    else:
        parent_ref = parent if isinstance(parent, VersionRef) else VersionRef.parse(str(parent), default_name=ref.name)
        open_version(parent_ref, root)  # must exist
    if parent_ref is None:
        return None
    if parent_ref.name == ref.name and version_tuple(ref.version) <= version_tuple(parent_ref.version):
        raise RegistryError(f"{ref}: a version must be newer than its parent {parent_ref}")
    return str(parent_ref)


def _clean_staging(root: Path) -> None:
    """Empty ``ROOT/.staging`` (leftovers of crashed publishes), never following a link out of ``root``."""
    try:
        clean_dir(root / STAGING_DIR, root)
    except UnsafePathError as exc:
        raise RegistryError(str(exc)) from None


def _ensure_dir(path: Path, root: Path) -> Path:
    try:
        return ensure_dir(path, root)
    except UnsafePathError as exc:
        raise RegistryError(str(exc)) from None


def _stamp_files(directory: Path, files: dict[str, dict[str, Any]]) -> None:
    """Add each file's ``mtime_ns`` (and check its size) for the cheap check on open."""
    for rel, entry in files.items():
        st = os.lstat(directory / rel)
        if st.st_size != entry["bytes"]:
            raise RegistryError(f"{directory / rel}: changed while publishing")
        entry["mtime_ns"] = st.st_mtime_ns


def _fsync_tree(directory: Path) -> None:
    for path in sorted(directory.rglob("*"), reverse=True):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _freeze(directory: Path) -> None:
    """Make every file read-only (directories stay writable, so the version can still be deleted on purpose)."""
    for path in directory.rglob("*"):
        if path.is_file():
            path.chmod(0o444)


def publish(
    name: str,
    version: str,
    episodes: Iterable[EpisodeInput],
    root: str | Path,
    *,
    parent: Any = LATEST,
    profiles: Sequence[str] | None = None,
    target_profile: str | None = None,
    spec: FeatureSpec | None = None,
    description: str = "",
    known_issues: Sequence[str] = (),
    card_template: str | Path | None = None,
    cards_dir: str | Path | None = None,
    dataset_lineage: Mapping[str, Any] | None = None,
) -> PublishedVersion:
    """Write ``episodes`` as the new immutable version ``name@version`` of the registry at ``root``, atomically.

    Args:
        name, version: the version to create (``X.Y.Z``).
        episodes: the episodes, consumed lazily (one in memory at a time).
        root: registry root (created on first publish).
        parent: the version this one derives from: ``LATEST`` (default: the newest of ``name``, if any), a
            ``NAME@X.Y.Z`` / ``X.Y.Z`` reference, or None (a first version). A parent of the same name must be older.
        profiles: controller profiles whose masks the dataset records (None = those of the first episode).
        target_profile: the profile whose residual derivation ``action.uwbc`` carries (None = the first profile by
            name); every profile's own residuals are published too (see :class:`LeRobotWriter`).
        spec: feature spec (default: the packaged ``schemas/dataset/lerobot_g1.yaml``).
        description: free text for the data card.
        known_issues: extra lines for the card's known issues.
        card_template: the card template (default: ``data_cards/TEMPLATE.md``).
        cards_dir: also write the card there as ``NAME@X.Y.Z.md`` (e.g. the repository's ``data_cards/``).
        dataset_lineage: JSON-able dataset-level provenance (configs, selection) for meta/lineage.json.

    Raises:
        VersionExistsError: the version exists (published versions are immutable).
        VersionNotFoundError: an explicit parent does not exist.
        RegistryError: bad name/version, the registry is locked or is not one.
        DatasetError: an episode cannot be written (nothing becomes visible).
    """
    from wbdata.dataset.cards import render_card

    ref = VersionRef(check_name(name), check_version(version))
    root = Path(root).absolute()
    spec = spec or load_feature_spec()
    _check_registry(root, create=True)
    kill = _KillSwitch()
    with _publisher_lock(root):
        final = root / ref.name / ref.version
        if final.exists():
            raise VersionExistsError(
                f"{ref} is published already ({final}); published versions are immutable: publish a new version number"
            )
        parent_ref = _resolve_parent(root, ref, parent)
        _clean_staging(root)
        staging = Path(tempfile.mkdtemp(prefix=f"{ref.name}-{ref.version}-", dir=_ensure_dir(root / STAGING_DIR, root)))
        try:
            lineage = {"code_version": code_version(), **dict(dataset_lineage or {})}
            with LeRobotWriter(
                staging, spec, profiles=profiles, target_profile=target_profile, dataset_lineage=lineage, on_file=kill
            ) as writer:
                for episode in episodes:
                    writer.add(episode)
            summary = writer.summary
            files = _hash_files(staging)
            summary_dict = summary.as_dict()
            summary_dict.pop("stats")
            record = {
                "format": RECORD_FORMAT,
                "name": ref.name,
                "version": ref.version,
                "ref": str(ref),
                "parent": parent_ref,
                "content_hash": _content_hash(files),
                "hub_tag": hub_tag(ref.version),
                "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                "wbdata_version": __version__,
                "episodes": summary.episodes,
                "frames": summary.frames,
                "fps": summary.fps,
                "duration_s": summary.duration_s,
                "description": description,
                "feature_spec": {"name": spec.name, "content_hash": spec.content_hash},
                "files": files,
                "summary": summary_dict,
            }
            card = render_card(
                record, summary, LeRobotReader(staging), template=card_template, known_issues=known_issues
            )
            (staging / CARD_FILE).write_text(card, encoding="utf-8")
            files[CARD_FILE] = {
                "bytes": (staging / CARD_FILE).stat().st_size,
                "sha256": sha256_file(staging / CARD_FILE),
            }
            _stamp_files(staging, files)
            kill()
            (staging / RECORD_FILE).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8")
            kill()
            _freeze(staging)
            _fsync_tree(staging)
            _ensure_dir(final.parent, root)
            try:
                os.rename(staging, final)
            except OSError as exc:
                raise VersionExistsError(f"{ref} appeared while publishing ({exc}); nothing was changed") from None
            for d in (final.parent, root):
                fd = os.open(d, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
            kill()
        finally:
            with contextlib.suppress(OSError, UnsafePathError):
                safe_rmtree(staging, root)
    if cards_dir is not None:
        atomic_write_bytes(Path(cards_dir) / f"{ref}.md", card.encode("utf-8"))
    return PublishedVersion(ref, final, record)


# --------------------------------------------------------------------------------------------- diff
def _lineage_episodes(version: PublishedVersion) -> dict[str, dict[str, Any]]:
    data = json.loads((version.path / LINEAGE_PATH).read_text())
    return {e["episode_id"]: e for e in data["episodes"]}


def diff_versions(a: str | VersionRef, b: str | VersionRef, root: str | Path) -> dict[str, Any]:
    """What changed from version ``a`` to ``b``: counts, features, tasks, episodes (by episode_id and per-episode
    content hash), stats means, files and dataset-level lineage. JSON-able."""
    va, vb = open_version(a, root), open_version(b, root)
    ra, rb = va.reader(), vb.reader()
    fa, fb = ra.features, rb.features
    changed_features = {}
    for key in sorted(set(fa) & set(fb)):
        if fa[key] != fb[key]:
            changed_features[key] = {
                "a": {k: fa[key].get(k) for k in ("dtype", "shape", "names")},
                "b": {k: fb[key].get(k) for k in ("dtype", "shape", "names")},
            }
    ea, eb = _lineage_episodes(va), _lineage_episodes(vb)
    common = sorted(set(ea) & set(eb))
    stats = {}
    for key in sorted(set(fa) & set(fb)):
        if key in DEFAULT_FEATURES or fa[key].get("shape") != fb[key].get("shape"):
            continue
        ma, mb = ra.stats.get(key, {}).get("mean"), rb.stats.get(key, {}).get("mean")
        if ma is not None and mb is not None:
            delta = max(abs(x - y) for x, y in zip(ma, mb))
            if delta > 0:
                stats[key] = {"max_abs_mean_change": delta}
    files_a, files_b = _data_files(va.record["files"]), _data_files(vb.record["files"])
    lin_a = json.loads((va.path / LINEAGE_PATH).read_text())["dataset"]
    lin_b = json.loads((vb.path / LINEAGE_PATH).read_text())["dataset"]
    return {
        "a": str(va.ref),
        "b": str(vb.ref),
        "content_hash": {"a": va.content_hash, "b": vb.content_hash},
        "same_content": va.content_hash == vb.content_hash,
        "b_parent": vb.parent,
        "counts": {k: {"a": va.record[k], "b": vb.record[k]} for k in ("episodes", "frames")}
        | {"tasks": {"a": len(ra.tasks), "b": len(rb.tasks)}},
        "info": {
            k: {"a": ra.info.get(k), "b": rb.info.get(k)}
            for k in ("codebase_version", "fps", "robot_type")
            if ra.info.get(k) != rb.info.get(k)
        },
        "features": {
            "added": sorted(set(fb) - set(fa)),
            "removed": sorted(set(fa) - set(fb)),
            "changed": changed_features,
        },
        "tasks": {"added": sorted(set(rb.tasks) - set(ra.tasks)), "removed": sorted(set(ra.tasks) - set(rb.tasks))},
        "episodes": {
            "added": sorted(set(eb) - set(ea)),
            "removed": sorted(set(ea) - set(eb)),
            "changed": [
                i
                for i in common
                if ea[i]["content_sha256"] != eb[i]["content_sha256"] or ea[i]["task"] != eb[i]["task"]
            ],
            "unchanged": sum(
                ea[i]["content_sha256"] == eb[i]["content_sha256"] and ea[i]["task"] == eb[i]["task"] for i in common
            ),
        },
        "stats": stats,
        "files": {
            "added": sorted(set(files_b) - set(files_a)),
            "removed": sorted(set(files_a) - set(files_b)),
            "changed": sorted(k for k in set(files_a) & set(files_b) if files_a[k]["sha256"] != files_b[k]["sha256"]),
        },
        "lineage": {
            k: {"a": lin_a.get(k), "b": lin_b.get(k)}
            for k in sorted(set(lin_a) | set(lin_b))
            if lin_a.get(k) != lin_b.get(k)
        },
    }


# --------------------------------------------------------------------------------------------- hub
def push_to_hub(
    ref: str | VersionRef, root: str | Path, repo_id: str, *, private: bool | None = None, token: str | None = None
) -> dict[str, Any]:
    """Upload a published version to the Hugging Face Hub dataset repo ``repo_id`` and tag it ``data-X.Y.Z``.

    The commit also moves the ``v3.0`` tag (as ``LeRobotDataset.push_to_hub`` does), so a plain
    ``LeRobotDataset(repo_id)`` resolves; trainers should pin ``revision="data-X.Y.Z"``. Needs ``huggingface_hub``
    (optional dependency) and network access; never called by the tests.

    Raises:
        RegistryError: huggingface_hub is not installed, or the tag exists on the Hub already.
    """
    try:
        from huggingface_hub import HfApi
        from huggingface_hub.utils import RevisionNotFoundError
    except ImportError:
        raise RegistryError("pushing needs huggingface_hub: pip install huggingface_hub") from None
    version = open_version(ref, root, verify=True)
    api = HfApi(token=token)
    tag = hub_tag(version.version)
    try:
        api.create_repo(repo_id=repo_id, repo_type="dataset", private=private, exist_ok=True)
        refs = api.list_repo_refs(repo_id, repo_type="dataset")
        if any(t.name == tag for t in refs.tags):
            raise RegistryError(f"{repo_id} already has tag {tag}: Hub tags of published versions are immutable")
        commit = api.upload_folder(
            repo_id=repo_id,
            repo_type="dataset",
            folder_path=str(version.path),
            commit_message=f"{version.ref} (content {version.content_hash[:12]})",
        )
        api.create_tag(repo_id, tag=tag, revision=commit.oid, repo_type="dataset")
        with contextlib.suppress(RevisionNotFoundError):
            api.delete_tag(repo_id, tag="v3.0", repo_type="dataset")
        api.create_tag(repo_id, tag="v3.0", revision=commit.oid, repo_type="dataset")
    except (OSError, ValueError) as exc:  # HTTP errors of huggingface_hub are OSErrors
        raise RegistryError(f"pushing {version.ref} to {repo_id} failed: {exc}") from None
    return {"repo_id": repo_id, "tag": tag, "commit": commit.oid, "ref": str(version.ref)}
