"""Workspace layout and locking.

```
WS/
  workspace.json          marker: format version, created, wbdata version
  catalog.sqlite          the catalog (wbdata/workspace/catalog.py)
  artifacts/<stage>/<key[:2]>/<key>/    one immutable artifact per directory (content-addressed)
  artifacts/.staging/     temporary directories of artifacts being written (renamed into place when complete)
  .lock                   held (flock) by the process that writes the catalog (wbdata/workspace/lock.py)
```
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

from wbdata import __version__
from wbdata.errors import WorkspaceError
from wbdata.io import atomic_write_bytes
from wbdata.safefs import UnsafePathError, check_inside, clean_dir
from wbdata.workspace.catalog import CaptureRow, Catalog
from wbdata.workspace.lock import exclusive_lock

if TYPE_CHECKING:
    from wbdata.motion import HumanMotion, RobotMotion

WORKSPACE_FORMAT = "wbdata.workspace/1"
LOCK_FILE = ".lock"
#: What ``init`` itself creates before the marker: a directory holding only these is an unfinished init (resumed).
INIT_ENTRIES = frozenset(
    {LOCK_FILE, "artifacts", "catalog.sqlite", "catalog.sqlite-journal", "catalog.sqlite-wal", "catalog.sqlite-shm"}
)


class Workspace:
    """A wbdata workspace directory."""

    def __init__(self, root: str | Path):
        self.root = Path(root).absolute()

    # ---- layout -------------------------------------------------------------------------------------------
    @property
    def marker_path(self) -> Path:
        return self.root / "workspace.json"

    @property
    def catalog_path(self) -> Path:
        return self.root / "catalog.sqlite"

    @property
    def artifacts_dir(self) -> Path:
        return self.root / "artifacts"

    @property
    def staging_dir(self) -> Path:
        return self.artifacts_dir / ".staging"

    def artifact_dir(self, stage: str, key: str) -> Path:
        """Final directory of the artifact ``key`` of ``stage``."""
        return self.artifacts_dir / stage / key[:2] / key

    def relpath(self, path: Path) -> str:
        return path.relative_to(self.root).as_posix()

    def resolve(self, relpath: str) -> Path:
        """The real path of a workspace-relative path read from the catalog (every catalog path goes through here).

        Refuses (WorkspaceError naming the path) an absolute path, a '..' component, and a path whose real location
        (links followed, ``os.path.realpath``) is outside the workspace: a catalog row or a symlinked artifact file
        can never make wbdata read from elsewhere.
        """
        rel = str(relpath)
        pure = PurePosixPath(rel)
        if not rel or pure.is_absolute() or Path(rel).is_absolute() or ".." in pure.parts or "\x00" in rel:
            raise WorkspaceError(
                f"path '{relpath}' escapes the workspace {self.root} (catalog paths are relative, without '..')"
            )
        try:
            return check_inside(self.root / rel, self.root)
        except UnsafePathError:
            path = Path(os.path.realpath(self.root / rel))
            raise WorkspaceError(
                f"path '{relpath}' escapes the workspace {self.root} (it resolves to {path})"
            ) from None

    # ---- lifecycle ----------------------------------------------------------------------------------------
    @classmethod
    def init(cls, root: str | Path) -> Workspace:
        """Create (or open, if it already is one) a workspace at ``root``.

        Creation runs under the writer lock, so a concurrent creator gets "in use"; a directory holding only what
        an interrupted ``init`` leaves (``INIT_ENTRIES``, no marker yet) is finished, anything else is refused.
        """
        ws = cls(root)
        if ws.root.exists() and not ws.root.is_dir():
            raise WorkspaceError(f"{ws.root} exists and is not a directory")
        if ws.marker_path.exists():
            ws.check()
            return ws
        ws._refuse_foreign_content()
        ws.root.mkdir(parents=True, exist_ok=True)
        with exclusive_lock(ws.lock_path, ws._busy, reentrant=True):
            if ws.marker_path.exists():  # a concurrent init finished first
                ws.check()
                return ws
            ws._refuse_foreign_content()
            ws.artifacts_dir.mkdir(exist_ok=True)
            Catalog(ws.catalog_path).close()
            marker = {"format": WORKSPACE_FORMAT, "created": time.time(), "wbdata_version": __version__}
            atomic_write_bytes(ws.marker_path, json.dumps(marker, indent=2).encode())
        return ws

    def _refuse_foreign_content(self) -> None:
        """WorkspaceError unless ``root`` is missing, empty, or holds only what an unfinished ``init`` leaves."""
        if not self.root.is_dir():
            return
        foreign = [p.name for p in self.root.iterdir() if p.name not in INIT_ENTRIES and not self._is_marker_temp(p)]
        if self.artifacts_dir.is_dir():
            foreign += [f"artifacts/{p.name}" for p in self.artifacts_dir.iterdir() if p.name != ".staging"]
        if foreign:
            raise WorkspaceError(f"{self.root} is a non-empty directory that is not a wbdata workspace")

    def _is_marker_temp(self, path: Path) -> bool:
        """The temporary file a concurrent ``init`` writes the marker through (``wbdata.io.atomic_path``) just
        before renaming it into place: part of an unfinished ``init``, not foreign content."""
        return path.name.startswith(f".{self.marker_path.name}.") and path.name.endswith(".tmp")

    @property
    def lock_path(self) -> Path:
        return self.root / LOCK_FILE

    def _busy(self, holder: str) -> WorkspaceError:
        return WorkspaceError(f"{self.root} is in use by another wbdata process{holder}")

    @classmethod
    def open(cls, root: str | Path) -> Workspace:
        """Open an existing workspace; WorkspaceError if ``root`` is not one."""
        ws = cls(root)
        ws.check()
        return ws

    def check(self) -> None:
        if not self.marker_path.is_file():
            raise WorkspaceError(f"{self.root} is not a wbdata workspace (run `wbdata init --ws {self.root}`)")
        try:
            marker = json.loads(self.marker_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise WorkspaceError(f"{self.marker_path}: unreadable workspace marker: {exc}") from None
        if marker.get("format") != WORKSPACE_FORMAT:
            raise WorkspaceError(f"{self.marker_path}: unsupported workspace format {marker.get('format')!r}")

    def catalog(self) -> Catalog:
        return Catalog(self.catalog_path)

    # ---- reading ------------------------------------------------------------------------------------------
    def capture(self, capture_id: str) -> CaptureRow:
        """The capture whose id is or starts with ``capture_id``.

        Raises:
            WorkspaceError: no such capture. AmbiguousCaptureIdError: several captures start with it.
        """
        with self.catalog() as catalog:
            row = catalog.find_capture(capture_id)
        if row is None:
            raise WorkspaceError(f"no capture '{capture_id}' in {self.root}")
        return row

    def load_segment(self, capture_id: str, index: int) -> HumanMotion | RobotMotion:
        """Segment ``index`` of capture ``capture_id`` (an id or a unique prefix) as ingested: a HumanMotion for a
        human capture, a RobotMotion for a robot-motion file. The one way to load a segment.

        Raises:
            WorkspaceError: no such capture or segment, or a catalog path escaping the workspace.
            AmbiguousCaptureIdError: several captures start with ``capture_id``. MotionValidationError: bad file.
        """
        from wbdata.motion import HumanMotion, RobotMotion

        row = self.capture(capture_id)
        with self.catalog() as catalog:
            segment = catalog.segment(row.capture_id, index)
        if segment is None:
            raise WorkspaceError(f"capture {row.capture_id} has no segment {index} ({row.num_segments} segment(s))")
        path = self.resolve(segment.relpath)
        return HumanMotion.load(path) if row.kind == "human" else RobotMotion.load(path)

    @contextmanager
    def writer_lock(self) -> Iterator[None]:
        """Exclusive lock for the process that writes the catalog and cleans staging; fails fast if held.

        Not reentrant (a second acquisition, even in this process, is "in use"); never inherited by forked workers;
        a stale lock whose holder is gone is taken over (wbdata/workspace/lock.py).
        """
        self.root.mkdir(parents=True, exist_ok=True)
        with exclusive_lock(self.lock_path, self._busy):
            self.clean_staging()
            yield

    def clean_staging(self) -> int:
        """Remove leftovers of interrupted writes (only call while holding the writer lock). Returns the count.

        Never follows a link: a symlinked ``artifacts`` or ``.staging`` is refused (WorkspaceError naming it) and
        the directory it points to is left alone (wbdata/safefs.py).
        """
        try:
            return clean_dir(self.staging_dir, self.root)
        except UnsafePathError as exc:
            raise WorkspaceError(str(exc)) from None
