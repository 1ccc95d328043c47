"""QA of one capture file, end to end: read -> (retarget) -> label -> Rerun recording (what ``wbdata qa`` runs).

- A human capture (PICO, AMASS, BVH, ...): every segment is retargeted with ``wbdata.retarget.retarget_motion``
  (packaged config chosen by format unless one is given), its targets recomputed with ``retarget_targets`` for the
  per-keypoint errors (the same pure function the retargeter runs first), then labelled.
- A robot-motion file (BeyondMimic npz, GMR pkl, robot CSV): every segment is labelled as it is.

Labelling is ``wbdata.uwbc.labels.label_motion`` with the requested controller profiles and, unless switched off,
the coordination gate from the cached manipulability map (as ``wbdata label-uwbc`` does). One recording per segment:
``OUT`` for a single segment, ``OUT``'s stem + ``.segNNN.rrd`` for several.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from wbdata.motion import HumanMotion, RobotMotion
from wbdata.qa.config import default_qa_config
from wbdata.qa.errors import QaError
from wbdata.qa.readback import read_recording_index
from wbdata.qa.recording import spawn_viewer, write_qa_recording

DEFAULT_PROFILES = "sonic,amo,gear_wbc"


def segment_output(output: Path, index: int, count: int) -> Path:
    """OUT itself for a single segment; OUT's stem + ``.segNNN`` + suffix for several."""
    return output if count == 1 else output.with_name(f"{output.stem}.seg{index:03d}{output.suffix or '.rrd'}")


def _retarget(human: HumanMotion, path: Path, retarget_config: Any, hand_model: str | None):
    """(RobotMotion, QualityReport, RetargetTargets) of one human segment."""
    try:
        from wbdata.retarget import retarget_motion
        from wbdata.retarget.retarget import retarget_targets
    except ImportError as exc:
        raise QaError(
            f"{path}: a human capture, and retargeting is not available in this installation ({exc}); "
            "give a robot-motion file instead"
        ) from None
    robot, report = retarget_motion(human, retarget_config, hand_model=hand_model)
    targets = retarget_targets(human, retarget_config)[0]
    return robot, report, targets


def _gate_map(gate: bool, gate_cache: str | Path | None):
    if not gate:
        return None, None
    from wbdata.uwbc.gate_map import GateParams, load_or_build_gate_map

    params = GateParams.defaults()
    return load_or_build_gate_map(params, gate_cache), params


def qa_for_file(
    path: str | Path,
    output: str | Path,
    *,
    profiles: str = DEFAULT_PROFILES,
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
        profiles: comma-separated controller profiles to label with (``schemas/controllers/``).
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
    from wbdata.capture.config import IngestConfig
    from wbdata.capture.registry import read_capture
    from wbdata.uwbc.io import label_arrays
    from wbdata.uwbc.labels import label_motion
    from wbdata.uwbc.profiles import load_profiles
    from wbdata.uwbc.spec import default_spec

    path, output = Path(path), Path(output)
    profile_list = load_profiles(profiles)
    gate_map, gate_params = _gate_map(gate, gate_cache)
    config = IngestConfig.defaults().with_overrides(trust_pickle=trust_pickle or None, robot_csv_fps=csv_fps)
    result = read_capture(path, config)
    slot_names = default_spec().slot_names
    summaries, written = [], []
    for index, segment in enumerate(result.segments):
        human, report, targets = None, None, None
        if isinstance(segment, HumanMotion):
            human = segment
            robot, report, targets = _retarget(human, path, retarget_config, hand_model)
        elif isinstance(segment, RobotMotion):
            robot = segment
        else:
            raise QaError(f"{path}: segment {index} is a {type(segment).__name__}, not a motion")
        labels = label_motion(robot, profile_list, gate_map=gate_map, gate_params=gate_params, hand_model=hand_model)
        out = segment_output(output, index, len(result.segments))
        written.append(
            write_qa_recording(
                out,
                robot,
                human=human,
                labels=label_arrays(labels, slot_names),
                quality=report,
                targets=targets,
                official_dir=official_dir,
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
                "format": result.format,
                "kind": result.kind,
                "frames": robot.num_frames,
                "fps": robot.fps,
                "duration_s": (robot.num_frames - 1) / robot.fps,
                "verdict": report.verdict if report else None,
                "profiles": list(labels.profiles),
                "gate": labels.gate is not None,
                "entities": len(contents.entity_paths),
                "time_range_s": [first_ns / 1e9, last_ns / 1e9],
            }
        )
    if spawn and written:
        spawn_viewer(*written)
    return summaries
