"""QA recordings of workspace captures: one Rerun recording per segment, from the catalog's current artifacts.

The workspace mode of ``wbdata qa``: ``wbdata.api.qa`` run on what the stages recorded, nothing recomputed. The
per-keypoint errors are against the targets the retarget tracked, read from its artifact (``targets.npz``), so
that a workspace retargeted with a custom config file shows the errors of that config.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from wbdata.errors import WorkspaceError
from wbdata.io import load_npz_safe
from wbdata.workspace import Workspace


def retarget_targets_of(ws: Workspace, artifact: Any, human: Any) -> Any:
    """The RetargetTargets a retarget artifact tracked.

    Its ``targets.npz``; for an artifact written before that file existed, the targets recomputed from the
    config the artifact records (a packaged name or the file path), refused when that config's content is not the
    one the retarget ran with (its sha256 is part of the artifact's config).
    """
    from pipelines.retarget import TARGETS_FILE, load_targets

    path = ws.resolve(f"{artifact.relpath}/{artifact.summary.get('targets_file', TARGETS_FILE)}")
    if path.is_file():
        return load_targets(path)
    from wbdata.errors import WbdataError
    from wbdata.retarget.config import load_config
    from wbdata.retarget.retarget import retarget_targets

    ref = artifact.config["retarget_config"]
    try:
        config = load_config(ref)
    except (WbdataError, OSError) as exc:
        raise WorkspaceError(
            f"retarget artifact {artifact.key}: its config {ref} cannot be read ({exc}); "
            f"run `wbdata retarget --ws {ws.root}` again"
        ) from None
    if config.sha256 != artifact.config["retarget_config_sha256"]:
        raise WorkspaceError(
            f"retarget artifact {artifact.key}: its config {ref} changed since it was retargeted; "
            f"run `wbdata retarget --ws {ws.root}` again"
        )
    return retarget_targets(human, config)[0]


def qa_for_segment(
    ws: Workspace,
    capture_id: str,
    segment_index: int,
    out_path: Path,
    *,
    official_dir: str | Path | None = None,
    spawn: bool = False,
) -> Path:
    """Write the QA recording of one segment: the retargeted robot (or the robot capture itself), the human it
    came from, its labels and the retarget quality report, as the catalog currently records them.

    Raises:
        WorkspaceError: no such capture or segment, a human segment not retargeted yet.
        AmbiguousCaptureIdError: several captures start with ``capture_id``.
    """
    from wbdata import api
    from wbdata.motion import HumanMotion, RobotMotion

    row = ws.capture(capture_id)
    segment = ws.load_segment(row.capture_id, segment_index)
    with ws.catalog() as catalog:
        current = catalog.segment_artifact(row.capture_id, segment_index, "retarget")
        retarget = catalog.artifact(current.artifact_key) if current else None
        label = catalog.segment_artifact(row.capture_id, segment_index, "label")
    human = targets = quality = None
    if isinstance(segment, HumanMotion):
        if current is None or retarget is None:
            raise WorkspaceError(
                f"capture {row.capture_id} segment {segment_index} is not retargeted yet "
                f"(run `wbdata retarget --ws {ws.root}`)"
            )
        human = segment
        robot_path = ws.resolve(current.relpath)
        robot = RobotMotion.load(robot_path)
        quality_path = robot_path.parent / "quality.json"
        quality = json.loads(quality_path.read_text()) if quality_path.is_file() else None
        targets = retarget_targets_of(ws, retarget, human)
    else:
        robot = segment
    labels = load_npz_safe(ws.resolve(label.relpath))[0] if label else None
    return api.qa(
        robot,
        out_path,
        human=human,
        labels=labels,
        quality=quality,
        targets=targets,
        robots_dir=official_dir,
        spawn=spawn,
        recording_name=f"{row.capture_id} segment {segment_index}",
    )
