"""The dataset version registry: its layout, the publisher lock, and listing and opening published versions.

Layout of a registry root::

    ROOT/registry.json                 marker (format wbdata.dataset_registry/1)
    ROOT/.lock                         held (flock) by the one process publishing
    ROOT/.staging/<name>-<version>-*/  versions being written (invisible; removed by the next publish)
    ROOT/<name>/<X.Y.Z>/               a published version = a LeRobot v3.0 dataset root, plus
        README.md                      its data card (wbdata/dataset/cards.py)
        wbdata_version.json            its version record: name, version, parent, content hash, file hashes, summary
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from wbdata import __version__
from wbdata.dataset.errors import IntegrityError, RegistryError, VersionNotFoundError
from wbdata.dataset.published import RECORD_FILE, RECORD_FORMATS, PublishedVersion
from wbdata.dataset.refs import NAME_RE, VERSION_RE, VersionRef, check_name
from wbdata.io import atomic_write_bytes
from wbdata.safefs import UnsafePathError, check_dir
from wbdata.workspace.lock import exclusive_lock

REGISTRY_FORMAT = "wbdata.dataset_registry/1"
MARKER_FILE = "registry.json"
STAGING_DIR = ".staging"
LOCK_FILE = ".lock"


def _marker(root: Path) -> Path:
    return root / MARKER_FILE


def check_registry(root: Path, *, create: bool) -> None:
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
def registry_lock(root: Path) -> Iterator[None]:
    """The registry's publisher lock (wbdata/workspace/lock.py): fail fast, never inherited, stale ones taken over;
    reentrant in the thread that holds it (``publisher_lock`` around ``publish``)."""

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
    check_registry(root, create=True)
    with registry_lock(root):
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
    check_registry(root, create=False)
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
    check_registry(root, create=False)
    version = PublishedVersion(ref, path, _read_record(path))
    _check_inside(root, version)
    version.verify() if verify else version.check()
    return version
