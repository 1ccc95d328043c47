"""Self-collision avoidance of the retargeting IK: placo's constraint on the link pairs near contact.

Geometry: the robot's embedded convex hulls and primitive shapes (``wbdata.robot.collision_geometry
.body_collision_shapes``: within ~3 mm of the official collision meshes, enclosing them), added to the placo robot's
(pinocchio) collision model as coal convex shapes, its list of link pairs that can touch
(``wbdata.robot.collision_pairs``), and its capsules (which enclose the hulls) as the cheap conservative pre-filter.
Two levels, so that a frame far from any contact costs one cheap test:

- :meth:`HullAvoidance.select`, once per frame at the warm start: the link poses from MuJoCo's forward
  kinematics of the same model (one call, every body's pose as one array: reading 30 poses from placo one by one
  cost 4x more), then every capsule's bounding sphere (centre the segment's midpoint, radius half its length plus its
  radius) bounds each capsule pair's distance from below; the few pairs whose bound is under ``select_m`` get their
  capsule distance (segment closest points). The link pairs of those under ``select_m`` (a superset of the link
  pairs whose hulls are that close: a capsule encloses its link's hulls) then have their hull pairs tested exactly
  (coal's collision test with a security margin of ``select_m``), and those closer than ``select_m`` become the
  collision model's only pairs: the capsules read pairs near their joints (torso | upper arm, wrist roll | yaw)
  centimetres closer than they are, and each far pair left in the model would cost placo a distance per QP step.
  ``select_m`` is twice ``trigger_m``, so a pair that closes in during the frame's steps is still among them. The
  model's pairs are rebuilt only when the selected set changes.
- at each QP step of a frame with near pairs, placo's ``AvoidSelfCollisionsConstraint`` (C++: coal's exact signed
  distances of those hull pairs, and for each closer than ``trigger_m`` the linearised row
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
from wbdata.robot.collision_geometry import CollisionCapsules, CollisionHulls, body_collision_shapes
from wbdata.robot.collision_pairs import CollisionPairs
from wbdata.robot.description import RobotDescription
from wbdata.robot.mjcf import build_model


class HullAvoidance:
    """The robot's exact collision shapes in its placo collision model, and its link pairs near contact in the
    current configuration (picked on the capsules) as the model's pairs."""

    def __init__(
        self,
        robot: placo.RobotWrapper,
        capsules: CollisionCapsules,
        hulls: CollisionHulls,
        pairs: CollisionPairs,
        settings: SelfCollisionConfig,
        description: RobotDescription,
        q_index: np.ndarray,
    ):
        """Adds the exact shapes (hulls, primitives) of the links of the listed pairs to ``robot.collision_model``
        (which must hold no geometry); the capsules only pick the near pairs."""
        excluded = set(settings.excluded_pairs)
        kept = tuple(p for p in pairs.link_pairs if p not in excluded)
        self.link_pairs = kept
        cap_a, cap_b = CollisionPairs(kept, np.zeros(len(kept)), pairs.path).capsule_pairs(capsules)
        # owner of each capsule pair: its link pair (capsule_pairs lists a pair's capsule pairs together, in order)
        per_pair = [len(capsules.capsules_of(a)) * len(capsules.capsules_of(b)) for a, b in kept]
        self.pair_link_pair = np.repeat(np.arange(len(kept)), per_pair)
        used = np.union1d(cap_a, cap_b)
        self.link_names = tuple(dict.fromkeys(capsules.link_names[i] for i in used))
        index = {int(c): k for k, c in enumerate(used)}  # capsule index -> row of the per-capsule arrays
        self.robot = robot
        self.trigger_m = settings.trigger_m
        self.select_m = 2.0 * settings.trigger_m
        self.pair_a = np.array([index[int(c)] for c in cap_a], dtype=np.int64)  # (P,) capsule rows
        self.pair_b = np.array([index[int(c)] for c in cap_b], dtype=np.int64)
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
            raise ValueError("HullAvoidance: the robot's collision model already holds geometry")
        # the exact shapes of every link of a kept pair, and each link pair's geometry pairs (every shape of one
        # link against every shape of the other)
        links = tuple(dict.fromkeys(link for pair in kept for link in pair))
        geometries: dict[str, list[int]] = {}
        for link, entries in body_collision_shapes(description, hulls, links).items():
            frame_id = model.getFrameId(link)
            frame = model.frames[frame_id]
            geometries[link] = []
            for shape, pose in entries:
                geometries[link].append(
                    geometry_model.addGeometryObject(
                        pin.GeometryObject(
                            f"{link}_shape_{len(geometries[link])}",
                            int(frame.parentJoint),
                            int(frame_id),
                            frame.placement * pin.SE3(pose),
                            shape,
                        )
                    )
                )
        # the same shapes with every hull pair of every kept link pair, for the selection's exact distances
        self._exact_model = pin.GeometryModel(geometry_model)
        self.geometry_pairs: list[tuple[int, ...]] = []  # per kept link pair, its pair indices in _exact_model
        for a, b in kept:
            first = len(self._exact_model.collisionPairs)
            for i in geometries[a]:
                for j in geometries[b]:
                    self._exact_model.addCollisionPair(pin.CollisionPair(int(i), int(j)))
            self.geometry_pairs.append(tuple(range(first, len(self._exact_model.collisionPairs))))
        self._exact_data = self._exact_model.createData()
        for request in self._exact_data.collisionRequests:  # "closer than select_m": GJK stops once it is decided
            request.security_margin = self.select_m
            request.enable_contact = False
        self._pin_data = model.createData()
        self.near: tuple[int, ...] = ()  # _exact_model pair indices: the collision model's pairs now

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
        """Make the hull pairs near contact in the robot's current configuration the collision model's pairs (see
        the module docstring); how many."""
        points = self._capsule_points_world_m()
        between = points[self.pair_a, 2] - points[self.pair_b, 2]
        candidates = np.flatnonzero(np.einsum("ij,ij->i", between, between) < self.pair_bound_sq_m2)
        near: tuple[int, ...] = ()
        if len(candidates):
            ends_a, ends_b = points[self.pair_a[candidates]], points[self.pair_b[candidates]]
            distance = segment_distances_m(ends_a[:, 0], ends_a[:, 1], ends_b[:, 0], ends_b[:, 1])
            owners = self.pair_link_pair[candidates[distance - self.pair_radius_m[candidates] < self.select_m]]
            link_pairs = np.flatnonzero(np.bincount(owners, minlength=len(self.link_pairs)))
            if len(link_pairs):
                # which of those link pairs' hull pairs are closer than select_m (coal's collision test with that
                # security margin, about half the cost of a distance): the capsules read pairs near their joints
                # (torso | upper arm) centimetres closer than they are
                exact, data = self._exact_model, self._exact_data
                pin.updateGeometryPlacements(self.robot.model, self._pin_data, exact, data, self.robot.state.q)
                near = tuple(
                    k for p in link_pairs for k in self.geometry_pairs[p] if pin.computeCollision(exact, data, k)
                )
        if near != self.near:
            geometry_model, pairs = self.robot.collision_model, self._exact_model.collisionPairs
            geometry_model.removeAllCollisionPairs()
            for k in near:
                geometry_model.addCollisionPair(pairs[k])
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
