"""Publishing a dataset version: atomic, immutable, with its parent, content hash, card and record.

Atomicity: a version is written completely inside ``.staging`` (data, metadata, card, record, every file fsynced),
made read-only, and becomes visible with one ``rename`` of its directory to ``ROOT/<name>/<X.Y.Z>``. A crash at any
point before the rename leaves only an invisible staging directory; published versions are never written again. A
rename onto an existing version fails, so a version cannot be published twice, even by two racing processes.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import signal
import subprocess
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from wbdata import __version__
from wbdata.dataset.cards import render_card
from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import RegistryError, VersionExistsError
from wbdata.dataset.feature_spec import FeatureSpec, load_feature_spec
from wbdata.dataset.published import (
    CARD_FILE,
    RECORD_FILE,
    RECORD_FORMAT,
    PublishedVersion,
    files_content_hash,
    hash_files,
)
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.refs import LATEST, VersionRef, check_name, check_version, hub_tag, version_tuple
from wbdata.dataset.registry import STAGING_DIR, check_registry, latest_version, open_version, registry_lock
from wbdata.dataset.writer import LeRobotWriter
from wbdata.io import atomic_write_bytes, sha256_file
from wbdata.safefs import UnsafePathError, clean_dir, ensure_dir, safe_rmtree

#: Test hook: publishing kills its own process (SIGKILL) after this many completed files/steps (crash tests).
KILL_AFTER_ENV = "WBDATA_PUBLISH_KILL_AFTER_FILES"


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
    dataset_lineage: Mapping[str, Any] | Callable[[], Mapping[str, Any]] | None = None,
    action_profile: str | None = None,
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
        dataset_lineage: JSON-able dataset-level provenance (configs, selection) for meta/lineage.json, or a
            function returning it, called once every episode is written (a selection streamed while it is made:
            what it skipped is known only at the end).
        action_profile: LeRobot's ``action`` carries only this controller's consumed UWBC slots (after the
            manipulation stream; None = all 56); it is also the target profile.

    Raises:
        VersionExistsError: the version exists (published versions are immutable).
        VersionNotFoundError: an explicit parent does not exist.
        RegistryError: bad name/version, the registry is locked or is not one.
        DatasetError: an episode cannot be written (nothing becomes visible).
    """
    ref = VersionRef(check_name(name), check_version(version))
    root = Path(root).absolute()
    spec = spec or load_feature_spec()
    check_registry(root, create=True)
    kill = _KillSwitch()
    with registry_lock(root):
        final = root / ref.name / ref.version
        if final.exists():
            raise VersionExistsError(
                f"{ref} is published already ({final}); published versions are immutable: publish a new version number"
            )
        parent_ref = _resolve_parent(root, ref, parent)
        _clean_staging(root)
        staging = Path(tempfile.mkdtemp(prefix=f"{ref.name}-{ref.version}-", dir=_ensure_dir(root / STAGING_DIR, root)))
        try:
            given = {} if callable(dataset_lineage) else dict(dataset_lineage or {})
            lineage = {"code_version": code_version(), **given}
            with LeRobotWriter(
                staging,
                spec,
                profiles=profiles,
                target_profile=target_profile,
                action_profile=action_profile,
                dataset_lineage=lineage,
                on_file=kill,
            ) as writer:
                for episode in episodes:
                    writer.add(episode)
                if callable(dataset_lineage):
                    writer.dataset_lineage = {"code_version": lineage["code_version"], **dict(dataset_lineage())}
            summary = writer.summary
            files = hash_files(staging)
            summary_dict = summary.as_dict()
            summary_dict.pop("stats")
            record = {
                "format": RECORD_FORMAT,
                "name": ref.name,
                "version": ref.version,
                "ref": str(ref),
                "parent": parent_ref,
                "content_hash": files_content_hash(files),
                "hub_tag": hub_tag(ref.version),
                "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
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
