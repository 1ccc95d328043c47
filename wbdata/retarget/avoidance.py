"""Self-collision avoidance of the retargeting IK: placo's constraint on the capsule pairs near contact.

Geometry: the robot's embedded capsules (``wbdata.robot.collision_geometry``, which enclose the official collision
meshes), added to the placo robot's (pinocchio) collision model as coal capsules, and its list of capsule pairs that
can touch (``wbdata.robot.collision_pairs``). Two levels, so that a frame far from any contact costs one cheap test:

- :meth:`CapsuleAvoidance.select`, once per frame at the warm start: the link poses from MuJoCo's forward
  kinematics of the same model (one call, every body's pose as one array: reading 30 poses from placo one by one
  cost 4x more), then every capsule's bounding sphere (centre the segment's midpoint, radius half its length plus its
  radius) bounds each pair's distance from below; the few pairs whose bound is under ``select_m`` get their exact
  distance (segment closest points), and those under ``select_m`` become the collision model's only pairs.
  ``select_m`` is twice ``trigger_m``, so a pair that closes in during the frame's steps is still among them.
- at each QP step of a frame with near pairs, placo's ``AvoidSelfCollisionsConstraint`` (C++: coal's exact signed
  capsule distances of those pairs, and for each closer than ``trigger_m`` the linearised row
  ``d + n^T (J_b(p_b) - J_a(p_a)) dq >= margin_m``). A frame with no near pair holds no constraint at all.

placo's constraint over all pairs (its intended use) evaluates every pair at every step: on the G1's 576
official-mesh pairs that made the IK ~35x slower; per-step rows computed in Python (measured as the alternative:
numpy closest points and Jacobians, joint-space half-spaces) cost ~5x more per step than this.

Units: metres.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import placo

from wbdata.retarget.config import SelfCollisionConfig
from wbdata.robot.collision_geometry import CollisionCapsules
from wbdata.robot.collision_pairs import CollisionPairs
from wbdata.robot.description import RobotDescription
from wbdata.robot.mjcf import build_model


class CapsuleAvoidance:
    """The robot's capsules in its placo collision model and the near pairs of the current configuration."""

    def __init__(
        self,
        robot: placo.RobotWrapper,
        capsules: CollisionCapsules,
        pairs: CollisionPairs,
        settings: SelfCollisionConfig,
        description: RobotDescription,
        q_index: np.ndarray,
    ):
        """Adds the capsules of the listed pairs to ``robot.collision_model`` (which must hold no geometry)."""
        excluded = set(settings.excluded_pairs)
        kept = tuple(p for p in pairs.link_pairs if p not in excluded)
        cap_a, cap_b = CollisionPairs(kept, np.zeros(len(kept)), pairs.path).capsule_pairs(capsules)
        used = np.union1d(cap_a, cap_b)
        self.link_names = tuple(dict.fromkeys(capsules.link_names[i] for i in used))
        link_index = {name: k for k, name in enumerate(self.link_names)}
        geometry = {int(c): k for k, c in enumerate(used)}  # capsule index -> geometry object index
        self.robot = robot
        self.trigger_m = settings.trigger_m
        self.select_m = 2.0 * settings.trigger_m
        self.pair_a = np.array([geometry[int(c)] for c in cap_a], dtype=np.int64)  # (P,) geometry indices
        self.pair_b = np.array([geometry[int(c)] for c in cap_b], dtype=np.int64)
        self.capsule_link = np.array([link_index[capsules.link_names[c]] for c in used], dtype=np.int64)
        point_a, point_b, radius = capsules.point_a_link_m[used], capsules.point_b_link_m[used], capsules.radius_m[used]
        bound_radius = 0.5 * np.linalg.norm(point_b - point_a, axis=1) + radius
        self.pair_bound_m = bound_radius[self.pair_a] + bound_radius[self.pair_b] + self.select_m
        self.pair_radius_m = radius[self.pair_a] + radius[self.pair_b]
        model, geometry_model = robot.model, robot.collision_model
        # MuJoCo's forward kinematics: qpos = [xyz, quat wxyz, joints in the description's (SDK) order]; each
        # capsule in the frame of its pinocchio joint, which is the MuJoCo body of that joint's child link.
        self._mj_model = build_model(description)
        self._mj_data = mujoco.MjData(self._mj_model)
        self._q_index = q_index
        joint_body = {}
        for j in range(1, model.njoints):
            name = model.names[j]
            mj_joint = mujoco.mj_name2id(self._mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            joint_body[j] = (
                int(self._mj_model.jnt_bodyid[mj_joint])
                if mj_joint >= 0
                else int(self._mj_model.body(description.root_link).id)
            )
        frames = [model.frames[model.getFrameId(capsules.link_names[c])] for c in used]
        self.capsule_body = np.array([joint_body[int(f.parentJoint)] for f in frames], dtype=np.int64)
        in_joint = [f.placement for f in frames]
        self.point_a_body_m = np.array([m.act(p) for m, p in zip(in_joint, point_a)])
        self.point_b_body_m = np.array([m.act(p) for m, p in zip(in_joint, point_b)])
        self.centre_body_m = 0.5 * (self.point_a_body_m + self.point_b_body_m)
        if geometry_model.ngeoms:
            raise ValueError("CapsuleAvoidance: the robot's collision model already holds geometry")
        for k, c in enumerate(used):
            frame_id = model.getFrameId(capsules.link_names[c])
            frame = model.frames[frame_id]
            geometry_model.addGeometryObject(
                pin.GeometryObject(
                    f"capsule_{k}",
                    int(frame.parentJoint),
                    int(frame_id),
                    frame.placement * _capsule_placement(point_a[k], point_b[k]),
                    _coal_capsule(float(radius[k]), float(np.linalg.norm(point_b[k] - point_a[k]))),
                )
            )
        self.near = np.zeros(0, dtype=np.int64)  # pair indices: the collision model's pairs now

    @property
    def num_pairs(self) -> int:
        return len(self.pair_a)

    def _poses(self) -> tuple[np.ndarray, np.ndarray]:
        """(C, 3) positions and (C, 3, 3) rotations (body -> world) of each capsule's body in the robot's current
        configuration."""
        q, data = self.robot.state.q, self._mj_data
        data.qpos[:3] = q[:3]
        data.qpos[3] = q[6]  # placo's free-flyer quaternion is xyzw
        data.qpos[4:7] = q[3:6]
        data.qpos[7:] = q[self._q_index]
        mujoco.mj_kinematics(self._mj_model, data)
        return data.xpos[self.capsule_body], data.xmat[self.capsule_body].reshape(-1, 3, 3)

    def select(self) -> int:
        """Make the pairs near contact in the robot's current configuration the collision model's pairs (see the
        module docstring); how many."""
        pos, rot = self._poses()
        centre = pos + np.einsum("cij,cj->ci", rot, self.centre_body_m)
        gap = np.linalg.norm(centre[self.pair_a] - centre[self.pair_b], axis=1)
        near = np.flatnonzero(gap < self.pair_bound_m)
        if len(near):
            a, b = self.pair_a[near], self.pair_b[near]
            end_0 = pos + np.einsum("cij,cj->ci", rot, self.point_a_body_m)
            end_1 = pos + np.einsum("cij,cj->ci", rot, self.point_b_body_m)
            distance = segment_distances_m(end_0[a], end_1[a], end_0[b], end_1[b]) - self.pair_radius_m[near]
            near = near[distance < self.select_m]
        if not np.array_equal(near, self.near):
            geometry_model = self.robot.collision_model
            geometry_model.removeAllCollisionPairs()
            for p in near:
                geometry_model.addCollisionPair(pin.CollisionPair(int(self.pair_a[p]), int(self.pair_b[p])))
            self.near = near
        return len(near)


def segment_distances_m(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """(N,) distances between the segments [p0, p1] and [q0, q1] ((N, 3) each, m).

    The closest-point parameters of Ericson (Real-Time Collision Detection 5.1.9) with one re-clamp, written for
    the per-frame selection's few pairs: about a third of the numpy calls of
    ``wbdata.robot.collision_geometry.closest_points_segments`` (which also returns the points and handles every
    degenerate case separately); a point segment (a sphere) is a segment of length ~0 here (its parameter is 0).
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.maximum(np.einsum("ij,ij->i", d1, d1), 1e-18)
    e = np.maximum(np.einsum("ij,ij->i", d2, d2), 1e-18)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, r)
    f = np.einsum("ij,ij->i", d2, r)
    denom = a * e - b * b
    s = np.clip(np.divide(b * f - c * e, denom, out=np.zeros_like(denom), where=denom > 1e-12 * a * e), 0.0, 1.0)
    t = np.clip((b * s + f) / e, 0.0, 1.0)
    s = np.clip((b * t - c) / a, 0.0, 1.0)
    return np.linalg.norm(r + s[:, None] * d1 - t[:, None] * d2, axis=1)


def _coal_capsule(radius_m: float, length_m: float):
    """A coal capsule (along its local z, centred) or, of zero length, a sphere."""
    import coal

    return coal.Capsule(radius_m, length_m) if length_m > 1e-9 else coal.Sphere(radius_m)


def _capsule_placement(point_a: np.ndarray, point_b: np.ndarray) -> pin.SE3:
    """The pose in the link frame of a coal capsule (axis z) spanning ``point_a`` -> ``point_b`` (m)."""
    axis = point_b - point_a
    length = float(np.linalg.norm(axis))
    rotation = np.eye(3)
    if length > 1e-9:
        z = axis / length
        x = np.cross(np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0]), z)
        x /= np.linalg.norm(x)
        rotation = np.column_stack([x, np.cross(z, x), z])
    return pin.SE3(rotation, 0.5 * (point_a + point_b))
