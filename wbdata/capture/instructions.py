"""Per-capture language instructions and task tags: sidecar files, ingest manifests, precedence and validation.

Rules and limits: ``schemas/capture/instructions.yaml`` (its header documents the sidecar and manifest formats and
the precedence sidecar > manifest > ``--instruction`` > the catalog's current value). Every reader format goes
through the same path (:func:`resolve_annotation`, called by the ingest pipeline), so PICO, BVH, AMASS and robot
files get their instruction the same way.
"""

from __future__ import annotations

import csv
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

import pydantic
from pydantic import PositiveInt

from wbdata.errors import CaptureError, WbdataError
from wbdata.schema import Contract, load_contract

RULES_FILE = "capture/instructions.yaml"
RULES_KIND = "wbdata.capture_instructions"
SIDECAR_SUFFIX = ".json"
SIDECAR_KEYS = ("instruction", "tags")
MANIFEST_COLUMNS = ("path", "instruction")
MANIFEST_OPTIONAL_COLUMNS = ("tags",)


class ManifestError(WbdataError):
    """An ingest manifest is malformed: names the file, the line and the column."""


class InstructionRules(Contract):
    """``schemas/capture/instructions.yaml`` (see the file for each key)."""

    max_instruction_chars: PositiveInt
    max_tags: PositiveInt
    tag_pattern: re.Pattern[str]
    tag_separator: Annotated[str, pydantic.StringConstraints(min_length=1)]
    max_sidecar_bytes: PositiveInt
    max_manifest_rows: PositiveInt


@dataclass(frozen=True)
class Annotation:
    """The instruction of one capture.

    Attributes:
        instruction: language instruction (stripped, non-empty).
        tags: task tags, distinct, in the order given.
        source: where it came from (``sidecar <path>``, ``manifest <path>:<line>``, ``--instruction``).
    """

    instruction: str
    tags: tuple[str, ...] = ()
    source: str = ""


@lru_cache(maxsize=1)
def rules() -> InstructionRules:
    """The packaged rules (validated, cached)."""
    return load_contract(InstructionRules, RULES_FILE, kind=RULES_KIND)


def check_annotation(instruction: Any, tags: Any, where: str, fail: Any) -> Annotation:
    """An :class:`Annotation` from raw values, or ``fail(field, reason)`` (which raises) naming the bad field.

    Args:
        where: the source recorded in the annotation.
    """
    r = rules()
    if not isinstance(instruction, str):
        fail("instruction", f"expected a string, found {type(instruction).__name__}")
    text = instruction.strip()
    if not text:
        fail("instruction", "empty")
    if len(text) > r.max_instruction_chars:
        fail("instruction", f"{len(text)} characters, at most {r.max_instruction_chars}")
    if any(ord(c) < 32 and c not in "\t" for c in text):
        fail("instruction", "contains a control character (line break?)")
    if tags is None:
        tags = []
    if not isinstance(tags, list) or not all(isinstance(t, str) for t in tags):
        fail("tags", "expected a list of strings")
    if len(tags) > r.max_tags:
        fail("tags", f"{len(tags)} tags, at most {r.max_tags}")
    for i, tag in enumerate(tags):
        if not r.tag_pattern.fullmatch(tag):
            fail(f"tags[{i}]", f"{tag[:60]!r} is not a tag (pattern {r.tag_pattern.pattern})")
    if len(set(tags)) != len(tags):
        fail("tags", "duplicate tag")
    return Annotation(text, tuple(tags), where)


def sidecar_path(capture: str | Path) -> Path:
    """``<capture file name>.json`` beside the capture."""
    capture = Path(capture)
    return capture.with_name(capture.name + SIDECAR_SUFFIX)


def read_sidecar(capture: str | Path) -> Annotation | None:
    """The capture's sidecar annotation, or None without a sidecar.

    Raises:
        CaptureError: naming the sidecar file and the field (unreadable, not an object, unknown key, bad value,
            too large, or a link that leaves the capture's directory).
    """
    path = sidecar_path(capture)
    if not path.exists() and not path.is_symlink():
        return None

    def fail(field: str, reason: str) -> None:
        raise CaptureError(path, reason, field=field)

    if not path.resolve().is_relative_to(Path(capture).absolute().parent.resolve()):
        fail("<file>", "the sidecar resolves outside the capture's directory")
    if not path.is_file():
        fail("<file>", "not a regular file")
    size = path.stat().st_size
    if size > rules().max_sidecar_bytes:
        fail("<file>", f"{size} bytes, at most {rules().max_sidecar_bytes}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        fail("<file>", f"unreadable JSON: {exc}")
    if not isinstance(data, dict):
        fail("<root>", 'expected a JSON object {"instruction": ..., "tags": [...]}')
    unknown = sorted(set(data) - set(SIDECAR_KEYS))
    if unknown:
        fail(str(unknown[0]), f"unknown key (known: {', '.join(SIDECAR_KEYS)})")
    if "instruction" not in data:
        fail("instruction", "missing")
    return check_annotation(data["instruction"], data.get("tags"), f"sidecar {path}", fail)


def read_manifest(path: str | Path) -> dict[Path, Annotation]:
    """Resolved capture path -> annotation of an ingest manifest CSV.

    Raises:
        ManifestError: naming the file, the line and the column.
    """
    path = Path(path)
    base = path.absolute().parent.resolve()
    r = rules()
    out: dict[Path, Annotation] = {}
    try:
        fh = open(path, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise ManifestError(f"{path}: cannot read the manifest: {exc.strerror or exc}") from None
    with fh:
        reader = csv.DictReader(fh)
        try:
            header = reader.fieldnames or []
            missing = [c for c in MANIFEST_COLUMNS if c not in header]
            if missing:
                raise ManifestError(
                    f"{path}: line 1: column '{missing[0]}' missing (columns: path, instruction, optional tags)"
                )
            unknown = [c for c in header if c not in MANIFEST_COLUMNS + MANIFEST_OPTIONAL_COLUMNS]
            if unknown:
                raise ManifestError(
                    f"{path}: line 1: column '{unknown[0]}': unknown (columns: path, instruction, optional tags)"
                )
            for row in reader:
                line = reader.line_num
                if len(out) >= r.max_manifest_rows:
                    raise ManifestError(f"{path}: line {line}: more than {r.max_manifest_rows} rows")

                def fail(field: str, reason: str, line: int = line) -> None:
                    raise ManifestError(f"{path}: line {line}: column '{field}': {reason}")

                if None in row:
                    fail("<row>", "more fields than the header")
                rel = (row.get("path") or "").strip()
                if not rel:
                    fail("path", "empty")
                if Path(rel).is_absolute():
                    fail("path", "must be relative to the manifest's directory")
                target = (base / rel).resolve()
                if not target.is_relative_to(base):
                    fail("path", f"{rel!r} leaves the manifest's directory")
                if target in out:
                    fail("path", f"{rel!r} is listed twice")
                raw_tags = (row.get("tags") or "").strip()
                tags = [t.strip() for t in raw_tags.split(r.tag_separator)] if raw_tags else []
                out[target] = check_annotation(row.get("instruction") or "", tags, f"manifest {path}:{line}", fail)
        except csv.Error as exc:
            raise ManifestError(f"{path}: line {reader.line_num}: not CSV: {exc}") from None
        except UnicodeDecodeError as exc:
            raise ManifestError(f"{path}: not UTF-8 text: {exc}") from None
    return out


def resolve_annotation(
    capture: str | Path, manifest: Mapping[Path, Annotation] | None = None, instruction: str = ""
) -> Annotation | None:
    """The capture's annotation by precedence: sidecar, manifest, ``instruction`` (the CLI string); None when
    none applies (the catalog keeps its current value).

    Raises:
        CaptureError: a bad sidecar (naming it and the field) or a bad CLI instruction.
    """
    found = read_sidecar(capture)
    if found is not None:
        return found
    if manifest:
        key = Path(capture).absolute().resolve()
        if key in manifest:
            return manifest[key]
    if instruction and instruction.strip():

        def fail(field: str, reason: str) -> None:
            raise CaptureError(capture, f"--instruction: {reason}", field=field)

        return check_annotation(instruction, None, "--instruction", fail)
    return None
