"""The public API (wbdata/api.py): typed objects in and out, re-exported by ``wbdata``; the README's Python API
section runs as written."""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wbdata
from wbdata import api
from wbdata.motion import HumanMotion, RobotMotion
from wbdata.sample_data import sample_capture_path

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def capture():
    return api.read_capture(sample_capture_path())


@pytest.fixture(scope="module")
def result(capture):
    return api.retarget(capture.segments[0])


def test_segment_output_is_the_one_naming_rule(tmp_path):
    out = tmp_path / "clip.rrd"
    assert api.segment_output(out, 0, 1) == out
    assert [api.segment_output(out, i, 3).name for i in range(3)] == [
        "clip.seg000.rrd",
        "clip.seg001.rrd",
        "clip.seg002.rrd",
    ]
    assert api.segment_output(tmp_path / "clip", 0, 2).name == "clip.seg000.npz"  # no suffix: npz


def test_wbdata_reexports_the_api_and_imports_cheaply():
    for name in wbdata.__all__:
        if name != "__version__":
            assert getattr(wbdata, name) is getattr(api, name)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        wbdata.nope  # noqa: B018
    loaded = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, wbdata; print(sorted(m for m in ('numpy', 'placo', 'rerun') if m in sys.modules))",
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert loaded == "[]"


def test_read_capture_gives_typed_segments(capture):
    assert capture.format == "pico" and capture.kind == "human"
    assert len(capture.segments) == 1 and isinstance(capture.segments[0], HumanMotion)


def test_retarget_returns_motion_report_targets_contacts_and_the_config_used(capture, result):
    human = capture.segments[0]
    assert isinstance(result, api.RetargetResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.motion = None
    assert isinstance(result.motion, RobotMotion) and result.motion.num_frames == human.num_frames
    assert result.config.name == "smpl24_pico"  # chosen by the capture's format
    assert result.motion.source["retarget"]["config_sha256"] == result.config.sha256
    assert result.targets.pos_world_m.shape[0] == human.num_frames and result.targets.fps == human.fps
    assert result.contacts.shape == (human.num_frames, 2) and result.contacts.dtype == bool
    assert result.contacts.any()  # the sample walks: some foot is planted
    assert result.report.frames == human.num_frames and result.report.verdict in ("ok", "suspect", "reject")


def test_retarget_targets_are_those_the_report_measured(result):
    """The targets returned are the ones tracked: the robot's per-target distance to them over the valid frames is
    the report's ``keypoint_pos_err_by_target_m`` (the QA recording plots the same errors per frame)."""
    from wbdata.qa.keypoints import keypoint_position_errors_m
    from wbdata.robot import g1
    from wbdata.robot.model import forward_kinematics

    robot = result.motion
    poses = forward_kinematics(g1(), robot.root_pos_world_m, robot.root_quat_world_wxyz, robot.joint_pos_rad)
    names, _pos, errors = keypoint_position_errors_m(result.targets, poses)
    by_target = result.report.keypoint_pos_err_by_target_m
    assert set(names) == set(by_target) and len(names) > 5
    valid = np.asarray(robot.frame_valid, bool)
    for k, name in enumerate(names):
        assert float(errors[valid, k].mean()) == pytest.approx(by_target[name], rel=1e-9, abs=1e-12)


def test_qa_records_the_retarget_result(tmp_path, capture, result):
    from wbdata.qa.readback import read_recording_index

    out = api.qa(result.motion, tmp_path / "qa.rrd", human=capture.segments[0], retarget_result=result)
    assert out == (tmp_path / "qa.rrd").absolute()
    paths = read_recording_index(out).entity_paths
    assert {"/human/joints", "/errors/keypoint_pos_m", "/quality/report", "/robot/links"} <= paths


def readme_python_block() -> str:
    """The code block of the README's "Python API" section."""
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    return code


def test_readme_python_api_runs_from_capture_to_published_version(tmp_path):
    code = readme_python_block()
    lines = [line for line in code.splitlines() if line.strip() and not line.startswith(("from ", "import "))]
    assert len(lines) == 5, code  # five lines from capture to published version
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    check = "\nassert dataset.ref.name == 'walk' and (dataset.path / 'meta' / 'info.json').is_file()\n"
    run = subprocess.run([sys.executable, "-c", code + check], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    assert (tmp_path / "datasets" / "walk" / "1.0.0").is_dir()


def test_open_version_of_a_missing_version_names_it(tmp_path):
    from wbdata.dataset.errors import VersionNotFoundError

    with pytest.raises(VersionNotFoundError, match="no version walk@1.0.0"):
        api.open_version("walk@1.0.0", tmp_path / "datasets")
