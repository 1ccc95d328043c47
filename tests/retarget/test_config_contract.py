"""The retarget config file contract (wbdata/retarget/config/contract.py): bad files fail naming the file and the
dotted key; optional keys mean what the contract says when absent."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.errors import SchemaError
from wbdata.retarget.config import load_config
from wbdata.rotations import quat_multiply_wxyz

from .config_files import packaged_data, rotation_angle_deg, write_config


@pytest.mark.parametrize(
    "mutate, key",
    [
        (lambda d: d["targets"][0].update(frame="no_such_link"), "targets[0].frame"),
        (lambda d: d["targets"][1].update(human="Left_Tail"), "targets[1].human"),
        (lambda d: d["targets"][2].update(position_cost=[1, 2, 3]), "targets[2].position_cost"),
        (lambda d: d["targets"][3].update(rotation_offset={"wxyz": [1, 1, 0, 0]}), "targets[3].rotation_offset.wxyz"),
        (lambda d: d["targets"][3].update(rotation_offset={"rpy_rad": [0, 0]}), "targets[3].rotation_offset.rpy_rad"),
        (lambda d: d["scaling"]["joint_groups"]["arms"].remove("Left_Hand"), "scaling.joint_groups"),
        (lambda d: d["scaling"].update(method="by_magic"), "scaling.method"),
        (lambda d: d["solver"].update(velocity_limit_scale=1.5), "solver.velocity_limit_scale"),
        (
            lambda d: d["solver"]["adaptive_damping"].update(reversal_factor=0.5),
            "solver.adaptive_damping.reversal_factor",
        ),
        (lambda d: d["solver"]["adaptive_damping"].pop("max_factor"), "solver.adaptive_damping.max_factor"),
        (lambda d: d["solver"]["adaptive_damping"].update(enabled="yes"), "solver.adaptive_damping.enabled"),
        (lambda d: d["solver"].update(max_iterations_per_frame=[1, 0]), "solver.max_iterations_per_frame[1]"),
        (lambda d: d["solver"].update(warm_start="extrapolate"), "solver.warm_start"),
        (
            lambda d: d["initial_pose"]["joint_pos_rad"].update(left_knee_joint=5.0),
            "initial_pose.joint_pos_rad.left_knee_joint",
        ),
        (lambda d: d["feet"].update(left="torso_link2"), "feet.left"),
        (lambda d: d.update(extra_key=1), "extra_key"),
        (lambda d: d.pop("solver"), "solver"),
        (lambda d: d.update(robot="h1"), "robot"),
    ],
)
def test_a_bad_config_names_the_file_and_the_key(tmp_path, mutate, key):
    data = packaged_data()
    mutate(data)
    path = write_config(tmp_path, data)
    with pytest.raises(SchemaError) as info:
        load_config(path)
    assert info.value.key == key
    assert str(path) in str(info.value)


def test_rpy_and_wxyz_offsets_mean_the_same_rotation(tmp_path):
    data = packaged_data()
    data["targets"][2]["rotation_offset"] = {"rpy_rad": [0.3, -0.2, 1.1]}
    config = load_config(write_config(tmp_path, data))
    # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    rz = np.array([np.cos(0.55), 0, 0, np.sin(0.55)])
    ry = np.array([np.cos(-0.1), 0, np.sin(-0.1), 0])
    rx = np.array([np.cos(0.15), np.sin(0.15), 0, 0])
    want = quat_multiply_wxyz(rz, quat_multiply_wxyz(ry, rx))
    assert rotation_angle_deg(config.targets[2].rotation_offset_wxyz, want) < 1e-6


def test_adaptive_damping_absent_is_off_and_keeps_the_hash_of_a_config_without_it(tmp_path):
    data = packaged_data()
    data["solver"]["adaptive_damping"]["enabled"] = False
    disabled = load_config(write_config(tmp_path, data, "disabled.yaml"))
    del data["solver"]["adaptive_damping"]
    absent = load_config(write_config(tmp_path, data, "absent.yaml"))
    assert not absent.solver.adaptive_damping.enabled and absent.sha256 == disabled.sha256
    packaged = load_config("smpl24_pico")
    assert packaged.solver.adaptive_damping.enabled and packaged.sha256 != absent.sha256


def test_warm_start_absent_is_previous_and_keeps_the_hash_of_a_config_saying_so(tmp_path):
    data = packaged_data()
    assert data["solver"]["warm_start"] == "constant_velocity"
    data["solver"]["warm_start"] = "previous"
    previous = load_config(write_config(tmp_path, data, "previous.yaml"))
    del data["solver"]["warm_start"]
    absent = load_config(write_config(tmp_path, data, "absent.yaml"))
    assert absent.solver.warm_start == "previous" and absent.sha256 == previous.sha256
    packaged = load_config("smpl24_pico")
    assert packaged.solver.warm_start == "constant_velocity" and packaged.sha256 != absent.sha256
