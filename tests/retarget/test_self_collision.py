"""Self-collision avoidance in the retargeting IK (``solver.self_collision``, placo's constraint).

Known answers on the PICO sample's bend-and-pick, where the IK without the option drives the left upper arm into the
left thigh (checked with the independent MuJoCo check of ``collision.py``): with the option the penetrating frames and
the deepest penetration drop clearly, the limits still hold, and with the option off the output is bit-identical to
a config that has no ``self_collision`` block at all (the behaviour before the option existed).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.retarget.real_clips import SHARED, pico_human
from tests.shared_data import OFFICIAL_G1_PARTS
from wbdata.errors import RetargetError, SchemaError
from wbdata.retarget.config import load_config, parse_config, with_self_collision
from wbdata.retarget.ik import PlacoRetargetSolver, joint_limits, self_collision_pairs
from wbdata.retarget.retarget import retarget_motion, retarget_targets
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.description import g1
from wbdata.schema import load_yaml

OFFICIAL = SHARED.joinpath(*OFFICIAL_G1_PARTS)
needs_official = pytest.mark.needs_shared("robots/unitree_g1/meshes", what="official G1 meshes")
#: The PICO sample's frames where the baseline IK puts the left shoulder yaw link into the left hip yaw link.
STRETCH = slice(270, 330)
#: Counted penetration: deeper than this, m (the quality report's self_penetration_depth_m is 0.01).
DEPTH_M = 0.005


def _stretch(targets: RetargetTargets, frames: slice) -> RetargetTargets:
    return dataclasses.replace(
        targets, pos_world_m=targets.pos_world_m[frames], quat_world_wxyz=targets.quat_world_wxyz[frames]
    )


@pytest.fixture(scope="module")
def stretch_targets():
    human = pico_human()
    targets, _contacts, config, _info = retarget_targets(human)
    return _stretch(targets, STRETCH), config, human.fps


@needs_official
def test_avoidance_reduces_penetration_and_respects_limits(stretch_targets):
    from wbdata.retarget.collision import SelfCollisionChecker

    targets, config, fps = stretch_targets
    checker = SelfCollisionChecker(OFFICIAL)
    off = PlacoRetargetSolver(config, fps).solve(targets)
    on = PlacoRetargetSolver(with_self_collision(config), fps, official_dir=OFFICIAL).solve(targets)
    pen_off = checker.penetration(off.root_pos_world_m, off.root_quat_world_wxyz, off.joint_pos_rad)
    pen_on = checker.penetration(on.root_pos_world_m, on.root_quat_world_wxyz, on.joint_pos_rad)
    frames_off = int(np.sum(pen_off.depth_m > DEPTH_M))
    frames_on = int(np.sum(pen_on.depth_m > DEPTH_M))
    assert frames_off >= 10, f"the stretch should penetrate without the option ({frames_off} frames)"
    assert pen_off.depth_m.max() > 0.01
    assert frames_on <= frames_off // 4, (frames_on, frames_off)
    assert pen_on.depth_m.max() < 0.5 * pen_off.depth_m.max(), (pen_on.depth_m.max(), pen_off.depth_m.max())
    lower, upper, velocity = joint_limits(g1())
    q = on.joint_pos_rad
    assert np.all(q >= lower - 1e-6) and np.all(q <= upper + 1e-6)
    step = np.abs(np.diff(q, axis=0))
    assert np.all(step <= velocity * config.solver.velocity_limit_scale / fps + 1e-6)


def test_option_off_is_the_config_without_the_block():
    path = load_config("smpl24_pico").path
    data = load_yaml(path)
    assert data["solver"]["self_collision"]["enabled"] is False
    without = dict(data, solver={k: v for k, v in data["solver"].items() if k != "self_collision"})
    with_block, no_block = parse_config(data, path), parse_config(without, path)
    assert with_block.sha256 == no_block.sha256
    human = pico_human()
    a, _ = retarget_motion(human, with_block)
    b, _ = retarget_motion(human, no_block)
    for field in ("root_pos_world_m", "root_quat_world_wxyz", "joint_pos_rad"):
        assert getattr(a, field).tobytes() == getattr(b, field).tobytes()
    assert a.source == b.source
    assert "self_collision_avoidance" not in a.source["retarget"]


def test_option_on_changes_the_hash():
    config = load_config("smpl24_pico")
    on = with_self_collision(config)
    assert on.solver.self_collision.enabled and on.sha256 != config.sha256
    assert with_self_collision(on, False).sha256 == config.sha256


@needs_official
def test_pairs_exclude_adjacent_and_listed_links():
    config = with_self_collision(load_config("smpl24_pico"))
    solver = PlacoRetargetSolver(config, 30.0, official_dir=OFFICIAL)
    robot = solver.robot
    geoms = robot.collision_model.geometryObjects
    link = lambda i: robot.model.frames[int(geoms[i].parentFrame)].name  # noqa: E731
    pairs = {tuple(sorted((link(a), link(b)))) for a, b in solver.collision_pairs}
    assert ("left_hip_yaw_link", "left_shoulder_yaw_link") in pairs
    assert ("left_hip_pitch_link", "pelvis") not in pairs  # parent and child
    assert ("pelvis", "torso_link") not in pairs  # nearest ancestors with geometry (waist)
    assert ("left_knee_link", "left_hip_yaw_link") not in pairs
    for excluded in config.solver.self_collision.excluded_pairs:
        assert tuple(sorted(excluded)) not in pairs
    assert len(self_collision_pairs(robot)) > len(solver.collision_pairs)


def test_needs_the_official_directory(monkeypatch, tmp_path):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    with pytest.raises(RetargetError, match="WBDATA_ROBOTS.*--robots"):
        PlacoRetargetSolver(with_self_collision(load_config("smpl24_pico")), 30.0)


def test_bad_parameters_name_the_key():
    config = load_config("smpl24_pico")
    data = load_yaml(config.path)
    bad = dict(
        data,
        solver=dict(
            data["solver"],
            self_collision=dict(data["solver"]["self_collision"], excluded_pairs=[["pelvis", "no_such_link"]]),
        ),
    )
    with pytest.raises(SchemaError, match=r"solver\.self_collision\.excluded_pairs\[0\]\[1\]"):
        parse_config(bad, config.path)
    bad = dict(
        data, solver=dict(data["solver"], self_collision=dict(data["solver"]["self_collision"], trigger_m=0.001))
    )
    with pytest.raises(SchemaError, match=r"solver\.self_collision\.trigger_m"):
        parse_config(bad, config.path)
