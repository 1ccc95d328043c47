"""The stage abstraction: a pure function, a version, and content addressing of its output artifact."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from wbdata.errors import WbdataError
from wbdata.safefs import UnsafePathError, check_dir, ensure_dir, safe_rmtree


class InputChangedError(WbdataError):
    """An input file changed between being hashed (the task's key) and being read by the stage."""


#: A stage function: (input paths by name, config mapping, empty output directory) -> JSON-able summary.
StageFn = Callable[[dict[str, Path], dict[str, Any], Path], dict[str, Any]]


@dataclass(frozen=True)
class Stage:
    """One step of the data flow.

    Attributes:
        name: stage name, also the artifact subdirectory (``ingest``, ``retarget``, ...).
        version: bump when the output for the same inputs and config changes.
        fn: module-level function (picklable, so process pools and Ray can ship it).
    """

    name: str
    version: int
    fn: StageFn

    def artifact_key(self, input_hashes: list[str], config: dict[str, Any]) -> str:
        """sha256 of (stage, version, input hashes, config) — the artifact's identity."""
        blob = json.dumps(
            {"stage": self.name, "version": self.version, "inputs": list(input_hashes), "config": config},
            sort_keys=True,
            separators=(",", ":"),
        )
        return hashlib.sha256(blob.encode()).hexdigest()


@dataclass(frozen=True)
class StageTask:
    """One invocation of a stage: where its output goes and what goes in."""

    stage: Stage
    key: str
    inputs: dict[str, Path]
    config: dict[str, Any]
    final_dir: Path
    staging_root: Path
    tag: Any = None  # opaque to the executor (e.g. the CLI's input path)
    #: sha256 (hex) each input file had when the task was planned (its key was derived from it), by input name: the
    #: stage must report the sha256 of the bytes it parsed (``summary["input_sha256"]``, see :func:`load_hashed`)
    #: and a mismatch fails the task before anything becomes visible.
    input_sha256: Mapping[str, str] | None = None
    #: the directory nothing may escape (staging, the artifact's parents; default: ``staging_root``'s parent).
    root: Path | None = None


@dataclass(frozen=True)
class StageResult:
    """What a task produced: its summary on success, or the error (type name, message, frame, field)."""

    task: StageTask
    ok: bool
    summary: dict[str, Any]
    error: dict[str, Any] | None = None
    cached: bool = False


SUMMARY_FILE = "summary.json"
#: Summary key where a stage records the sha256 of each input file it parsed (input name -> hex digest).
INPUT_SHA_KEY = "input_sha256"
#: Summary key where a stage records the sha256 of its main output file (the catalog keeps it, so that the next
#: stage plans without hashing the file).
FILE_SHA_KEY = "file_sha256"

T = TypeVar("T")


def load_hashed(path: Path, loader: Callable[[Path], T]) -> tuple[T, str]:
    """``loader(path)`` and the sha256 of the bytes it parsed.

    The file is hashed before and after the load; if the two differ it was rewritten while being read and
    InputChangedError is raised (nothing is produced from a mixture of contents). A stage records the digest in
    its summary (``INPUT_SHA_KEY``) so the artifact describes exactly the bytes it used.
    """
    from wbdata.io import sha256_file

    before = sha256_file(path)
    value = loader(path)
    if sha256_file(path) != before:
        raise InputChangedError(f"{path}: the file changed while it was being read; run the command again")
    return value, before


def _input_mismatch(task: StageTask, summary: Mapping[str, Any]) -> str | None:
    """Why the inputs the stage parsed are not those the task was planned (keyed) with, or None."""
    used = summary.get(INPUT_SHA_KEY) or {}
    for name, expected in (task.input_sha256 or {}).items():
        if used.get(name) != expected:
            return (
                f"{task.inputs.get(name)}: the file changed after it was hashed (planned sha256 {expected[:12]}, "
                f"read {str(used.get(name))[:12]}); nothing was stored: run the command again"
            )
    return None


def environment_error_text(exc: OSError) -> str:
    """One line for an OSError: ``PATH: reason`` (errno name included, e.g. ``ENOSPC``)."""
    import errno as errno_names

    name = errno_names.errorcode.get(exc.errno or 0, "")
    reason = (exc.strerror or str(exc)) + (f" ({name})" if name else "")
    return f"{exc.filename}: {reason}" if exc.filename is not None else reason


def is_environment_failure(result: StageResult) -> bool:
    """The task failed because of the machine (disk full, read-only media), not its input."""
    return not result.ok and bool((result.error or {}).get("environment"))


def _root(task: StageTask) -> Path:
    return task.root if task.root is not None else task.staging_root.parent


def run_task(task: StageTask) -> StageResult:
    """Run one stage task in the current process, atomically.

    The stage writes into a fresh staging directory; on success a ``summary.json`` is added and the directory is
    renamed into ``final_dir`` (atomic on one filesystem). An existing ``final_dir`` is a cache hit (an earlier,
    complete run). A failure leaves nothing behind. Errors come back as data so one bad input never stops a batch.
    """
    from wbdata.errors import CaptureError, WbdataError

    root = _root(task)
    summary_path = task.final_dir / SUMMARY_FILE
    staging: Path | None = None
    try:
        # every directory we create, read or rename into is reached from the root without following a link
        if check_dir(task.final_dir, root) and summary_path.is_file() and not summary_path.is_symlink():
            return StageResult(task, True, json.loads(summary_path.read_text()), cached=True)
        ensure_dir(task.staging_root, root)
        staging = Path(tempfile.mkdtemp(prefix=f"{task.stage.name}-{task.key[:12]}-", dir=task.staging_root))
        summary = task.stage.fn(task.inputs, task.config, staging)
        mismatch = _input_mismatch(task, summary)
        if mismatch:
            raise InputChangedError(mismatch)
        (staging / SUMMARY_FILE).write_text(json.dumps(summary, sort_keys=True, indent=1))
        ensure_dir(task.final_dir.parent, root)
        try:
            os.rename(staging, task.final_dir)
        except OSError:
            if not (task.final_dir / SUMMARY_FILE).is_file():  # lost a race to an identical task: fine
                raise
        return StageResult(task, True, summary)
    except CaptureError as exc:
        err = {
            "type": type(exc).__name__,
            "message": str(exc),
            "reason": exc.located_reason(),
            "frame": exc.frame,
            "field": exc.field,
        }
        return StageResult(task, False, {}, err)
    except WbdataError as exc:
        err = {"type": type(exc).__name__, "message": str(exc), "reason": str(exc), "frame": None, "field": None}
        return StageResult(task, False, {}, err)
    except OSError as exc:
        # The machine's fault (a full disk, read-only media, an I/O error), not the input's: readers turn what
        # they find wrong in a file into CaptureError, so an OSError here is the environment's. Never a rejection.
        msg = f"environment failure: {environment_error_text(exc)}"
        return StageResult(
            task,
            False,
            {},
            {
                "type": "EnvironmentFailure",
                "message": msg,
                "reason": msg,
                "frame": None,
                "field": None,
                "environment": True,
            },
        )
    except Exception as exc:  # noqa: BLE001 - a reader bug on one odd file must not stop the batch
        msg = f"internal error while processing ({type(exc).__name__}: {exc}); please report this input"
        return StageResult(
            task, False, {}, {"type": "InternalError", "message": msg, "reason": msg, "frame": None, "field": None}
        )
    finally:
        if staging is not None:
            with contextlib.suppress(OSError, UnsafePathError):
                safe_rmtree(staging, root)


def record_segment_artifact(
    ws: Any,
    catalog: Any,
    result: StageResult,
    *,
    inputs: list[str],
    capture_id: str,
    segment_index: int,
    file: str | None = None,
) -> None:
    """Record a segment task's finished artifact in the catalog, in one transaction (the driver's job; workers never
    write the catalog): the artifact with its ``inputs``, and the segment's current artifact of the stage (its
    directory, or ``file`` inside it, with the file's sha256 when the summary has it: ``FILE_SHA_KEY``)."""
    task = result.task
    rel_dir = ws.relpath(task.final_dir)
    with catalog.transaction() as cur:
        catalog.record_artifact(
            cur, task.key, task.stage.name, task.stage.version, rel_dir, inputs, task.config, result.summary
        )
        path = rel_dir if file is None else f"{rel_dir}/{file}"
        sha256 = result.summary.get(FILE_SHA_KEY) if file is not None else None
        catalog.set_segment_artifact(cur, capture_id, segment_index, task.stage.name, task.key, path, sha256)
