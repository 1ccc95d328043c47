"""Targets of the G1 itself for the self-collision tests: forward kinematics of standing and moving poses, so that
tracking them exactly is possible (the wrist-into-hip motion of ``tests/retarget/test_self_collision.py``)."""

from __future__ import annotations

import numpy as np

from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.description import g1
from wbdata.rotations import matrix_to_quat_wxyz

FPS = 50.0


#: A right-arm pose (shoulder pitch, roll, yaw, elbow; rad) whose wrist capsule is ~5 cm deep in the right hip roll
#: link's (found by a grid search over the arm joints from the standing pose).
INTO_HIP_RAD = {
    "right_shoulder_pitch_joint": 0.0,
    "right_shoulder_roll_joint": 0.2,
    "right_shoulder_yaw_joint": -1.0,
    "right_elbow_joint": 1.25,
}


def standing_pose(robot, config) -> np.ndarray:
    q = robot.state.q.copy()
    q[:] = 0.0
    q[2], q[6] = 0.75, 1.0  # pelvis height; quaternion xyzw identity
    names = g1().actuated_joint_names
    for name, value in zip(names, config.solver.initial_joint_pos_rad):
        q[robot.get_joint_offset(name)] = value
    return q


def frame_targets(robot, config, frames_q: np.ndarray) -> RetargetTargets:
    """The config's frame poses of each (nq,) configuration of ``frames_q``, as targets."""
    names = config.frame_names
    pos = np.empty((len(frames_q), len(names), 3))
    rot = np.empty((len(frames_q), len(names), 3, 3))
    for t, q in enumerate(frames_q):
        robot.state.q = q
        robot.update_kinematics()
        for k, name in enumerate(names):
            transform = robot.get_T_world_frame(name)
            pos[t, k], rot[t, k] = transform[:3, 3], transform[:3, :3]
    pos_cost, ori_cost = config.stage_costs(config.num_stages - 1)
    return RetargetTargets(names, pos, matrix_to_quat_wxyz(rot), pos_cost, ori_cost, FPS)


def standing_then_moving_to(robot, config, pose_rad: dict[str, float]) -> np.ndarray:
    """(70, nq) configurations at FPS: the standing pose, the joints of ``pose_rad`` moving linearly to their
    values (rad) over 50 frames (1 s), then held for 20."""
    standing = standing_pose(robot, config)
    frames = np.repeat(standing[None], 70, axis=0)
    blend = np.clip(np.arange(70) / 50.0, 0.0, 1.0)
    for name, value in pose_rad.items():
        i = robot.get_joint_offset(name)
        frames[:, i] = (1 - blend) * standing[i] + blend * value
    return frames
