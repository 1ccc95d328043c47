"""Constants and helpers of the robot-model tests: where the official Unitree files are, seeded random poses."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from tests.shared_data import OFFICIAL_G1_PARTS, shared_dir

REPO = Path(__file__).resolve().parents[2]
REPO_TOOLS = REPO / "tools"
# The shared reference directory: $WBDATA_SHARED, else ../shared beside the repository root (tests/shared_data.py).
SHARED = shared_dir()
OFFICIAL = SHARED.joinpath(*OFFICIAL_G1_PARTS)
#: The official file stem of each variant of the description (hands=None / 'dex3').
VARIANTS = {None: "g1_29dof_rev_1_0", "dex3": "g1_29dof_with_hand_rev_1_0"}


def random_configurations(description, count: int, seed: int, *, mujoco_limits: bool = False):
    """(root_pos (T, 3), root_quat_wxyz (T, 4), joint_pos (T, J)): seeded; joints uniform within their limits
    (the URDF's, or the MuJoCo model's)."""
    rng = np.random.default_rng(seed)
    limits = np.array(
        [j.mujoco_position_limits_rad if mujoco_limits else j.position_limits_rad for j in description.actuated_joints]
    )
    joint_pos = rng.uniform(limits[:, 0], limits[:, 1], size=(count, len(limits)))
    root_pos = rng.uniform(-2.0, 2.0, size=(count, 3))
    root_quat = rng.normal(size=(count, 4))
    root_quat /= np.linalg.norm(root_quat, axis=1, keepdims=True)
    return root_pos, root_quat, joint_pos


def official_mjcf_model(path: Path) -> mujoco.MjModel:
    """The official MJCF compiled without its mesh geoms and assets (kinematics, joints and inertials unchanged:
    the file's inertials are explicit)."""
    spec = mujoco.MjSpec.from_file(str(path))
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    return spec.compile()
