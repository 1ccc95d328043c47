"""Self-penetration of G1 poses, checked with MuJoCo's collision detection.

The MuJoCo model is the one ``wbdata.robot.mjcf`` builds from the embedded description. Its collision geometry is
the official one when the official description directory is given (argument or ``$WBDATA_ROBOTS``, see
``wbdata.robot.urdf.resolve_mesh_dir``: the meshes, which MuJoCo collides as convex hulls, as the official MJCF
does), else the embedded convex hulls (``wbdata.robot.collision_geometry``), which enclose the official hulls and
reach at most a few mm (each hull's ``margin_m``) outside them: they never miss an overlap of the meshes and read
an overlap at most the two margins deeper.

Adjacent bodies are never counted: MuJoCo already skips parent-child pairs, and we also skip a body and its
nearest ancestor *that has collision geometry* (the torso and the pelvis, whose waist links between them carry no
geometry, touch by design at the waist joint). Every other pair counts, including the left and right feet; none
of them overlaps in the zero pose, on the meshes or on the embedded hulls (tests/retarget/test_collision.py).

Per frame: ``mj_kinematics`` + ``mj_collision`` (about 25 us for the G1; ``wbdata.retarget.clearance``), then the
deepest penetration among the counted pairs. ``stride`` checks every k-th frame only (the result says which frames were checked).

Units: metres; a penetration depth is ``-dist`` of a MuJoCo contact (positive = overlapping).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from wbdata.retarget.clearance import ClearanceCheck
from wbdata.robot.collision_geometry import g1_collision_hulls
from wbdata.robot.description import RobotDescription, g1
from wbdata.robot.mjcf import build_model
from wbdata.robot.urdf import resolve_mesh_dir

#: Values of :attr:`SelfCollisionChecker.geometry`.
EMBEDDED_HULLS = "embedded_hulls"
OFFICIAL_MESHES = "official_meshes"


@dataclass(frozen=True)
class SelfPenetration:
    """Deepest self-penetration of each checked frame.

    Attributes:
        frame_indices: (F,) int, the frames checked (every ``stride``-th frame of the motion).
        depth_m: (F,) deepest penetration among counted body pairs, m; 0 where nothing overlaps.
        pair: (F,) names of the two bodies of that deepest penetration, or None where nothing overlaps.
        stride: the checking stride.
    """

    frame_indices: np.ndarray
    depth_m: np.ndarray
    pair: tuple[tuple[str, str] | None, ...]
    stride: int

    def frames_deeper_than(self, threshold_m: float) -> np.ndarray:
        """(F,) bool: checked frames with a penetration deeper than ``threshold_m``."""
        return self.depth_m > threshold_m

    def pair_counts(self, threshold_m: float) -> dict[str, int]:
        """'body_a|body_b' -> number of checked frames where that pair is the deepest one beyond the threshold."""
        counts: dict[str, int] = {}
        for deep, pair in zip(self.frames_deeper_than(threshold_m), self.pair):
            if deep and pair is not None:
                key = "|".join(pair)
                counts[key] = counts.get(key, 0) + 1
        return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def excluded_body_pairs(model: mujoco.MjModel) -> np.ndarray:
    """(nbody, nbody) bool: pairs never counted (parent-child, and body-to-nearest-geometric-ancestor)."""
    has_geometry = np.zeros(model.nbody, dtype=bool)
    colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    has_geometry[model.geom_bodyid[colliding]] = True
    excluded = np.zeros((model.nbody, model.nbody), dtype=bool)
    for body in range(1, model.nbody):
        parent = int(model.body_parentid[body])
        excluded[body, parent] = excluded[parent, body] = True
        ancestor = parent
        while ancestor > 0 and not has_geometry[ancestor]:
            ancestor = int(model.body_parentid[ancestor])
        excluded[body, ancestor] = excluded[ancestor, body] = True
    np.fill_diagonal(excluded, True)
    return excluded


class SelfCollisionChecker:
    """MuJoCo self-collision queries on one robot model (build once, query many motions; not thread-safe).

    Args:
        official_dir: the official G1 description directory (with ``meshes/``); None reads ``$WBDATA_ROBOTS``, and
            without one the embedded hulls are collided.
        description: the robot (default: the packaged G1 without hands).

    Attributes:
        geometry: :data:`OFFICIAL_MESHES` or :data:`EMBEDDED_HULLS`, what the model collides.
        note: what to know about that geometry ("" for the official meshes).
        excluded: (nbody, nbody) bool, the pairs never counted.

    Raises:
        FileNotFoundError: a configured directory lacks the meshes.
    """

    def __init__(self, official_dir: str | Path | None = None, description: RobotDescription | None = None):
        self.geometry = EMBEDDED_HULLS if resolve_mesh_dir(official_dir) is None else OFFICIAL_MESHES
        self.note = ""
        if self.geometry == EMBEDDED_HULLS:
            slack = g1_collision_hulls().max_margin_m
            self.note = (
                "checked on the embedded convex hulls, which enclose the official collision meshes' hulls: an overlap "
                f"of the meshes is never missed, and depths read at most {2 * slack * 1e3:.0f} mm deeper (set "
                "$WBDATA_ROBOTS for the meshes)"
            )
        self.description = description or g1()
        self.model = build_model(self.description, official_dir=official_dir)
        self.excluded = excluded_body_pairs(self.model)
        self._overlaps = ClearanceCheck(self.model, ~self.excluded, 0.0)
        self.data = self._overlaps.data
        self.body_names = tuple(self.model.body(i).name for i in range(self.model.nbody))
        self.num_joints = len(self.description.actuated_joints)

    def penetration(
        self,
        root_pos_world_m: np.ndarray,
        root_quat_world_wxyz: np.ndarray,
        joint_pos_rad: np.ndarray,
        *,
        stride: int = 1,
    ) -> SelfPenetration:
        """Deepest self-penetration of every ``stride``-th frame.

        Args:
            root_pos_world_m: (T, 3) pelvis position, m.
            root_quat_world_wxyz: (T, 4) pelvis orientation, unit wxyz.
            joint_pos_rad: (T, J) joint positions, rad, in the description's actuated (SDK) order.
        """
        if stride < 1:
            raise ValueError(f"stride: expected >= 1, got {stride}")
        pos = np.atleast_2d(np.asarray(root_pos_world_m, dtype=np.float64))
        quat = np.atleast_2d(np.asarray(root_quat_world_wxyz, dtype=np.float64))
        q = np.atleast_2d(np.asarray(joint_pos_rad, dtype=np.float64))
        if (
            pos.shape[1:] != (3,)
            or quat.shape[1:] != (4,)
            or q.shape[1:] != (self.num_joints,)
            or not len(pos) == len(quat) == len(q)
        ):
            raise ValueError(
                f"expected (T, 3), (T, 4), (T, {self.num_joints}); got {pos.shape}, {quat.shape}, {q.shape}"
            )
        frames = np.arange(0, len(q), stride)
        distance, geoms = self._overlaps.closest(np.concatenate([pos, quat, q], axis=1)[frames])
        overlapping = np.isfinite(distance)
        depth = np.where(overlapping, -distance, 0.0)
        bodies = self.model.geom_bodyid[np.maximum(geoms, 0)]
        pairs = tuple(
            tuple(sorted((self.body_names[a], self.body_names[b]))) if hit else None
            for hit, (a, b) in zip(overlapping, bodies.tolist())
        )
        return SelfPenetration(frames, depth, pairs, stride)


@lru_cache(maxsize=4)
def _cached_checker(mesh_dir: Path | None) -> SelfCollisionChecker:
    return SelfCollisionChecker(mesh_dir.parent if mesh_dir is not None else None)


def self_collision_checker(official_dir: str | Path | None = None) -> SelfCollisionChecker:
    """A cached :class:`SelfCollisionChecker` of the G1: on the official meshes when an official directory is
    configured (argument or ``$WBDATA_ROBOTS``; building one loads the meshes: ~2 s), else on the embedded hulls.
    """
    return _cached_checker(resolve_mesh_dir(official_dir))
