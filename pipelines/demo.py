"""``wbdata demo``: every stage that exists, on the bundled sample capture, into a fresh workspace."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from pipelines.ingest import ingest_paths
from wbdata import api
from wbdata.capture.config import IngestConfig
from wbdata.workspace import Workspace

SAMPLE_INSTRUCTION = "walk to the box, turn, pick it up and reach forward"
SAMPLE_HAND_MODEL = "dex3"
SAMPLE_PROFILES = ("sonic", "amo", "gear_wbc")
SAMPLE_DATASET = "wbdata-demo"


def fresh_dir(stem: str, parent: Path | None = None) -> Path:
    """``parent/stem``, or ``stem-2``, ``stem-3``, ... — the first that does not exist."""
    parent = parent or Path.cwd()
    candidate = parent / stem
    n = 1
    while candidate.exists():
        n += 1
        candidate = parent / f"{stem}-{n}"
    return candidate


def run_demo(ws_dir: Path | None, echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Ingest the sample, export its SMPL motion sequence; return a summary (``ok`` False if a stage failed)."""
    from wbdata.capture.smpl_export import export_smpl_sequence
    from wbdata.motion import HumanMotion
    from wbdata.sample_data import sample_capture_path

    ws = Workspace.init(ws_dir or fresh_dir("wbdata-demo"))
    sample = sample_capture_path()
    echo(f"sample capture : {sample}")
    echo(f"workspace      : {ws.root}")
    reports = list(ingest_paths(ws, [sample], IngestConfig.defaults(), jobs=1, instruction=SAMPLE_INSTRUCTION))
    report = reports[0]
    if report.status == "rejected":
        echo(f"ingest         : REJECTED: {report.reason}")
        return {"ok": False, "workspace": str(ws.root)}
    echo(
        f"ingest         : {report.status} {report.capture_id}: {report.frames} frames at {report.fps:g} fps, "
        f"{report.duration_s:.2f} s, {report.segments} segment(s)"
    )
    for repair in report.repairs:
        echo(f"                 repair: {repair}")
    exports = []
    with ws.catalog() as catalog:
        segments = catalog.segments(report.capture_id)
    for seg in segments:
        motion = ws.load_segment(report.capture_id, seg.segment_index)
        assert isinstance(motion, HumanMotion)  # the sample is a human capture
        out = api.segment_output(
            ws.root / "exports" / f"{report.capture_id}.smpl.npz", seg.segment_index, len(segments)
        )
        export_smpl_sequence(motion, out)
        exports.append(out)
        hands = "with hands" if motion.has_hands else "no hands"
        echo(
            f"human motion   : {ws.resolve(seg.relpath)} ({motion.num_frames} frames, subject "
            f"{motion.subject_height_m:.2f} m, {hands}, devices: {', '.join(sorted(motion.devices)) or 'none'})"
        )
        echo(f"SMPL export    : {out}")
    ok = True
    from pipelines.label import label_workspace
    from pipelines.retarget import retarget_workspace

    for rep in retarget_workspace(ws, hand_model=SAMPLE_HAND_MODEL, jobs=1):
        if rep.status == "failed":
            ok = False
            echo(f"retarget       : FAILED segment {rep.segment_index}: {rep.reason}")
            continue
        echo(
            f"retarget       : {ws.root / rep.robot_file} ({rep.frames} frames, IK {rep.frames_per_second:,.0f} "
            f"frames/s, quality {rep.verdict}{': ' + '; '.join(rep.reasons) if rep.reasons else ''})"
        )
    for rep in label_workspace(ws, SAMPLE_PROFILES, jobs=1, gate=True, hand_model=SAMPLE_HAND_MODEL):
        if rep.status == "failed":
            ok = False
            echo(f"labels         : FAILED: {rep.reason}")
            continue
        for seg in rep.segments:
            echo(f"labels         : {seg['labels']} (UWBC 56-D, masks for {', '.join(SAMPLE_PROFILES)}, gate)")
    if ok:
        from wbdata.dataset.publishing import publish
        from wbdata.dataset.workspace import plan_workspace_episodes

        sources, skipped = plan_workspace_episodes(ws, profiles=list(SAMPLE_PROFILES))
        for s in skipped:
            echo(f"publish        : skipped {s['episode_id']}: {s['reason']}")
        published = publish(
            SAMPLE_DATASET,
            "0.1.0",
            (source.load() for source in sources),
            ws.root / "datasets",
            parent=None,
            profiles=list(SAMPLE_PROFILES),
            description="wbdata demo: the bundled synthetic PICO sample, retargeted and labelled.",
        )
        line = published.summary_line()
        echo(
            f"dataset        : {published.ref} -> {published.path} ({line['episodes']} episode(s), {line['frames']} "
            f"frames; LeRobotDataset('{SAMPLE_DATASET}', root='{published.path}'))"
        )
        echo(f"data card      : {published.path / 'README.md'}")

        from pipelines.qa import qa_for_segment

        for seg in segments:
            out = api.segment_output(ws.root / "qa" / f"{report.capture_id}.rrd", seg.segment_index, len(segments))
            qa_for_segment(ws, report.capture_id, seg.segment_index, out)
            echo(f"QA recording   : {out} (view: rerun {out})")
    echo(f"next           : wbdata captures show {report.capture_id} --ws {ws.root}")
    return {"ok": ok, "workspace": str(ws.root), "capture_id": report.capture_id, "exports": [str(p) for p in exports]}
