"""MuJoCo contacts between chosen body pairs of a robot model closer than a threshold: which poses come near contact.

The model is ``wbdata.robot.mjcf``'s (official meshes or the embedded hulls and primitives), every geom's margin
set to half the threshold (a pair's margin is the sum of its geoms') so that a contact reports any pair closer than
it, with its distance; MuJoCo's broad phase drops the far pairs in C. The quality report's self-penetration check
(``wbdata.retarget.collision``) runs on it, and :meth:`ClearanceCheck.of_pairs` builds it on the IK's own shapes
and pairs: the independent reference its tests hold the IK's compiled check (``wbdata.retarget.avoidance``) to.

Units: metres; a distance is a MuJoCo contact's ``dist`` (negative: overlap depth).
"""

from __future__ import annotations

import mujoco
import numpy as np

from wbdata.robot.collision_pairs import CollisionPairs
from wbdata.robot.description import RobotDescription
from wbdata.robot.mjcf import build_spec


class ClearanceCheck:
    """MuJoCo contacts between chosen body pairs of a robot model closer than a threshold (not thread-safe).

    Args:
        model: a model of ``wbdata.robot.mjcf`` (qpos: [pelvis xyz (m), pelvis quat wxyz, joints (rad, SDK order)]);
            its geom margins are set to half the threshold (a pair's margin is the sum of its two geoms').
        checked: (nbody, nbody) bool, symmetric: the body pairs that count.
        threshold_m: pairs closer than this are reported, m (0: overlapping pairs only).
    """

    def __init__(self, model: mujoco.MjModel, checked: np.ndarray, threshold_m: float):
        if not threshold_m >= 0:
            raise ValueError(f"threshold_m: expected >= 0, got {threshold_m}")
        if checked.shape != (model.nbody, model.nbody):
            raise ValueError(f"checked: expected ({model.nbody}, {model.nbody}), got {checked.shape}")
        self.threshold_m = float(threshold_m)
        self.model = model
        # a geom pair's margin is the sum of its geoms' (MuJoCo 4: a contact's includemargin), so each geom gets
        # half the threshold: a whole threshold each made the narrow phase test pairs up to twice as far apart
        self.model.geom_margin[:] = 0.5 * self.threshold_m
        self.data = mujoco.MjData(self.model)
        self.checked = checked
        self.num_joints = model.nq - 7

    @classmethod
    def of_pairs(
        cls,
        description: RobotDescription,
        pairs: CollisionPairs,
        excluded_pairs: tuple[tuple[str, str], ...],
        threshold_m: float,
    ) -> ClearanceCheck:
        """The check of the link pairs ``pairs`` less ``excluded_pairs`` on the embedded hulls of ``description``
        (whatever ``$WBDATA_ROBOTS`` says): the IK's shapes and pairs."""
        excluded = set(excluded_pairs)
        kept = {frozenset(p) for p in pairs.link_pairs if p not in excluded}
        spec = build_spec(description, embedded_geometry=True)
        # every other body pair is excluded from MuJoCo's pipeline, so that pairs in contact by design (the torso
        # and the pelvis at the waist, whose penetration depth costs the most to compute) never reach its narrow
        # phase
        names = [b.name for b in spec.bodies if b.name != "world"]
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                if frozenset((a, b)) not in kept:
                    spec.add_exclude(bodyname1=a, bodyname2=b)
        model = spec.compile()
        checked = np.zeros((model.nbody, model.nbody), dtype=bool)
        for a, b in (tuple(p) for p in kept):
            i, j = model.body(a).id, model.body(b).id
            checked[i, j] = checked[j, i] = True
        return cls(model, checked, threshold_m)

    def closest(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The closest checked pair of each frame: (T,) its distance, m (+inf where none is under the threshold),
        and (T, 2) its MuJoCo geom ids (-1 where none).

        Args:
            qpos: (T, 7 + J) MuJoCo configurations.
        """
        qpos = np.atleast_2d(np.asarray(qpos, dtype=np.float64))
        if qpos.shape[1] != 7 + self.num_joints:
            raise ValueError(f"qpos: expected (T, {7 + self.num_joints}), got {qpos.shape}")
        model, data, checked, threshold = self.model, self.data, self.checked, self.threshold_m
        body = model.geom_bodyid
        distance = np.full(len(qpos), np.inf)
        pair = np.full((len(qpos), 2), -1, dtype=np.int64)
        for t, q in enumerate(qpos):  # MuJoCo's collision pipeline is per pose (~20-50 us for the G1)
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            if data.ncon == 0:
                continue
            geoms, dist = data.contact.geom, data.contact.dist
            counted = np.flatnonzero(checked[body[geoms[:, 0]], body[geoms[:, 1]]] & (dist < threshold))
            if len(counted):
                k = counted[np.argmin(dist[counted])]
                distance[t], pair[t] = dist[k], geoms[k]
        return distance, pair

    def min_distance_m(self, qpos: np.ndarray) -> np.ndarray:
        """(T,) the least distance of a checked pair in each frame, m; +inf where none is under the threshold."""
        return self.closest(qpos)[0]
