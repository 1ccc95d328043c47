"""The reader contract: a reader recognises its format and turns one file into one or more motion segments.

A capture file produces a :class:`CaptureResult`: the motion segments (several when a long tracking gap splits a
capture), the repairs that were applied (documented, never silent) and the reader's name/version. Readers raise
:class:`~wbdata.errors.CaptureError` (file, frame, field) for anything they cannot read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from wbdata.capture.config import IngestConfig
from wbdata.motion import HumanMotion, RobotMotion

Motion = HumanMotion | RobotMotion


@dataclass(frozen=True)
class CaptureResult:
    """What a reader made of one file.

    Attributes:
        segments: motion segments in time order (HumanMotion for human captures, RobotMotion for robot files).
        repairs: human-readable notes of every repair applied (dropped duplicate frames, filled tracking losses,
            dropped short segments, ...).
        format: the reader's format name.
    """

    segments: list[Motion]
    repairs: list[str] = field(default_factory=list)
    format: str = ""

    @property
    def kind(self) -> str:
        """ "human" or "robot"."""
        return "robot" if self.segments and isinstance(self.segments[0], RobotMotion) else "human"


class Reader(Protocol):
    """One capture format."""

    #: format name used on the command line (``--format``) and in the catalog.
    name: str
    #: bumped whenever the reader's output for the same input changes (part of the artifact key).
    version: int
    #: file suffixes this reader claims (lowercase, with dot).
    suffixes: tuple[str, ...]

    def sniff(self, path: Path, head: bytes) -> bool:
        """True when the first bytes of the file look like this format (cheap; no full parse)."""
        ...

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        """Parse, validate and convert one file; raise CaptureError for bad input."""
        ...
