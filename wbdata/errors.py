"""Typed exceptions. Every error caused by input data names the file, and where known the frame and field."""

from __future__ import annotations

from pathlib import Path


class WbdataError(Exception):
    """Base class of every error the toolkit raises on purpose (the CLI prints these without a traceback).

    ``exit_code`` is the command's exit status for it (wbdata/commands/_errors.py)."""

    exit_code = 1


class SchemaError(WbdataError):
    """A data contract in ``schemas/`` (or a user config) is malformed: names the file and the bad key."""

    def __init__(self, source: str | Path, key: str, reason: str):
        self.source = str(source)
        self.key = key
        self.reason = reason
        super().__init__(f"{source}: key '{key}': {reason}")


class CaptureError(WbdataError):
    """A capture cannot be read (or is rejected): names the file, the frame and the field where known."""

    def __init__(self, path: str | Path, reason: str, *, frame: int | None = None, field: str | None = None):
        self.path = str(path)
        self.reason = reason
        self.frame = frame
        self.field = field
        super().__init__(f"{self.path}: {self.located_reason()}")

    def located_reason(self) -> str:
        """The reason with its frame and field, without the path (e.g. for a report that names the path)."""
        where = []
        if self.frame is not None:
            where.append(f"frame {self.frame}")
        if self.field is not None:
            where.append(f"field {self.field}")
        return ": ".join(where + [self.reason])


class UnknownFormatError(CaptureError):
    """No reader recognises the file."""


class UntrustedFileError(CaptureError):
    """The file needs unpickling (pickle or object arrays) and the caller did not pass the explicit trust flag."""


class MotionValidationError(WbdataError):
    """A HumanMotion / RobotMotion was constructed with arrays that break its contract (shape, dtype, NaN, units)."""


class LabelValidationError(WbdataError):
    """UWBC labels (wbdata.labels.Labels) were constructed with arrays that break their contract, or a label file
    cannot be read as one: names the file (or source) and the key."""


class WorkspaceError(WbdataError):
    """The workspace is missing, not initialised, or its catalog is inconsistent."""


class AmbiguousCaptureIdError(WorkspaceError):
    """A capture id prefix matches more than one capture of the workspace."""


class ClusterError(WbdataError):
    """The Ray cluster a command runs on cannot be reached, or was lost mid-run (its head, the GCS, stopped
    answering): names the address. Not the input's fault: what finished is recorded, a rerun resumes. Exit status 3."""

    exit_code = 3


class RetargetError(WbdataError):
    """Retargeting could not produce a motion from valid input (e.g. the IK problem became infeasible): names the
    clip and frame where known."""
