"""Fixtures of the QA recording tests: one short real retarget of the bundled PICO sample, labelled (with a small
gate map) and written once per session."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from wbdata.motion import HumanMotion, RobotMotion

from .helpers import slice_human

#: The sample's frames used (50 fps: 1.5 s around the bend-pick), and the labelled profiles.
SAMPLE_FRAMES = (300, 375)
PROFILES = "sonic,amo,gear_wbc"
#: Arm configurations per arm of the test gate map (the packaged 400000 take ~2 s to build; 20000 ~0.1 s).
GATE_MAP_SAMPLES = 20000


@dataclass(frozen=True)
class SampleQa:
    human: HumanMotion
    robot: RobotMotion
    report: Any
    targets: Any
    labels: dict
    path: Path


@pytest.fixture(scope="session")
def sample_qa(tmp_path_factory) -> SampleQa:
    """The bundled PICO sample (75 frames, hands on), retargeted with Dex3 fingers, labelled, recorded."""
    from wbdata import api
    from wbdata.qa.recording import write_qa_recording
    from wbdata.sample_data import sample_capture_path
    from wbdata.uwbc.gate_map import GateParams, build_gate_map
    from wbdata.uwbc.labels import label_motion
    from wbdata.uwbc.profiles import load_profiles

    human = slice_human(api.read_capture(sample_capture_path()).segments[0], *SAMPLE_FRAMES)
    result = api.retarget(human, hand_model="dex3")
    robot, report, targets = result.motion, result.report, result.targets
    params = GateParams.defaults().with_overrides(num_samples=GATE_MAP_SAMPLES)
    labels = label_motion(robot, load_profiles(PROFILES), gate_map=build_gate_map(params), gate_params=params)
    arrays = labels.to_arrays()[0]
    path = write_qa_recording(
        tmp_path_factory.mktemp("qa") / "sample.rrd", robot, human=human, labels=arrays, quality=report, targets=targets
    )
    return SampleQa(human, robot, report, targets, arrays, path)
