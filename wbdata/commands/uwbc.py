"""``wbdata label-uwbc`` and ``wbdata export-native`` (registered in ``wbdata/cli.py``).

Exit status: 0 success; 1 bad input (the message names file, frame, field) or some capture failed; 2 usage error.
Errors in input data are printed as one line, never a traceback.

``label-uwbc --ws WS --publish NAME@X.Y.Z`` also publishes the labelled episodes while labelling
(pipelines/label_publish.py); ``--json`` then prints one line per capture and, last, ``wbdata publish --json``'s
object. A capture that fails is left out of the version (exit 1); nothing published (version exists, no episode)
is exit 1 with no version written.

``--retarget`` (with --ws) first retargets every segment of every human capture in the same stream, each capture
labelled (and, with --publish, published) as soon as its segments are retargeted: the outcome of ``wbdata retarget
--ws WS [--config C] [--hand-model H]`` then ``label-uwbc --ws`` (then ``publish --ws``); a segment that failed to
retarget or whose motion was rejected is exit 1 too, as for ``wbdata retarget``. ``--json`` adds one line per
retargeted segment: ``{"stage": "retarget", ...}`` with ``wbdata retarget --ws --json``'s fields.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
import numpy as np

from wbdata.commands._errors import OutputPath, check_output_path, fail, handle_errors
from wbdata.commands._options import (
    command_executor,
    executor_options,
    gate_options,
    hand_model_option,
    profiles_option,
)
from wbdata.commands.dataset import report_published, root_option

if TYPE_CHECKING:
    from pipelines.label import LabelReport
    from wbdata.labels import Labels
    from wbdata.motion import RobotMotion


def _read_robot_motions(
    path: Path, trust_pickle: bool, csv_fps: float | None, hand_model: str | None = None
) -> tuple[list[RobotMotion], str]:
    """The RobotMotion segments of a motion file (robot files as they are; human captures retargeted with the
    packaged retarget config chosen by their format, fingers to ``hand_model`` when given)."""
    from wbdata import api
    from wbdata.capture.config import IngestConfig
    from wbdata.motion import RobotMotion

    config = IngestConfig.defaults().with_overrides(trust_pickle=trust_pickle or None, robot_csv_fps=csv_fps)
    result = api.read_capture(path, config)
    motions = [
        segment if isinstance(segment, RobotMotion) else api.retarget(segment, hand_model=hand_model).motion
        for segment in result.segments
    ]
    return motions, result.format


def _print_file_summary(summary: dict[str, Any]) -> None:
    click.echo(
        f"labelled   {summary['path']} -> {summary['output']} ({summary['frames']} frames, "
        f"{summary['fps']:g} fps, gate {'on' if summary['gate'] else 'off'})"
    )
    if summary.get("motion_output"):
        click.echo(
            f"  resampled {summary['source_fps']:g} -> {summary['fps']:g} fps: the labelled motion is "
            f"{summary['motion_output']}"
        )
    for name, report in summary["ranges"].items():
        outside = {k: v["fraction_outside"] for k, v in report["fields"].items() if v["frames_outside"]}
        text = ", ".join(f"{k} {100 * v:.1f}%" for k, v in outside.items()) or "all in range"
        click.echo(f"  {name:<9} {len(summary['masks'][name])} active slots; outside range: {text}")
    if summary.get("gate_distribution"):
        from wbdata.uwbc.gate import format_gate_distribution

        click.echo(f"  gate      {format_gate_distribution(summary['gate_distribution'])}")


def labelled_motion_path(labels_path: Path) -> Path:
    """Where file mode writes the resampled motion its labels were made from: ``<stem>.robot.npz`` beside
    ``<stem>.labels.npz`` (the layout ``wbdata publish --episodes`` reads), else ``<OUT stem>.robot.npz``."""
    name = labels_path.name
    stem = name[: -len(".labels.npz")] if name.endswith(".labels.npz") else labels_path.stem
    return labels_path.with_name(f"{stem}.robot.npz")


def _gate_distribution(labels: Labels) -> dict[str, Any] | None:
    """The gate's distribution over the frames with a task direction (None without a gate)."""
    if not labels.has_gate:
        return None
    from wbdata.uwbc.gate import gate_distribution

    return gate_distribution(labels.gate, np.asarray(labels.gate_parts["direction_valid"].any(axis=1)))


def _label_file(
    path: Path,
    output: Path,
    profiles_text: str,
    gate: bool,
    hand_model: str | None,
    trust_pickle: bool,
    csv_fps: float | None,
    gate_cache: Path | None,
    fps: float | str | None = None,
) -> list[dict[str, Any]]:
    """File mode of ``label-uwbc``: :func:`wbdata.api.label` of every segment of ``path``, each into
    :func:`wbdata.api.segment_output` of ``output``; one summary per segment."""
    from wbdata import api
    from wbdata.uwbc.gate_map import default_gate_map
    from wbdata.uwbc.profiles import load_profiles

    profiles = load_profiles(profiles_text)
    gate_map = default_gate_map(gate_cache) if gate else None
    motions, fmt = _read_robot_motions(path, trust_pickle, csv_fps, hand_model)
    summaries = []
    for index, source in enumerate(motions):
        out = api.segment_output(output, index, len(motions))
        motion, labels = api.label(source, profiles, gate=gate, gate_map=gate_map, fps=fps, hand_model=hand_model)
        motion_out = None
        if motion is not source:
            motion_out = labelled_motion_path(out)
            motion.save(motion_out)
        labels = labels.with_meta(source={"path": str(path), "format": fmt, "segment_index": index})
        labels.save(out)
        summaries.append(
            {
                "path": str(path),
                "output": str(out),
                "segment_index": index,
                "format": fmt,
                "motion_output": None if motion_out is None else str(motion_out),
                "source_fps": source.fps,
                "frames": labels.num_frames,
                "fps": labels.fps,
                "gate": labels.has_gate,
                "gate_distribution": _gate_distribution(labels),
                "profiles": list(labels.profiles),
                "masks": labels.active_slots(),
                "manipulation_names": list(labels.manipulation_names),
                "ranges": labels.meta["ranges"],
            }
        )
    return summaries


@click.command("label-uwbc")
@click.argument("file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", type=OutputPath(), default=None, help="Output label file (npz) for FILE.")
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Label every robot-motion segment of this workspace instead of FILE.",
)
@profiles_option()
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary (one line per capture with --ws).")
@gate_options("Gate map cache directory for FILE [default: $WBDATA_CACHE or ~/.cache/wbdata].")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes with --ws.")
@executor_options
@hand_model_option("Hand model of the manipulation stream (schemas/hands/).")
@click.option("--trust-pickle", is_flag=True, help="Allow pickle-based inputs (GMR pkl). Only for files you trust.")
@click.option(
    "--csv-fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate of robot-motion CSV files (Hz) [default: schemas/capture/ingest.yaml].",
)
@click.option(
    "--fps",
    "fps_text",
    default=None,
    metavar="HZ|source",
    help="Label rate: the motion is resampled to it first [default: the profiles' common control rate "
    "(50 Hz for the packaged ones); 'source' keeps the motion's own rate]. With FILE, a resampled "
    "motion is written beside OUT as <stem>.robot.npz.",
)
@click.option(
    "--publish",
    "publish_ref",
    default=None,
    metavar="NAME@X.Y.Z",
    help="With --ws: also publish the workspace's labelled episodes as this version while labelling (each "
    "capture written as its labels complete; the same version as `wbdata publish --ws WS` afterwards).",
)
@click.option(
    "--retarget",
    "retarget",
    is_flag=True,
    help="With --ws: first retarget every human capture (as `wbdata retarget --ws`, with --hand-model) in the same "
    "stream, labelling each capture as soon as its segments are retargeted.",
)
@click.option(
    "--retarget-config",
    "retarget_config",
    default=None,
    help="With --retarget: as `wbdata retarget --config` [default: chosen by the capture format].",
)
@root_option
@click.option("--parent", default=None, help="With --publish: as `wbdata publish --parent`.")
@click.option("--target-profile", default=None, help="With --publish: as `wbdata publish --target-profile`.")
@click.option("--action-profile", default=None, help="With --publish: as `wbdata publish --action-profile`.")
@click.option("--description", default="", help="With --publish: text for the data card.")
@handle_errors
def label_uwbc(
    file: Path | None,
    output: Path | None,
    ws_dir: Path | None,
    profiles_text: str,
    as_json: bool,
    gate: bool,
    jobs: int | None,
    executor_kind: str | None,
    ray_address: str | None,
    hand_model: str | None,
    trust_pickle: bool,
    csv_fps: float | None,
    gate_cache: Path | None,
    fps_text: str | None,
    publish_ref: str | None,
    retarget: bool,
    retarget_config: str | None,
    root: Path,
    parent: str | None,
    target_profile: str | None,
    action_profile: str | None,
    description: str,
) -> None:
    """Label a robot motion with UWBC commands, per-controller masks, the manipulation stream and the gate.

    \b
    FILE: a robot-motion file (BeyondMimic npz, GMR pkl with --trust-pickle, robot CSV) -> OUT.npz (-o).
    --ws WS: every robot-motion segment of the workspace, as resumable content-addressed artifacts.
    --ws WS --publish NAME@X.Y.Z [--root DIR]: and publish them as that version while labelling.
    --ws WS --retarget [--publish ...]: retarget the human captures first, in the same stream.
    """
    if (file is None) == (ws_dir is None):
        raise click.UsageError("give either FILE (with -o OUT.npz) or --ws WS")
    if publish_ref is None and (parent or target_profile or action_profile or description):
        raise click.UsageError("--parent, --target-profile, --action-profile and --description apply with --publish")
    if publish_ref is not None and ws_dir is None:
        raise click.UsageError("--publish is for --ws WS")
    if (retarget or retarget_config is not None) and ws_dir is None:
        raise click.UsageError("--retarget is for --ws WS")
    if retarget_config is not None and not retarget:
        raise click.UsageError("--retarget-config applies with --retarget")
    from wbdata.errors import WbdataError
    from wbdata.uwbc.rate import parse_rate

    try:
        fps = parse_rate(fps_text)
    except WbdataError as exc:
        raise click.UsageError(str(exc)) from None
    if file is not None:
        if output is None:
            raise click.UsageError("FILE needs -o OUT.npz")
        summaries = _label_file(file, output, profiles_text, gate, hand_model, trust_pickle, csv_fps, gate_cache, fps)
        for summary in summaries:
            click.echo(json.dumps(summary)) if as_json else _print_file_summary(summary)
        return
    if output is not None:
        raise click.UsageError("-o is for FILE; with --ws the labels go into the workspace")
    from pipelines.label import label_workspace
    from pipelines.progress import StageProgress
    from wbdata.uwbc.profiles import load_profiles
    from wbdata.workspace import Workspace

    assert ws_dir is not None  # exactly one of FILE and --ws, checked above
    ws = Workspace.open(ws_dir)
    names = [p.name for p in load_profiles(profiles_text)]
    failed = 0
    with (
        command_executor(ws.root, executor_kind, ray_address, jobs) as executor,
        StageProgress("retarget+label" if retarget else "label", unit="segment") as bar,
    ):

        def show(report: LabelReport) -> None:
            nonlocal failed
            failed += report.status == "failed"
            if as_json:
                click.echo(json.dumps(report.as_json()))
            elif report.status == "failed":
                bar.write(f"failed     {report.capture_id} {report.path}: {report.reason}")
            elif report.status == "skipped":
                bar.write(f"skipped    {report.capture_id} {report.path}: {report.reason}")
            else:
                frames = sum(s.get("frames", 0) for s in report.segments)
                bar.write(
                    f"{report.status:<10} {report.capture_id} {report.path} ({len(report.segments)} segment(s), "
                    f"{frames} frames)"
                )

        def show_retarget(report: Any) -> None:
            from wbdata.commands.retarget import _report_line

            nonlocal failed
            failed += report.status == "failed" or report.verdict == "reject"
            if as_json:
                click.echo(json.dumps({"stage": "retarget", **report.as_json()}))
            elif report.status == "failed" or report.verdict == "reject":
                bar.write(_report_line(report))

        options: dict[str, Any] = dict(jobs=jobs, gate=gate, hand_model=hand_model, fps=fps, progress=bar)
        if retarget:
            options.update(retarget=True, retarget_config=retarget_config, on_retarget=show_retarget)
        if publish_ref is None:
            for report in label_workspace(ws, names, executor=executor, **options):
                show(report)
        else:
            publish_options = dict(
                parent=parent, target_profile=target_profile, action_profile=action_profile, description=description
            )
            _label_and_publish(ws, ws_dir, names, publish_ref, root, options, publish_options, executor, show, as_json)
    sys.exit(1 if failed else 0)


def _label_and_publish(
    ws: Any,
    ws_dir: Path,
    names: list[str],
    publish_ref: str,
    root: Path,
    options: dict[str, Any],
    publish_options: dict[str, Any],
    executor: Any,
    show: Callable[[LabelReport], None],
    as_json: bool,
) -> None:
    """``label-uwbc --ws WS --publish NAME@X.Y.Z``: :func:`pipelines.label_publish.label_and_publish`, printed as
    ``wbdata publish --ws`` prints (one JSON object with --json, after the per-capture lines)."""
    from pipelines.label_publish import label_and_publish
    from wbdata.dataset.refs import LATEST, VersionRef
    from wbdata.dataset.registry import publisher_lock
    from wbdata.errors import WbdataError

    parent = publish_options.pop("parent")
    bar = options["progress"]
    try:
        ref = VersionRef.parse(publish_ref)
        with publisher_lock(root):  # first: a second publisher fails before anything is labelled
            published, skipped = label_and_publish(
                ws,
                names,
                name=ref.name,
                version=ref.version,
                root=root,
                selection={"workspace": str(Path(ws_dir).absolute()), "select": []},
                executor=executor,
                on_report=show,
                parent=LATEST if parent is None else (None if parent.lower() == "none" else parent),
                **options,
                **publish_options,
            )
    except WbdataError as exc:
        fail(str(exc))
    report_published(published, skipped, as_json, bar.write)


def _labels_for_export(
    path: Path, profile_name: str, trust_pickle: bool, csv_fps: float | None
) -> list[tuple[Labels, dict[str, Any]]]:
    """(labels, source) per segment for one profile: a label file read back, or a motion file labelled on the fly
    as label-uwbc labels it (at the profile's control rate; no gate)."""
    from wbdata import api
    from wbdata.labels import Labels, is_label_file

    if path.suffix == ".npz" and is_label_file(path):
        return [(Labels.load(path), {"labels": str(path)})]
    motions, fmt = _read_robot_motions(path, trust_pickle, csv_fps)
    return [
        (api.label(motion, [profile_name], gate=False).labels, {"path": str(path), "format": fmt, "segment_index": i})
        for i, motion in enumerate(motions)
    ]


@click.command("export-native")
@click.argument("file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Export every robot-motion segment of this workspace (OUT is then a directory).",
)
@click.option("--profile", "profile_name", required=True, help="Controller profile (schemas/controllers/).")
@click.option(
    "-o",
    "--output",
    type=click.Path(path_type=Path),
    required=True,
    help="Output npz for FILE; output directory with --ws.",
)
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary (one line per output).")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes with --ws.")
@executor_options
@click.option("--trust-pickle", is_flag=True, help="Allow pickle-based inputs (GMR pkl). Only for files you trust.")
@click.option(
    "--csv-fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate of robot-motion CSV files (Hz).",
)
@handle_errors
def export_native(
    file: Path | None,
    ws_dir: Path | None,
    profile_name: str,
    output: Path,
    as_json: bool,
    jobs: int | None,
    executor_kind: str | None,
    ray_address: str | None,
    trust_pickle: bool,
    csv_fps: float | None,
) -> None:
    """Write a controller's native command arrays from UWBC labels.

    FILE is a label file of `wbdata label-uwbc` (that labelled PROFILE) or a robot-motion file (labelled on the fly
    for PROFILE). Keys of the output: native (T, N) float32, native_valid, native_names, native_units, fps.
    """
    from wbdata.uwbc.io import save_native
    from wbdata.uwbc.profiles import load_profile

    if (file is None) == (ws_dir is None):
        raise click.UsageError("give either FILE or --ws WS")
    check_output_path(output, "'-o' / '--output'", directory=ws_dir is not None)
    profile = load_profile(profile_name)

    def emit(out: Path, values, valid, fps, source) -> None:
        save_native(out, values, valid, profile, fps, {"source": source})
        record = {
            "output": str(out),
            "profile": profile.name,
            "frames": int(values.shape[0]),
            "fps": fps,
            "native_names": list(profile.native_names),
            "source": source,
        }
        click.echo(
            json.dumps(record)
            if as_json
            else f"exported   {out} ({profile.name}, {values.shape[0]} frames, {profile.native_dim}-D)"
        )

    if file is not None:
        from wbdata.api import segment_output

        items = _labels_for_export(file, profile.name, trust_pickle, csv_fps)
        for index, (labels, source) in enumerate(items):
            emit(segment_output(output, index, len(items)), *labels.uwbc_for(profile.name), labels.fps, source)
        return
    from pipelines.label import label_workspace
    from wbdata.labels import Labels
    from wbdata.workspace import Workspace

    assert ws_dir is not None  # exactly one of FILE and --ws, checked above
    ws = Workspace.open(ws_dir)
    failed = 0
    with command_executor(ws.root, executor_kind, ray_address, jobs) as executor:
        for report in label_workspace(ws, [profile.name], jobs=jobs, gate=False, executor=executor):
            if report.status == "skipped":
                continue
            if report.status == "failed":
                failed += 1
                click.echo(f"error: {report.capture_id} {report.path}: {report.reason}", err=True)
                continue
            for seg in report.segments:
                labels = Labels.load(seg["labels"])
                values, valid = labels.uwbc_for(profile.name)
                out = output / f"{report.capture_id}-seg{seg['segment_index']:03d}.{profile.name}.npz"
                emit(out, values, valid, labels.fps, {"capture_id": report.capture_id, "labels": seg["labels"]})
    sys.exit(1 if failed else 0)
