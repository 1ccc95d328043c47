"""QA of one capture file, end to end: read -> (retarget) -> label -> Rerun recording (what ``wbdata qa`` runs).

- A human capture (PICO, AMASS, BVH, ...): every segment is retargeted with ``wbdata.api.retarget`` (packaged
  config chosen by format unless one is given); the per-keypoint errors are against the targets that retarget
  tracked (``RetargetResult.targets``); then labelled.
- A robot-motion file (BeyondMimic npz, GMR pkl, robot CSV): every segment is labelled as it is.

Labelling is ``wbdata.api.label`` with the requested controller profiles and, unless switched off, the
coordination gate from the cached manipulability map (as ``wbdata label-uwbc`` does). One recording per segment,
named by ``wbdata.api.segment_output``: ``OUT`` for a single segment, ``OUT``'s stem + ``.segNNN.rrd`` for several. This is
the file mode of ``wbdata qa``: the API stages on one input.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wbdata.motion import HumanMotion, RobotMotion
from wbdata.qa.config import default_qa_config
from wbdata.qa.errors import QaError
from wbdata.qa.readback import read_recording_index
from wbdata.qa.recording import spawn_viewer
from wbdata.uwbc.profiles import DEFAULT_PROFILES


def qa_for_file(
    path: str | Path,
    output: str | Path,
    *,
    profiles: str | Sequence[str] = DEFAULT_PROFILES,
    gate: bool = True,
    gate_cache: str | Path | None = None,
    hand_model: str | None = None,
    retarget_config: Any = None,
    official_dir: str | Path | None = None,
    trust_pickle: bool = False,
    csv_fps: float | None = None,
    spawn: bool = False,
) -> list[dict[str, Any]]:
    """Write the QA recording(s) of one capture file; returns one summary per segment.

    Args:
        path: a capture file in any format ingest reads (human or robot motion).
        output: the .rrd to write (several segments: ``<stem>.segNNN.rrd`` beside it).
        profiles: controller profiles to label with (``schemas/controllers/``; names or a comma-separated string).
        gate: compute the coordination gate (builds or loads the cached manipulability map).
        gate_cache: gate map cache directory (default ``$WBDATA_CACHE`` or ``~/.cache/wbdata``).
        hand_model: hand model (``schemas/hands/``) for the fingers and the manipulation stream; None: none.
        retarget_config: retarget config (object, packaged name or path); None: chosen by the capture format.
        official_dir: official G1 directory for meshes (None reads ``$WBDATA_ROBOTS``).
        trust_pickle, csv_fps: as for ingest (GMR pkl files; the rate of robot CSV files, Hz).
        spawn: open the recording(s) in a Rerun viewer.

    Each summary: path, output, segment_index, format, kind, frames, fps, duration_s, verdict (None for robot
    files), profiles, gate, entities (number of entity paths in the file), time_range_s (first, last).

    Raises:
        CaptureError: unreadable capture. QaError / LabelError / SchemaError: as raised by the stages.
    """
    from wbdata import api
    from wbdata.capture.config import IngestConfig

    path, output = Path(path), Path(output)
    config = IngestConfig.defaults().with_overrides(trust_pickle=trust_pickle or None, robot_csv_fps=csv_fps)
    capture = api.read_capture(path, config)
    summaries, written = [], []
    for index, segment in enumerate(capture.segments):
        human, retargeted = None, None
        if isinstance(segment, HumanMotion):
            human = segment
            retargeted = api.retarget(human, retarget_config, hand_model=hand_model)
            robot = retargeted.motion
        elif isinstance(segment, RobotMotion):
            robot = segment
        else:
            raise QaError(f"{path}: segment {index} is a {type(segment).__name__}, not a motion")
        labels = api.label(
            robot, profiles, gate=gate, fps="source", gate_cache=gate_cache, hand_model=hand_model
        ).labels  # at the robot motion's own rate: the recording shows that motion
        written.append(
            api.qa(
                robot,
                api.segment_output(output, index, len(capture.segments)),
                human=human,
                retarget_result=retargeted,
                labels=labels,
                robots_dir=official_dir,
                recording_name=f"{path.name} segment {index}",
            )
        )
        contents = read_recording_index(written[-1])
        first_ns, last_ns = contents.time_range_ns.get(default_qa_config().timeline, (0, 0))
        summaries.append(
            {
                "path": str(path),
                "output": str(written[-1]),
                "segment_index": index,
                "format": capture.format,
                "kind": capture.kind,
                "frames": robot.num_frames,
                "fps": robot.fps,
                "duration_s": (robot.num_frames - 1) / robot.fps,
                "verdict": retargeted.report.verdict if retargeted else None,
                "profiles": list(labels.profiles),
                "gate": labels.has_gate,
                "entities": len(contents.entity_paths),
                "time_range_s": [first_ns / 1e9, last_ns / 1e9],
            }
        )
    if spawn and written:
        spawn_viewer(*written)
    return summaries
