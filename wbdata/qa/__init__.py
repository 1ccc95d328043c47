"""Visual QA of retargets: a Rerun recording of robot vs human, keypoint errors, UWBC labels, gate, quality report.

- :func:`write_qa_recording` (``recording.py``): one RobotMotion (+ its HumanMotion, labels, quality report,
  targets) -> an .rrd file with a blueprint, written atomically.
- :func:`qa_for_file` (``for_file.py``): a capture file -> read, retarget if human, label -> recording(s); what
  ``wbdata qa`` runs.
- :func:`read_recording_index` (``readback.py``): what a recording holds, read back with Rerun's own reader.

The entity layout is in ``entities.py``, the style and panels in ``schemas/qa/rerun_recording.yaml``
(``config.py``), the view layout in ``blueprint.py``. Names are imported lazily (rerun takes ~0.4 s to import).
"""

from __future__ import annotations

from typing import Any

__all__ = ["qa_for_file", "read_recording_index", "write_qa_recording"]

_HOMES = {
    "write_qa_recording": "wbdata.qa.recording",
    "qa_for_file": "wbdata.qa.for_file",
    "read_recording_index": "wbdata.qa.readback",
}


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        import importlib

        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'wbdata.qa' has no attribute {name!r}")
