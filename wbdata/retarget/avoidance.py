"""Self-collision avoidance of the retargeting IK: separation rows for the shape pairs near contact.

Geometry: the robot's embedded convex hulls and primitive shapes (``wbdata.robot.collision_geometry
.body_collision_shapes``: within ~3 mm of the official collision meshes, enclosing them), added to the placo robot's
(pinocchio) collision model as coal shapes and read back as arrays (``wbdata.retarget.convex_distance``), and its
list of link pairs that can touch (``wbdata.robot.collision_pairs``). Two levels, so that each QP step evaluates
only the few pairs that matter:

- :meth:`HullAvoidance.select`, once per frame at the warm start (every step of the first frame): the shape pairs
  of listed link pairs closer than ``select_m`` (compiled GJK, after a bound by enclosing spheres) become the
  frame's near pairs. ``select_m`` is twice ``trigger_m``, so a pair that closes in during the frame's steps is
  still among them.
- at each QP step of a frame with near pairs, each closer than ``trigger_m`` gets the linearised row
  ``d + n^T (J_b(p_b) - J_a(p_a)) dq >= margin_m`` of placo's ``AvoidSelfCollisionsConstraint``: inside the
  compiled step (``wbdata.retarget.qp_step.SeparationPairs``), or placo's own constraint on the collision model
  holding the near pairs (:meth:`HullAvoidance.use_in_placo`) for the steps placo solves. A frame with no near pair
  holds no row at all.

placo's constraint over all pairs (its intended use) evaluates every pair at every step: on the G1's 576
official-mesh pairs that made the IK ~35x slower. The IK also calls this only on the frames that need it (see
``wbdata.retarget.ik``).

Units: metres.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pinocchio as pin
import placo

from wbdata.retarget.config import SelfCollisionConfig
from wbdata.retarget.convex_distance import ConvexShapes, PairSearch, close_pairs, shape_poses
from wbdata.retarget.qp_step import KinematicTree, SeparationPairs, _joint_poses
from wbdata.robot.collision_geometry import CollisionHulls, body_collision_shapes
from wbdata.robot.collision_pairs import CollisionPairs
from wbdata.robot.description import RobotDescription


class HullAvoidance:
    """The robot's exact collision shapes in its placo collision model and as compiled arrays, and its shape pairs
    near contact in the current configuration (the frame's near pairs)."""

    def __init__(
        self,
        robot: placo.RobotWrapper,
        hulls: CollisionHulls,
        pairs: CollisionPairs,
        settings: SelfCollisionConfig,
        description: RobotDescription,
    ):
        """Adds the exact shapes (hulls, primitives) of the links of the listed pairs (less ``settings
        .excluded_pairs``) to ``robot.collision_model``, which must hold no geometry."""
        excluded = set(settings.excluded_pairs)
        kept = tuple(p for p in pairs.link_pairs if p not in excluded)
        self.robot = robot
        self.settings = settings
        self.select_m = 2.0 * settings.trigger_m
        model, geometry_model = robot.model, robot.collision_model
        if geometry_model.ngeoms:
            raise ValueError("HullAvoidance: the robot's collision model already holds geometry")
        links = tuple(dict.fromkeys(link for pair in kept for link in pair))
        objects_of_link: dict[str, list[int]] = {}
        for link, entries in body_collision_shapes(description, hulls, links).items():
            frame_id = model.getFrameId(link)
            frame = model.frames[frame_id]
            for k, (shape, pose) in enumerate(entries):
                index = geometry_model.addGeometryObject(
                    pin.GeometryObject(
                        f"{link}_collision_{k}",
                        int(frame.parentJoint),
                        int(frame_id),
                        frame.placement * pin.SE3(pose),
                        shape,
                    )
                )
                objects_of_link.setdefault(link, []).append(index)
        self.shapes = ConvexShapes.of_geometry_model(geometry_model)
        #: (P, 2) the shape pairs of the kept link pairs: the candidates of every selection
        self.candidates = np.array(
            sorted(
                (min(i, j), max(i, j))
                for a, b in kept
                for i in objects_of_link.get(a, ())
                for j in objects_of_link.get(b, ())
            ),
            dtype=np.int64,
        ).reshape(-1, 2)
        self._tree = KinematicTree.of_model(model, ())
        #: the selections' search state (reset per solve)
        self.search = PairSearch.of(self.shapes, len(self.candidates))
        self.separation = SeparationPairs(
            self.shapes,
            self.candidates,
            np.zeros(0, dtype=np.int64),
            self.search.directions,
            self.search.hints,
            settings.margin_m,
            settings.trigger_m,
            settings.weight,
        )
        self._placo_pairs: np.ndarray | None = None  # the near pairs the collision model holds

    def select(self) -> int:
        """Make the shape pairs within ``select_m`` in the robot's current configuration the near pairs (see the
        module docstring); how many."""
        close = close_pairs_at(
            self._tree.arrays(),
            np.asarray(self.robot.state.q, dtype=np.float64),
            self.shapes.arrays(),
            self.candidates,
            self.search.arrays(),
            self.select_m,
        )
        self.separation = dataclasses.replace(self.separation, near=np.flatnonzero(close))
        return len(self.separation.near)

    def near_frames(self, q: np.ndarray, threshold_m: float) -> np.ndarray:
        """(T,) bool: the frames of a trajectory ``q`` ((T, nq) placo configurations) where some candidate pair is
        closer than ``threshold_m`` (the frames the IK solves again). Each frame's searches start from the frame
        before's."""
        return _near_frames(
            self._tree.arrays(),
            np.ascontiguousarray(q, dtype=np.float64),
            self.shapes.arrays(),
            self.candidates,
            PairSearch.of(self.shapes, len(self.candidates)).arrays(),
            float(threshold_m),
        )

    def reset(self) -> None:
        """Forget the distance searches' state (a solve starts from none: its output depends on its input only)."""
        self.search.reset()

    def use_in_placo(self) -> None:
        """Make the near pairs the collision model's pairs (placo's constraint evaluates those)."""
        near = self.candidates[self.separation.near]
        if self._placo_pairs is not None and np.array_equal(near, self._placo_pairs):
            return
        geometry_model = self.robot.collision_model
        geometry_model.removeAllCollisionPairs()
        for i, j in near.tolist():
            geometry_model.addCollisionPair(pin.CollisionPair(i, j))
        self._placo_pairs = near


@numba.njit(cache=True)
def close_pairs_at(tree, q, shapes, candidates, search, threshold):
    """:func:`wbdata.retarget.convex_distance.close_pairs` of the ``candidates`` at configuration ``q`` ((nq,)
    placo's) of the tree (``KinematicTree.arrays``): the shapes posed with the floating base at the origin, since
    distances between the robot's shapes do not depend on it and each shape then moves between calls only as far as
    the joints move it (the bound ``close_pairs`` skips pairs by)."""
    base = q.copy()
    base[:7] = 0.0
    base[6] = 1.0
    joint_rotation, joint_origin, _ = _joint_poses(tree[0], tree[1], tree[2], tree[3], tree[4], base)
    shape_rotation, shape_origin = shape_poses(joint_rotation, joint_origin, shapes)
    return close_pairs(shapes, shape_rotation, shape_origin, candidates, search, threshold)


@numba.njit(cache=True)
def _near_frames(tree, q, shapes, candidates, search, threshold):
    """:meth:`HullAvoidance.near_frames`, compiled (one call for the trajectory; ``search``: a fresh
    ``PairSearch``'s arrays)."""
    near = np.zeros(q.shape[0], dtype=np.bool_)
    for t in range(q.shape[0]):
        near[t] = close_pairs_at(tree, q[t], shapes, candidates, search, threshold).any()
    return near
