"""QA recordings of workspace captures: one Rerun recording per segment, from the catalog's current artifacts."""

from __future__ import annotations

import json
from pathlib import Path

from wbdata.errors import WorkspaceError
from wbdata.io import load_npz_safe
from wbdata.workspace import Workspace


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
    came from, its labels and the retarget quality report, as the catalog currently records them."""
    from wbdata.motion import HumanMotion, RobotMotion
    from wbdata.qa.recording import write_qa_recording

    with ws.catalog() as catalog:
        row = catalog.find_capture(capture_id)
        if row is None:
            raise WorkspaceError(f"no capture '{capture_id}' in {ws.root}")
        segments = {s["segment_index"]: s for s in catalog.segments(row.capture_id)}
        if segment_index not in segments:
            raise WorkspaceError(f"capture {row.capture_id} has no segment {segment_index}")
        retarget = catalog.segment_artifact(row.capture_id, segment_index, "retarget")
        label = catalog.segment_artifact(row.capture_id, segment_index, "label")
    human = targets = quality = None
    if row.kind == "human":
        if retarget is None:
            raise WorkspaceError(
                f"capture {row.capture_id} segment {segment_index} is not retargeted yet "
                f"(run `wbdata retarget --ws {ws.root}`)"
            )
        from wbdata.retarget.retarget import retarget_targets

        human = HumanMotion.load(ws.resolve(segments[segment_index]["relpath"]))
        robot_path = ws.resolve(retarget["relpath"])
        robot = RobotMotion.load(robot_path)
        quality_path = robot_path.parent / "quality.json"
        quality = json.loads(quality_path.read_text()) if quality_path.is_file() else None
        targets = retarget_targets(human, robot.source["retarget"]["config"])[0]
    else:
        robot = RobotMotion.load(ws.resolve(segments[segment_index]["relpath"]))
    labels = load_npz_safe(ws.resolve(label["relpath"]))[0] if label else None
    return write_qa_recording(
        out_path,
        robot,
        human=human,
        labels=labels,
        quality=quality,
        targets=targets,
        official_dir=official_dir,
        spawn=spawn,
        recording_name=f"{row.capture_id} segment {segment_index}",
    )
