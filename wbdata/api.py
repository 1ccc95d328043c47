"""The public Python API of wbdata: one function per stage, typed objects in and out.

File mode of the CLI is these functions on one input; workspace mode (``pipelines/``) runs the same functions as
stages. A capture to a published version in five lines::

    capture = wbdata.read_capture("walk.bvh")
    result = wbdata.retarget(capture.segments[0])
    labels = wbdata.label(result.motion)
    version = wbdata.publish([(result.motion, labels)], name="walks", version="1.0.0", root="datasets")
    dataset = wbdata.open_version("walks@1.0.0", "datasets")

Conventions: Z-up world, metres, radians, seconds; quaternions wxyz; robot joints in Unitree SDK order.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from wbdata.retarget.result import RetargetResult

if TYPE_CHECKING:
    from wbdata.capture.base import CaptureResult
    from wbdata.capture.config import IngestConfig
    from wbdata.dataset.versions import PublishedVersion
    from wbdata.motion import HumanMotion, RobotMotion
    from wbdata.retarget.config import RetargetConfig

__all__ = [
    "RetargetResult",
    "label",
    "open_version",
    "publish",
    "qa",
    "read_capture",
    "retarget",
    "segment_output",
]


def segment_output(output: str | Path, index: int, count: int) -> Path:
    """Where segment ``index`` of ``count`` goes for the output path ``output`` (the one naming rule).

    ``output`` itself for a single segment; ``<stem>.seg000<suffix>``, ``<stem>.seg001<suffix>``, ... for several
    (the suffix defaults to ``.npz`` when ``output`` has none).
    """
    output = Path(output)
    if count == 1:
        return output
    return output.with_name(f"{output.stem}.seg{index:03d}{output.suffix or '.npz'}")


def read_capture(
    path: str | Path, config: IngestConfig | None = None, *, format_name: str | None = None
) -> CaptureResult:
    """Read one capture file in any format ingest reads (format auto-detected unless ``format_name``).

    Args:
        path: the capture file (PICO .txt, AMASS/BeyondMimic .npz, BVH, GMR .pkl, robot CSV).
        config: ingest settings (default: the packaged ``schemas/capture/ingest.yaml``).
        format_name: skip detection and use this reader.

    Returns:
        A CaptureResult: ``segments`` (HumanMotion or RobotMotion each, time order), ``repairs``, ``format``, ``kind``.

    Raises:
        CaptureError: unreadable or invalid file (the message names file, frame and field).
    """
    from wbdata.capture.registry import read_capture as _read_capture

    return _read_capture(path, config, format_name)


def retarget(
    human: HumanMotion,
    config: RetargetConfig | str | Path | None = None,
    *,
    hand_model: Any = None,
    robots_dir: str | Path | None = None,
) -> RetargetResult:
    """Retarget one human segment to the Unitree G1 (IK on placo, smoothing, quality report).

    Args:
        human: the human motion (SMPL-24 canonical frames, Z-up world, m).
        config: a RetargetConfig, a packaged config name (``schemas/retarget/``) or a YAML path; None chooses by
            ``human.source`` (format, skeleton).
        hand_model: hand model name (``schemas/hands/``) or HandModel to retarget the fingers to; None: none.
        robots_dir: the official G1 description directory (collision meshes; None reads ``$WBDATA_ROBOTS``).

    Raises:
        SchemaError: bad or unmatched config. RetargetError: the IK failed. MotionValidationError: bad input.
    """
    from wbdata.retarget.retarget import retarget_human

    return retarget_human(human, config, hand_model=hand_model, official_dir=robots_dir)


def label(
    motion: RobotMotion,
    profiles: Sequence[str] | str | None = None,
    *,
    gate: bool = True,
    gate_cache: str | Path | None = None,
    hand_model: Any = None,
) -> Any:
    """UWBC labels of one robot motion for the controller profiles (default: ``DEFAULT_PROFILES``).

    Args:
        motion: the reference motion (uniformly sampled; labelled at its own rate).
        profiles: profile names (``schemas/controllers/``), a comma-separated string, or None for the defaults.
        gate: compute the coordination gate from the cached manipulability map.
        gate_cache: gate map cache directory (default ``$WBDATA_CACHE`` or ``~/.cache/wbdata``).
        hand_model: hand model of the manipulation stream; None: the motion's own, if any.

    Raises:
        LabelError: bad profile list or hand data. GateUnavailableError: the gate cannot be computed.
    """
    # Body owned by the labels engineer (issue 10, owner E); delegating to today's functions until then.
    from wbdata.uwbc.labels import label_motion
    from wbdata.uwbc.profiles import load_profiles

    if profiles is None:
        profiles = "amo,gear_wbc,sonic"
    text = profiles if isinstance(profiles, str) else ",".join(profiles)
    gate_map = gate_params = None
    if gate:
        from wbdata.uwbc.gate_map import GateParams, load_or_build_gate_map

        gate_params = GateParams.defaults()
        gate_map = load_or_build_gate_map(gate_params, gate_cache)
    return label_motion(motion, load_profiles(text), gate_map=gate_map, gate_params=gate_params, hand_model=hand_model)


def publish(
    episodes: Iterable[Any],
    *,
    name: str,
    version: str,
    root: str | Path,
    **options: Any,
) -> PublishedVersion:
    """Publish episodes as the immutable LeRobot version ``name@version`` under the registry ``root``.

    Args:
        episodes: ``(RobotMotion, Labels)`` pairs or EpisodeInputs, consumed lazily.
        name, version: the version to create (``X.Y.Z``).
        root: registry directory (created on first publish).
        options: as :func:`wbdata.dataset.versions.publish` (parent, profiles, target_profile, description, ...).

    Raises:
        VersionExistsError, RegistryError, DatasetError: see :func:`wbdata.dataset.versions.publish`.
    """
    # Body owned by the labels engineer (issue 10, owner E); delegating to today's functions until then.
    from wbdata.dataset.versions import publish as publish_version

    return publish_version(name, version, episodes, root, **options)


def open_version(ref: str, root: str | Path, *, verify: bool = False) -> PublishedVersion:
    """A pinned published version: ``open_version("walks@1.0.0", root).path`` is the LeRobot dataset root.

    Args:
        ref: ``NAME@X.Y.Z``.
        root: registry directory.
        verify: recompute every file hash against the record (else the cheap size/mtime check).

    Raises:
        VersionNotFoundError: no such version. IntegrityError: the version was modified after publishing.
    """
    from wbdata.dataset.versions import open_version as _open_version

    return _open_version(ref, root, verify=verify)


def qa(
    robot: RobotMotion,
    output: str | Path,
    *,
    human: HumanMotion | None = None,
    retarget_result: RetargetResult | None = None,
    quality: Any = None,
    targets: Any = None,
    labels: Any = None,
    robots_dir: str | Path | None = None,
    recording_name: str = "wbdata qa",
    spawn: bool = False,
) -> Path:
    """Write the Rerun QA recording of one segment: the G1 driven by ``robot``, the human, per-keypoint errors
    against the retarget targets, the UWBC labels and the quality report.

    Args:
        robot: the robot motion shown.
        output: the .rrd to write.
        human: the human it was retargeted from (None for a robot capture).
        retarget_result: the result of :func:`retarget` (its report and targets are shown); or give ``quality``
            (a report or its dict) and ``targets`` directly.
        labels: the labels shown (a Labels or its array dict), or None.
        robots_dir: official G1 directory for meshes (None reads ``$WBDATA_ROBOTS``; else primitives).
        recording_name: the recording's name in the viewer.
        spawn: open the recording in a Rerun viewer.

    Returns:
        The path written.
    """
    from wbdata.qa.recording import write_qa_recording

    if retarget_result is not None:
        quality = retarget_result.report if quality is None else quality
        targets = retarget_result.targets if targets is None else targets
    return write_qa_recording(
        Path(output),
        robot,
        human=human,
        labels=labels,
        quality=quality,
        targets=targets,
        official_dir=robots_dir,
        spawn=spawn,
        recording_name=recording_name,
    )
