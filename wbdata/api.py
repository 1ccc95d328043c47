"""The public Python API of wbdata: one function per stage, typed objects in and out.

File mode of the CLI is these functions on one input; workspace mode (``pipelines/``) runs the same functions as
stages. A capture to a published version in five lines (the README's "Python API" section, run by
``tests/test_api.py``)::

    from wbdata import api

    capture = api.read_capture("walk.bvh")
    result = api.retarget(capture.segments[0])
    labelled = api.label(result.motion)
    api.publish([labelled], name="walks", version="1.0.0", root="datasets")
    dataset = api.open_version("walks@1.0.0", "datasets")

``wbdata`` re-exports these names except ``retarget``, ``qa`` and ``render``, whose names are those of the
subpackages ``wbdata.retarget``, ``wbdata.qa`` and ``wbdata.render`` (see ``wbdata/__init__.py``).

Conventions: Z-up world, metres, radians, seconds; quaternions wxyz; robot joints in Unitree SDK order.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from wbdata.retarget.result import RetargetResult

if TYPE_CHECKING:
    from wbdata.capture.base import CaptureResult
    from wbdata.capture.config import IngestConfig
    from wbdata.dataset.published import PublishedVersion
    from wbdata.labels import LabelResult
    from wbdata.motion import HumanMotion, RobotMotion
    from wbdata.render.episode import RenderResult
    from wbdata.retarget.config import RetargetConfig
    from wbdata.uwbc.gate_map import GateMap, GateParams
    from wbdata.uwbc.profiles import Profile

__all__ = [
    "RetargetResult",
    "label",
    "open_version",
    "publish",
    "qa",
    "read_capture",
    "render",
    "retarget",
    "segment_output",
    "train",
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
    profiles: Sequence[str] | Sequence[Profile] | str | None = None,
    *,
    gate: bool = True,
    fps: float | str | None = None,
    gate_cache: str | Path | None = None,
    gate_map: tuple[GateMap, GateParams] | None = None,
    hand_model: Any = None,
) -> LabelResult:
    """UWBC labels of one robot motion for the controller profiles, at the label rate.

    Args:
        motion: the reference motion (root = pelvis, Z-up world, SDK joint order, uniformly sampled).
        profiles: profile names (``schemas/controllers/``), a comma-separated string, loaded Profiles, or None for
            ``DEFAULT_PROFILES``; labelled in name order whatever the order given.
        gate: compute the coordination gate (from ``gate_map``, else the packaged map cached under ``gate_cache``).
        fps: label rate, Hz; "source" keeps the motion's rate; None: the profiles' common control rate (50 Hz for
            the packaged ones). The motion is resampled to it first.
        gate_cache: gate map cache directory (default ``$WBDATA_CACHE`` or ``~/.cache/wbdata``).
        gate_map: the map and its parameters to compute the gate with (loaded once by callers labelling many
            motions); default :func:`wbdata.uwbc.gate_map.default_gate_map`.
        hand_model: hand model of the manipulation stream; None: the motion's own, if any.

    Returns:
        LabelResult ``(motion, labels)``: the motion at the label rate (``motion`` itself when it was at that
        rate) and its Labels, whose ``meta["ranges"]`` holds each profile's range report.

    Raises:
        SchemaError: an unknown or malformed profile. LabelError: hand data that do not match ``hand_model``.
    """
    from wbdata.labels import LabelResult
    from wbdata.uwbc.gate_map import default_gate_map
    from wbdata.uwbc.labels import label_motion
    from wbdata.uwbc.profiles import DEFAULT_PROFILES, Profile, load_profiles
    from wbdata.uwbc.ranges import range_report
    from wbdata.uwbc.rate import at_label_rate, label_rate
    from wbdata.uwbc.spec import default_spec

    given = DEFAULT_PROFILES if profiles is None else profiles
    loaded: list[Profile]
    if not isinstance(given, str) and given and all(isinstance(p, Profile) for p in given):
        loaded = sorted(cast("Sequence[Profile]", given), key=lambda p: p.name)
    else:
        loaded = sorted(
            load_profiles(given if isinstance(given, str) else [str(p) for p in given]), key=lambda p: p.name
        )
    if gate and gate_map is None:
        gate_map = default_gate_map(gate_cache)
    at_rate = at_label_rate(motion, label_rate(loaded, fps))
    the_map, params = gate_map if gate and gate_map is not None else (None, None)
    labels = label_motion(at_rate, loaded, gate_map=the_map, gate_params=params, hand_model=hand_model)
    spec = default_spec()
    ranges = {p.name: range_report(*labels.uwbc_for(p.name), p, spec) for p in loaded}
    return LabelResult(at_rate, labels.with_meta(ranges=ranges))


def publish(
    episodes: Iterable[Any],
    *,
    name: str,
    version: str,
    root: str | Path,
    fps: float | None = None,
    render_cameras: Sequence[str] | None = None,
    render_size: tuple[int, int] | None = None,
    render_rig: str | Path | None = None,
    render_scene: str | Path | None = None,
    render_cache: Any = None,
    **options: Any,
) -> PublishedVersion:
    """Publish episodes as the immutable LeRobot version ``name@version`` under the registry ``root``.

    Args:
        episodes: consumed lazily, one in memory at a time: ``(RobotMotion, Labels)`` or ``(RobotMotion, Labels,
            task)`` tuples of objects in memory (a :class:`~wbdata.labels.LabelResult` is one; they become episodes
            ``episode-000000``, ...), or EpisodeInputs (with an id, task, lineage, quality, videos), e.g. from
            :func:`wbdata.dataset.episode.episodes_from_dir` (files) or a workspace's
            :func:`wbdata.dataset.workspace.plan_workspace_episodes` sources (``source.load()``).
        name, version: the version to create (``X.Y.Z``).
        root: registry directory (created on first publish).
        fps: refuse an episode whose labels are not at this rate, Hz (None: any; a dataset still has one rate).
        render_cameras: rig cameras (``head``, ``left_wrist``, ``right_wrist``) published as
            ``observation.images.<camera>``: an episode's recorded video of a camera is kept, the others are
            rendered along its motion (:func:`render`; wbdata/dataset/rendered.py).
        render_size: (width, height) px of the rendered views (None: the rig's default).
        render_rig, render_scene: a packaged name or YAML path (None: the packaged G1 D435i rig, default scene).
        render_cache: a Workspace whose render-stage artifacts (``wbdata render --ws``) are reused for episodes
            whose motion and request they match.
        options: as :func:`wbdata.dataset.publishing.publish` (parent, profiles, target_profile, description, ...).

    Raises:
        EpisodeInputError: an item that is not an episode, labels of another motion or rate.
        VersionExistsError, RegistryError, DatasetError: see :func:`wbdata.dataset.publishing.publish`.
    """
    from wbdata.dataset.episode import at_rate, episode_inputs
    from wbdata.dataset.publishing import publish as publish_version

    inputs = episode_inputs(episodes)
    if fps is not None:
        inputs = at_rate(inputs, fps)
    if render_cameras:
        from wbdata.dataset.rendered import RenderRequest, with_rendered_views

        width, height = render_size if render_size is not None else (None, None)
        rig, scene = (None if p is None else str(p) for p in (render_rig, render_scene))
        request = RenderRequest(tuple(render_cameras), width, height, rig=rig, scene=scene)
        lookup = None
        if render_cache is not None:
            from pipelines.render import workspace_view_lookup

            lookup = workspace_view_lookup(render_cache, request)
        from wbdata.dataset.registry import STAGING_DIR

        # renders wait for the writer under the registry's staging directory: a crash leaves them where the next
        # publish cleans up
        inputs = with_rendered_views(inputs, request, lookup=lookup, temp_dir=Path(root).absolute() / STAGING_DIR)
    return publish_version(name, version, inputs, root, **options)


def open_version(ref: str, root: str | Path, *, verify: bool = False) -> PublishedVersion:
    """A pinned published version: ``open_version("walks@1.0.0", root).path`` is the LeRobot dataset root.

    Args:
        ref: ``NAME@X.Y.Z``.
        root: registry directory.
        verify: recompute every file hash against the record (else the cheap size/mtime check).

    Raises:
        VersionNotFoundError: no such version. IntegrityError: the version was modified after publishing.
    """
    from wbdata.dataset.registry import open_version as _open_version

    return _open_version(ref, root, verify=verify)


def train(
    dataset: str,
    root: str | Path,
    *,
    profile: str,
    steps: int,
    out: str | Path,
    preset: str = "tiny-cpu",
    episodes: Sequence[int] | None = None,
    progress: bool = False,
) -> Any:
    """Train a WholeBodyWAM (``model/``) on a pinned published version, as ``wbdata train`` does.

    Args:
        dataset: ``NAME@X.Y.Z`` (an unpinned name is refused); every file hash is verified before the first step.
        root: registry directory.
        profile: the target controller profile (its capability mask selects the UWBC fields).
        steps: total optimizer steps; a run directory ``out`` holding a checkpoint is resumed up to ``steps``.
        out: the run directory (checkpoints, metrics.jsonl).
        preset: model preset of ``schemas/model/presets.yaml``.
        episodes: train on these episode indices only (default all).

    Returns:
        model.trainer.TrainResult: ``checkpoint``, ``steps``, ``loss_first``, ``loss_last``,
        ``dataset_content_hash``, ``metrics``.

    Raises:
        RegistryError: unpinned name. IntegrityError: a file changed after publishing (names it).
    """
    from model.run import train_run  # the model package (torch) is imported only when training

    return train_run(
        dataset, root, profile=profile, preset=preset, steps=steps, out=out, episodes=episodes, progress=progress
    )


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
        labels: the labels shown (the labels of :func:`label`, or the arrays of a label file), or None.
        robots_dir: official G1 directory for meshes (None reads ``$WBDATA_ROBOTS``; else primitives).
        recording_name: the recording's name in the viewer.
        spawn: open the recording in a Rerun viewer.

    Returns:
        The path written.
    """
    from collections.abc import Mapping

    from wbdata.qa.recording import write_qa_recording

    if labels is not None and not isinstance(labels, Mapping):
        labels = labels.to_arrays()[0]  # a wbdata.labels.Labels: the label file's arrays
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


def render(
    motion: RobotMotion,
    out_dir: str | Path,
    *,
    cameras: Sequence[str] | None = None,
    size: tuple[int, int] | None = None,
    fps: float | None = None,
    rig: str | Path | None = None,
    scene: str | Path | None = None,
    robots_dir: str | Path | None = None,
    object_track: str | Path | None = None,
    on_frame: Any = None,
) -> RenderResult:
    """Render what the robot's cameras see along ``motion`` (MuJoCo, offscreen) into ``out_dir/<camera>.mp4``,
    frames streamed to the encoder, each file written atomically (``wbdata.render``).

    Args:
        motion: the robot motion (any robot file :func:`read_capture` reads, or :func:`retarget`'s motion).
        cameras: rig cameras (``head``, ``left_wrist``, ``right_wrist``; None: all of the rig's).
        size: (width, height) px (None: the rig's default, 320x176).
        fps: video rate, Hz (None: the motion's own; else resampled).
        rig, scene: YAML paths (None: the packaged G1 D435i rig and default scene).
        robots_dir: official G1 directory for meshes (None reads ``$WBDATA_ROBOTS``; else the embedded geometry).
        object_track: an object pose track npz drawn in the scene (``wbdata.render.scene.load_object_track``).
        on_frame: progress callback, called with the number of frames done.

    Returns:
        RenderResult: files per camera, frames, fps, the GL backend that ran, provenance.

    Raises:
        RenderError: an unknown camera, a bad size or object track. RenderBackendError: no offscreen GL platform.
    """
    from wbdata.render.episode import render_files

    return render_files(
        motion,
        out_dir,
        cameras=cameras,
        size=size,
        fps=fps,
        rig=rig,
        scene=scene,
        robots_dir=robots_dir,
        object_track=object_track,
        on_frame=on_frame,
    )
