"""The bad-input suite, end to end through ingest: each generated fixture gives a clear reason or a documented
repair, and a rejected file leaves the workspace (artifacts, captures) unchanged apart from its rejection record."""

import json
from pathlib import Path

import numpy as np
import pytest

from pipelines.ingest import ingest_paths
from tests.capture.bvh.helpers import lafan_tpose_text
from wbdata.capture.config import IngestConfig
from wbdata.sample_data import sample_capture_path
from wbdata.workspace import Workspace

SAMPLE_LINES = sample_capture_path().read_text().splitlines()
HEADER, FRAMES = SAMPLE_LINES[0], SAMPLE_LINES[1:200]  # ~2.7 s of the sample


def _frames():
    return [json.loads(line) for line in FRAMES]


def _write_pico(path: Path, frames, *, raw_lines=None) -> Path:
    lines = [HEADER] + (raw_lines if raw_lines is not None else [json.dumps(f) for f in frames])
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _set_joint(frame, joint, text):
    frame["Body"]["joints"][joint]["p"] = text


def fixture_truncated_last_line(d):
    return _write_pico(d / "truncated_last.txt", None, raw_lines=FRAMES[:-1] + [FRAMES[-1][:57]])


def fixture_truncated_middle_line(d):
    return _write_pico(d / "truncated_middle.txt", None, raw_lines=FRAMES[:50] + [FRAMES[50][:80]] + FRAMES[51:])


def fixture_nan(d):
    frames = _frames()
    _set_joint(frames[30], 5, "NaN,0.9,0.1,0,0,0,1")
    return _write_pico(d / "nan.txt", frames)


def fixture_inf(d):
    frames = _frames()
    _set_joint(frames[30], 5, "0.1,Infinity,0.1,0,0,0,1")
    return _write_pico(d / "inf.txt", frames)


def fixture_all_zero_joints(d):
    frames = _frames()
    for frame in frames[40:46]:
        for joint in range(24):
            _set_joint(frame, joint, "0,0,0,0,0,0,0")
    return _write_pico(d / "tracking_lost.txt", frames)


def fixture_frozen(d):
    frames = _frames()
    for frame in frames[60:110]:  # body stops updating for ~0.7 s while time goes on
        frame["Body"] = frames[59]["Body"]
    return _write_pico(d / "frozen.txt", frames)


def fixture_non_monotonic(d):
    frames = _frames()
    frames[70]["timeStampNs"] = frames[20]["timeStampNs"]
    return _write_pico(d / "backwards.txt", frames)


def fixture_missing_joint(d):
    frames = _frames()
    frames[10]["Body"]["joints"] = frames[10]["Body"]["joints"][:23]
    return _write_pico(d / "missing_joint.txt", frames)


def fixture_extra_joint(d):
    frames = _frames()
    frames[10]["Body"]["joints"].append(frames[10]["Body"]["joints"][0])
    return _write_pico(d / "extra_joint.txt", frames)


def fixture_millimetres(d):
    frames = _frames()
    for frame in frames:
        for joint in frame["Body"]["joints"]:
            v = [float(x) for x in joint["p"].split(",")]
            joint["p"] = ",".join(str(x) for x in [1000 * v[0], 1000 * v[1], 1000 * v[2], *v[3:]])
    return _write_pico(d / "millimetres.txt", frames)


def fixture_empty(d):
    path = d / "empty.txt"
    path.write_bytes(b"")
    return path


def fixture_unknown_format(d):
    path = d / "scan.ply"
    path.write_text("ply\nformat ascii 1.0\nend_header\n")
    return path


def fixture_object_npz(d):
    path = d / "object_arrays.npz"
    np.savez(
        path,
        poses=np.zeros((10, 72)),
        trans=np.zeros((10, 3)),
        mocap_framerate=np.array(30.0),
        gender=np.array([{"evil": "payload"}], dtype=object),
        betas=np.zeros(10),
    )
    return path


def fixture_bvh_missing_channels(d):
    # A synthetic LAFAN1-named T-pose clip (200 frames at 30 fps; ingest accepts it whole).
    lines = lafan_tpose_text(num_frames=200).splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    lines[start + 100] = " ".join(lines[start + 100].split()[:-3])  # one frame lacks its last 3 values
    path = d / "missing_channels.bvh"
    path.write_text("\n".join(lines) + "\n")
    return path


def fixture_unicode_path(d):
    folder = d / "my captures" / "Übung 1"
    folder.mkdir(parents=True)
    return _write_pico(folder / "trackingData_20260314 früh.txt", _frames())


CASES = [
    # (fixture, expected status, text the reason or a repair must contain)
    (fixture_truncated_last_line, "accepted", "cut off mid-write"),
    (fixture_truncated_middle_line, "rejected", "line 52"),
    (fixture_nan, "rejected", "Body.joints[5]"),
    (fixture_inf, "rejected", "Body.joints[5]"),
    (fixture_all_zero_joints, "accepted", "invalid"),
    (fixture_frozen, "accepted", "frozen"),
    (fixture_non_monotonic, "rejected", "backwards"),
    (fixture_missing_joint, "rejected", "23"),
    (fixture_extra_joint, "rejected", "25"),
    (fixture_millimetres, "rejected", "millimetres"),
    (fixture_empty, "rejected", "empty"),
    (fixture_unknown_format, "rejected", "unknown format"),
    (fixture_object_npz, "rejected", "--trust-pickle"),
    (fixture_bvh_missing_channels, "rejected", "frame 100"),
    (fixture_unicode_path, "accepted", ""),
]


def _snapshot(ws: Workspace):
    files = sorted(p.relative_to(ws.root).as_posix() for p in ws.artifacts_dir.rglob("*") if ".staging" not in p.parts)
    with ws.catalog() as catalog:
        captures = [c.as_dict() for c in catalog.captures()]
        rejections = len(catalog.rejections())
    return files, captures, rejections


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = Workspace.init(tmp_path_factory.mktemp("bad") / "ws")
    # Some prior good state to protect: a robot-motion CSV (200 frames) built here, no external file.
    prior = tmp_path_factory.mktemp("prior") / "prior_motion.csv"
    rows = np.zeros((200, 36))
    rows[:, 2], rows[:, 6] = 0.78, 1.0  # pelvis height m, qw (xyzw order)
    np.savetxt(prior, rows, delimiter=",")
    [report] = list(ingest_paths(ws, [prior], IngestConfig.defaults(), jobs=1))
    assert report.status == "accepted", report
    return ws


@pytest.mark.parametrize("make, status, text", CASES, ids=[c[0].__name__.removeprefix("fixture_") for c in CASES])
def test_bad_input(make, status, text, workspace, tmp_path):
    path = make(tmp_path)
    files_before, captures_before, rejections_before = _snapshot(workspace)
    [report] = list(ingest_paths(workspace, [path], IngestConfig.defaults(), jobs=1))
    assert report.status == status, report
    files_after, captures_after, rejections_after = _snapshot(workspace)
    if status == "rejected":
        assert str(path) in report.path
        assert text.lower() in report.reason.lower(), report.reason
        assert files_after == files_before and captures_after == captures_before, (
            "a rejected file changed the workspace"
        )
        assert rejections_after == rejections_before + 1
    else:
        assert text.lower() in " ".join(report.repairs).lower() or not text, report.repairs
        assert len(captures_after) == len(captures_before) + 1
