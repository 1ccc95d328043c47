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
        self.pair_bound_sq_m2 = (bound_radius[self.pair_a] + bound_radius[self.pair_b] + self.select_m) ** 2
        self.pair_radius_m = radius[self.pair_a] + radius[self.pair_b]
        model, geometry_model = robot.model, robot.collision_model
        # MuJoCo's forward kinematics: qpos = [xyz, quat wxyz, joints in the description's (SDK) order]; each
        # capsule in the frame of its pinocchio joint, which is the MuJoCo body of that joint's child link.
        self._mj_model = build_model(description)
        self._mj_data = mujoco.MjData(self._mj_model)
        # placo's q = [xyz, quat xyzw, joints at q_index] -> MuJoCo's qpos = [xyz, quat wxyz, joints in SDK order]
        self._qpos_from_q = np.concatenate([[0, 1, 2, 6, 3, 4, 5], q_index]).astype(np.int64)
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
        a_body = np.array([m.act(p) for m, p in zip(in_joint, point_a)])
        b_body = np.array([m.act(p) for m, p in zip(in_joint, point_b)])
        self.points_body_m = np.stack([a_body, b_body, 0.5 * (a_body + b_body)], axis=1)  # (C, 3, 3): a, b, centre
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

    def _capsule_points_world_m(self) -> np.ndarray:
        """(C, 3, 3) world end point a, end point b and centre of every capsule, robot's current configuration, m."""
        data = self._mj_data
        data.qpos[:] = self.robot.state.q[self._qpos_from_q]
        mujoco.mj_kinematics(self._mj_model, data)
        rot = data.xmat[self.capsule_body].reshape(-1, 3, 3)
        return data.xpos[self.capsule_body][:, None, :] + self.points_body_m @ rot.transpose(0, 2, 1)

    def select(self) -> int:
        """Make the pairs near contact in the robot's current configuration the collision model's pairs (see the
        module docstring); how many."""
        points = self._capsule_points_world_m()
        between = points[self.pair_a, 2] - points[self.pair_b, 2]
        near = np.flatnonzero(np.einsum("ij,ij->i", between, between) < self.pair_bound_sq_m2)
        if len(near):
            ends_a, ends_b = points[self.pair_a[near]], points[self.pair_b[near]]
            distance = segment_distances_m(ends_a[:, 0], ends_a[:, 1], ends_b[:, 0], ends_b[:, 1])
            near = near[distance - self.pair_radius_m[near] < self.select_m]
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
    the per-frame selection's few pairs: every dot product from one batched Gram matrix, about a fifth of the numpy
    calls of ``wbdata.robot.collision_geometry.closest_points_segments`` (which also returns the points and treats
    each degenerate case apart); a point segment (a sphere) is a segment of length ~0 here (its parameter is 0).
    """
    vectors = np.stack([p1 - p0, q1 - q0, p0 - q0], axis=1)  # (N, 3 vectors, 3): d1, d2, r
    gram = vectors @ vectors.transpose(0, 2, 1)
    a = np.maximum(gram[:, 0, 0], 1e-18)
    e = np.maximum(gram[:, 1, 1], 1e-18)
    b, c, f = gram[:, 0, 1], gram[:, 0, 2], gram[:, 1, 2]
    # (np.minimum/np.maximum: np.clip costs several times more on small arrays. Parallel segments, denom ~ 0: any
    # first s in [0, 1] gives the right distance after the clamped t and the re-clamped s.)
    denom = np.maximum(a * e - b * b, 1e-30)
    s = np.minimum(np.maximum((b * f - c * e) / denom, 0.0), 1.0)
    t = np.minimum(np.maximum((b * s + f) / e, 0.0), 1.0)
    s = np.minimum(np.maximum((b * t - c) / a, 0.0), 1.0)
    # |r + s d1 - t d2|^2 from the Gram matrix
    squared = gram[:, 2, 2] + s * s * a + t * t * e + 2.0 * (s * c - t * f - s * t * b)
    return np.sqrt(np.maximum(squared, 0.0))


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
