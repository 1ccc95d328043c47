"""Inputs of the QA recording tests: a short real retarget of the bundled PICO sample, synthetic robot motions,
and the transform-graph composition that checks where the recording puts each link."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from tests.shared_data import OFFICIAL_G1_PARTS, shared_dir
from wbdata.motion import HumanMotion, PoseTrack, RobotMotion
from wbdata.robot.description import RobotDescription

# The official G1 files in the shared reference directory (tests/shared_data.py: $WBDATA_SHARED or ../shared).
OFFICIAL = shared_dir().joinpath(*OFFICIAL_G1_PARTS)


def slice_human(human: HumanMotion, start: int, stop: int) -> HumanMotion:
    """Frames [start, stop) of a motion, re-timed to start at 0 s."""
    part = slice(start, stop)
    hands = {}
    if human.has_hands:
        hands = {
            "hand_joint_pos_world_m": human.hand_joint_pos_world_m[part],
            "hand_joint_quat_world_wxyz": human.hand_joint_quat_world_wxyz[part],
            "hand_active": human.hand_active[part],
        }
    devices = {
        name: PoseTrack(t.pos_world_m[part], t.quat_world_wxyz[part], t.valid[part])
        for name, t in human.devices.items()
    }
    return human.replace(
        joint_pos_world_m=human.joint_pos_world_m[part],
        joint_quat_world_wxyz=human.joint_quat_world_wxyz[part],
        timestamps_s=human.timestamps_s[part] - human.timestamps_s[start],
        frame_valid=human.frame_valid[part],
        devices=devices,
        **hands,
    )


def random_robot_motion(description: RobotDescription, num_frames: int, seed: int, fps: float = 50.0) -> RobotMotion:
    """Joints uniform within their limits, random root orientations and positions (a kinematics check, not a
    plausible motion)."""
    rng = np.random.default_rng(seed)
    limits = np.array([j.position_limits_rad for j in description.actuated_joints])
    q = limits[:, 0] + (limits[:, 1] - limits[:, 0]) * rng.random((num_frames, len(limits)))
    quat = Rotation.random(num_frames, random_state=seed).as_quat(scalar_first=True)
    return RobotMotion(rng.normal(size=(num_frames, 3)), quat, q, fps)


def standing_robot_motion(num_frames: int, fps: float = 50.0) -> RobotMotion:
    """The zero pose at 0.79 m, facing +x."""
    return RobotMotion(
        np.tile([0.0, 0.0, 0.79], (num_frames, 1)),
        np.tile([1.0, 0.0, 0.0, 0.0], (num_frames, 1)),
        np.zeros((num_frames, 29)),
        fps,
    )


def _matrix(quat_xyzw, translation) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_quat(quat_xyzw).as_matrix()
    out[:3, 3] = translation
    return out


def compose_world_poses(static_rows: list[dict], frame_rows: list[dict]) -> dict[str, np.ndarray]:
    """4x4 world poses of every named frame reachable from the world frame ``tf#/``.

    ``static_rows``: rows of the static transform entity; ``frame_rows``: the temporal transform rows of one
    instant (they override a static relation of the same child frame, as Rerun resolves them).
    Each row: ``Transform3D:parent_frame``, ``Transform3D:child_frame``, ``Transform3D:quaternion`` (xyzw),
    ``Transform3D:translation`` (batches of one), parent_from_child.
    """
    edges = {}
    for row in list(static_rows) + list(frame_rows):
        child = row["Transform3D:child_frame"][0]
        edges[child] = (
            row["Transform3D:parent_frame"][0],
            _matrix(row["Transform3D:quaternion"][0], row["Transform3D:translation"][0]),
        )
    world: dict[str, np.ndarray] = {"tf#/": np.eye(4)}

    def pose(frame: str) -> np.ndarray:
        if frame not in world:
            parent, parent_from_child = edges[frame]
            world[frame] = pose(parent) @ parent_from_child
        return world[frame]

    for frame in edges:
        pose(frame)
    return world
