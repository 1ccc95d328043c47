"""Self-collision avoidance of the retargeting IK: placo's constraint on the shape pairs near contact.

Geometry: the robot's embedded convex hulls and primitive shapes (``wbdata.robot.collision_geometry
.body_collision_shapes``: within ~3 mm of the official collision meshes, enclosing them), added to the placo robot's
(pinocchio) collision model as coal shapes, and its list of link pairs that can touch
(``wbdata.robot.collision_pairs``). Two levels, so that each QP step evaluates only the few pairs that matter:

- :meth:`HullAvoidance.select`, once per frame at the warm start: MuJoCo's collision pipeline on the same shapes
  (:class:`wbdata.retarget.clearance.ClearanceCheck`, margin ``select_m``: its broad phase drops the far pairs in C,
  its narrow phase gives the exact distance of the rest) names the shape pairs of listed link pairs closer than
  ``select_m``; those become the collision model's only pairs. ``select_m`` is twice ``trigger_m``, so a pair that
  closes in during the frame's steps is still among them. The model's pairs are rebuilt only when the set changes.
- at each QP step of a frame with near pairs, placo's ``AvoidSelfCollisionsConstraint`` (C++: coal's exact signed
  distances of those pairs, and for each closer than ``trigger_m`` the linearised row
  ``d + n^T (J_b(p_b) - J_a(p_a)) dq >= margin_m``). A frame with no near pair holds no constraint at all.

placo's constraint over all pairs (its intended use) evaluates every pair at every step: on the G1's 576
official-mesh pairs that made the IK ~35x slower. The IK also calls this only on the frames that need it (see
``wbdata.retarget.ik``).

Units: metres.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import placo

from wbdata.retarget.clearance import ClearanceCheck, mujoco_qpos_index
from wbdata.retarget.config import SelfCollisionConfig
from wbdata.robot.collision_geometry import CollisionHulls, body_collision_shapes
from wbdata.robot.collision_pairs import CollisionPairs
from wbdata.robot.description import RobotDescription


class HullAvoidance:
    """The robot's exact collision shapes in its placo collision model, and its shape pairs near contact in the
    current configuration (found by MuJoCo on the same shapes) as the model's pairs."""

    def __init__(
        self,
        robot: placo.RobotWrapper,
        hulls: CollisionHulls,
        pairs: CollisionPairs,
        settings: SelfCollisionConfig,
        description: RobotDescription,
        q_index: np.ndarray,
        check: ClearanceCheck,
    ):
        """Adds the exact shapes (hulls, primitives) of the links of the listed pairs to ``robot.collision_model``
        (which must hold no geometry). ``check``: the clearance check of the same pairs (``ClearanceCheck.of_pairs``
        with ``settings.excluded_pairs``) at any threshold, whose model is reused."""
        excluded = set(settings.excluded_pairs)
        kept = tuple(p for p in pairs.link_pairs if p not in excluded)
        self.robot = robot
        self.select_m = 2.0 * settings.trigger_m
        self.near_check = check.with_threshold(self.select_m)
        model, geometry_model = robot.model, robot.collision_model
        if geometry_model.ngeoms:
            raise ValueError("HullAvoidance: the robot's collision model already holds geometry")
        self._qpos_from_q = mujoco_qpos_index(q_index, model.nq)
        # the exact shapes of every link of a kept pair, each under the name of the same shape's MuJoCo geom
        # (wbdata.robot.mjcf: "<link>_collision_hull_<k>" for the k-th hull, "<link>_collision_<i>" for the i-th
        # collision geometry of the description's link, a primitive), so that MuJoCo's contacts map onto them
        mj_model = self.near_check.model
        self._geometry_of_geom = np.full(mj_model.ngeom, -1, dtype=np.int64)  # MuJoCo geom -> collision object
        links = tuple(dict.fromkeys(link for pair in kept for link in pair))
        for link, entries in body_collision_shapes(description, hulls, links).items():
            frame_id = model.getFrameId(link)
            frame = model.frames[frame_id]
            names = [f"{link}_collision_hull_{k}" for k in range(len(hulls.hulls_of(link)))]
            names += [
                f"{link}_collision_{i}" for i, g in enumerate(description.link(link).collisions) if g.type != "mesh"
            ]
            for name, (shape, pose) in zip(names, entries, strict=True):
                index = geometry_model.addGeometryObject(
                    pin.GeometryObject(
                        name, int(frame.parentJoint), int(frame_id), frame.placement * pin.SE3(pose), shape
                    )
                )
                self._geometry_of_geom[mj_model.geom(name).id] = index
        self.near: tuple[tuple[int, int], ...] = ()  # the collision model's pairs now (collision object indices)

    def select(self) -> int:
        """Make the shape pairs near contact in the robot's current configuration the collision model's pairs (see
        the module docstring); how many."""
        geoms, _ = self.near_check.contacts(self.robot.state.q[self._qpos_from_q])
        objects = self._geometry_of_geom[geoms].tolist()  # (a few pairs: Python sets beat numpy's unique here)
        near = tuple(sorted({(min(i, j), max(i, j)) for i, j in objects if i >= 0 and j >= 0}))
        if near != self.near:
            geometry_model = self.robot.collision_model
            geometry_model.removeAllCollisionPairs()
            for i, j in near:
                geometry_model.addCollisionPair(pin.CollisionPair(i, j))
            self.near = near
        return len(near)
