"""A published, immutable dataset version and its integrity: the recorded file list, the cheap check on every open,
the full hash verification, and the content hash.

Content hash: sha256 over the sorted (path, sha256, size) of the dataset's files (everything but README.md and the
record). It depends only on the data and its lineage, not on the name, version, parent or time of publishing, so two
versions with equal hashes hold the same dataset.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbdata.dataset.errors import IntegrityError
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.refs import VersionRef
from wbdata.io import sha256_file

#: 2: ``files`` lists every file of the version but the record itself (the card included) with its size, sha256
#: and mtime_ns; 1 (still readable): data files only (no card), sizes and hashes, no mtimes.
RECORD_FORMAT = "wbdata.dataset_version/2"
RECORD_FORMATS = ("wbdata.dataset_version/1", RECORD_FORMAT)
RECORD_FILE = "wbdata_version.json"
CARD_FILE = "README.md"
#: Files of a version that are not part of its content hash (they describe the version, not the data). The card is
#: still hashed and checked (record format 2); the record cannot list itself.
UNHASHED = (CARD_FILE, RECORD_FILE)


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
        if files_content_hash(self.record["files"]) != self.content_hash:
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
    """relpath -> {"bytes"} of the hashed files (sha256 filled in by :func:`hash_files`)."""
    out = {}
    for path in sorted(directory.rglob("*")):
        if path.is_file():
            rel = path.relative_to(directory).as_posix()
            if rel not in UNHASHED:
                out[rel] = {"bytes": path.stat().st_size}
    return out


def hash_files(directory: Path) -> dict[str, dict[str, Any]]:
    files = _dataset_files(directory)
    for rel, entry in files.items():
        entry["sha256"] = sha256_file(directory / rel)
    return files


def data_files(files: Mapping[str, Any]) -> dict[str, Any]:
    """The entries of a record's ``files`` that make up the content (everything but the card)."""
    return {rel: entry for rel, entry in files.items() if rel not in UNHASHED}


def files_content_hash(files: Mapping[str, Mapping[str, Any]]) -> str:
    files = data_files(files)
    listing = [[rel, files[rel]["sha256"], files[rel]["bytes"]] for rel in sorted(files)]
    return hashlib.sha256(json.dumps(listing, separators=(",", ":")).encode()).hexdigest()


def content_hash_of(directory: str | Path) -> str:
    """The content hash of a dataset directory (see the module docstring)."""
    return files_content_hash(hash_files(Path(directory)))
