"""Write the Rerun QA recording (.rrd) of a retarget: robot, human, keypoint errors, UWBC labels, gate, quality.

:func:`write_qa_recording` logs (entity layout in :mod:`wbdata.qa.entities`, layout of the views in
:mod:`wbdata.qa.blueprint`):

- the G1 from its URDF driven by the motion's joints and root pose, and its kinematic tree (:mod:`wbdata.qa.robot`);
- the human SMPL-24 skeleton and hands, when given (:mod:`wbdata.qa.human`);
- the retarget targets and per-keypoint position errors, when the targets are given (:mod:`wbdata.qa.keypoints`);
- the UWBC labels, masks, gate and manipulation stream, when given (:mod:`wbdata.qa.labels`);
- the quality report as markdown (:mod:`wbdata.qa.report`);
- the blueprint, as the recording's default layout.

Time: the duration timeline (s; robot frame t at t / fps, human frames at their ``timestamps_s``) and the
frame-index timeline, names from ``schemas/qa/rerun_recording.yaml``. World: the recording root, right-handed, Z up,
metres. The file is written to a temporary name in the output's directory, closed (Rerun writes its footer), then
renamed over the output: a reader never sees a half-written recording and a failed write leaves no file.
All logging is columnar (one ``send_columns`` per entity); Rerun's strict mode is on while writing, so a logging
error raises instead of being reduced to a warning.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import rerun as rr

from wbdata.motion import HumanMotion, RobotMotion
from wbdata.qa import entities
from wbdata.qa.blueprint import qa_blueprint
from wbdata.qa.config import QaConfig, default_qa_config
from wbdata.qa.errors import QaError
from wbdata.qa.human import log_human
from wbdata.qa.keypoints import log_keypoints
from wbdata.qa.labels import log_labels
from wbdata.qa.report import no_report_markdown, quality_markdown
from wbdata.qa.robot import log_robot
from wbdata.qa.timeline import TimeIndex

#: Rerun application id of every QA recording (the viewer groups recordings, and their blueprints, by it).
APPLICATION_ID = "wbdata_qa"


def _quality_dict(quality: Any) -> Mapping[str, Any] | None:
    if quality is None or isinstance(quality, Mapping):
        return quality
    if hasattr(quality, "as_dict"):
        return quality.as_dict()
    raise QaError(f"quality: expected a mapping or a QualityReport, got {type(quality).__name__}")


def _log_all(
    rec: rr.RecordingStream,
    robot: RobotMotion,
    human: HumanMotion | None,
    labels: Mapping | None,
    quality: Mapping | None,
    targets: Any,
    official_dir: str | Path | None,
    config: QaConfig,
) -> None:
    rec.log(entities.ROOT, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    robot_index = TimeIndex.of_fps(config.timeline, config.frame_timeline, robot.num_frames, robot.fps)
    logged = log_robot(rec, robot, robot_index, config, official_dir=official_dir)
    if human is not None:
        log_human(rec, human, TimeIndex.of_seconds(config.timeline, config.frame_timeline, human.timestamps_s), config)
    if targets is not None:
        log_keypoints(rec, robot, targets, logged.poses, robot_index, config)
    if labels is not None:
        from wbdata.uwbc.spec import default_spec

        log_labels(rec, labels, default_spec(), robot_index, robot.fps)
    else:
        rec.log(
            entities.LABEL_MASKS,
            rr.TextDocument("# UWBC masks\n\nNo labels in this recording.\n", media_type=rr.MediaType.MARKDOWN),
            static=True,
        )
    text = (
        quality_markdown(quality)
        if quality is not None
        else no_report_markdown("the motion was not retargeted here (a robot-motion input)")
    )
    rec.log(entities.QUALITY_REPORT, rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)


def spawn_viewer(*paths: Path) -> subprocess.Popen:
    """Open the recordings in one Rerun viewer (a detached process: the viewer outlives the caller).

    The viewer is the ``rerun`` executable of the installed rerun-sdk (``python -m rerun`` when it is not on PATH).
    """
    executable = shutil.which("rerun")
    command = [executable] if executable else [sys.executable, "-m", "rerun"]
    return subprocess.Popen(command + [str(p) for p in paths], start_new_session=True, stdin=subprocess.DEVNULL)


def write_qa_recording(
    out_path: str | Path,
    robot: RobotMotion,
    *,
    human: HumanMotion | None = None,
    labels: Mapping[str, Any] | None = None,
    quality: Any = None,
    targets: Any = None,
    official_dir: str | Path | None = None,
    spawn: bool = False,
    recording_name: str = "",
    config: QaConfig | None = None,
) -> Path:
    """Write the QA recording of one retarget to ``out_path`` (.rrd), atomically; returns its absolute path.

    Args:
        robot: the (retargeted) robot motion.
        human: the human motion it was retargeted from, overlaid as a skeleton (None: robot only).
        labels: the label file's arrays (``wbdata.labels.Labels.to_arrays()[0]``, or those of a label file read with
            ``wbdata.io.load_npz_safe``) of ``robot``: UWBC fields, residuals, masks, gate, manipulation stream (None: no labels).
        quality: the retarget's ``QualityReport`` or its ``as_dict()`` (None: the text panel says there is none).
        targets: the ``RetargetTargets`` the IK tracked (``wbdata.retarget.retarget.retarget_targets``), same frames
            as ``robot``: per-keypoint position errors and the targets in 3D (None: skipped).
        official_dir: official G1 description directory for meshes (None reads ``$WBDATA_ROBOTS``; unset: the
            primitive shapes).
        spawn: also open the written file in a Rerun viewer.
        recording_name: the recording's name in the viewer (default: the output file name).
        config: the QA recording contract (default: the packaged ``schemas/qa/rerun_recording.yaml``).

    Raises:
        QaError: inputs that disagree (frame counts, fps, slot table) or a malformed label array, naming the field;
            the output directory cannot be written.
    """
    if not isinstance(robot, RobotMotion):
        raise QaError(f"robot: expected a RobotMotion, got {type(robot).__name__}")
    if human is not None and not isinstance(human, HumanMotion):
        raise QaError(f"human: expected a HumanMotion, got {type(human).__name__}")
    if labels is not None and not isinstance(labels, Mapping):
        raise QaError(
            f"labels: expected the label arrays (a mapping, see wbdata.labels.Labels.to_arrays), got "
            f"{type(labels).__name__}"
        )
    config = config or default_qa_config()
    quality = _quality_dict(quality)
    out = Path(out_path).expanduser().resolve()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise QaError(f"{out}: cannot create the output directory ({exc})") from None
    tmp = out.with_name(f".{out.name}.{uuid.uuid4().hex}.tmp")
    rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
    previous_strict = rr.strict_mode()
    rr.set_strict_mode(True)
    try:
        rec.save(tmp, default_blueprint=qa_blueprint(config))
        rec.send_recording_name(recording_name or out.stem)
        _log_all(rec, robot, human, labels, quality, targets, official_dir, config)
        rec.flush()
        rec.disconnect()  # closes the file sink: the footer is written
        os.replace(tmp, out)
    except OSError as exc:
        raise QaError(f"{out}: cannot write the recording ({exc})") from None
    finally:
        rr.set_strict_mode(previous_strict)
        rec.disconnect()
        tmp.unlink(missing_ok=True)
    if spawn:
        spawn_viewer(out)
    return out
