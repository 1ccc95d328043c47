"""Retarget configs (``schemas/retarget/*.yaml``, kind ``wbdata.retarget_config``): load, validate, select by source.

A config is data: which human joint drives which G1 frame with which costs per IK stage and which offsets, how the
human is scaled per body group, which targets are the feet, the standing pose the first frame starts from and the
solver settings. Adding a capture source or changing a mapping is adding or editing a file. The meaning of every
key is documented at the top of ``schemas/retarget/smpl24_pico.yaml``.

Every error is a :class:`~wbdata.errors.SchemaError` naming the file and the bad key (``targets[3].frame``).
:attr:`RetargetConfig.sha256` hashes the parsed content (not the YAML text), so comments and formatting do not
change it; it is recorded with every retarget.
"""

from __future__ import annotations

import hashlib
import json
import dataclasses
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from wbdata.errors import SchemaError
from wbdata.robot.description import RobotDescription, g1
from wbdata.rotations import euler_to_matrix, matrix_to_quat_wxyz
from wbdata.schema import SchemaChecker, load_yaml, schemas_root
from wbdata.skeleton import smpl24

CONFIG_KIND = "wbdata.retarget_config"
CONFIG_VERSION = 1
CONFIG_DIR = "retarget"

_TOP_KEYS = {
    "schema",
    "version",
    "name",
    "description",
    "applies_to",
    "robot",
    "scaling",
    "targets",
    "target_filter",
    "feet",
    "initial_pose",
    "solver",
}


@dataclass(frozen=True)
class TargetEntry:
    """One IK task: a G1 frame tracking a human joint.

    Attributes:
        frame: G1 frame name (link or extra frame of the embedded model).
        human_joint: SMPL-24 joint name.
        position_cost: (S,) GMR-style position cost per IK stage, 1/m (QP weight = cost^2); 0 = not tracked.
        orientation_cost: (S,) orientation cost per stage, 1/rad.
        rotation_offset_wxyz: (4,) right-multiplied rotation offset: q_target = q_human (x) q_offset.
        position_offset_m: (3,) offset in the (offset) target frame, m: p_target = p + R(q_target) @ offset.
    """

    frame: str
    human_joint: str
    position_cost: tuple[float, ...]
    orientation_cost: tuple[float, ...]
    rotation_offset_wxyz: tuple[float, float, float, float]
    position_offset_m: tuple[float, float, float]


SCALING_METHODS = ("subject_height", "segment_lengths")
#: ``solver.warm_start`` values (absent = ``previous``): where a warm frame's IK iterations start (wbdata/retarget/ik.py).
WARM_STARTS = ("previous", "constant_velocity")


@dataclass(frozen=True)
class ScalingConfig:
    """Per-group scaling of the human (see :mod:`wbdata.retarget.scaling`).

    Attributes:
        method: ``subject_height`` (GMR: a nominal scale per group times nominal / subject height) or
            ``segment_lengths`` (robot chain length / the subject's own chain length, per group).
        root_group: group whose scale scales the root (pelvis) position about the world origin.
        joint_group: every non-root SMPL-24 joint -> the group of the bone from its parent to it.
        nominal_height_m: subject_height: height at which ``scale_at_nominal_height`` applies, m (else None).
        scale_at_nominal_height: subject_height: group -> robot/human length ratio at the nominal height.
        reference_chains: segment_lengths: group -> ((human joint chain), (robot frame chain)) pairs; the group's
            scale is the summed robot chain length over the summed human chain length.
        robot_reference_pose_rad: (29,) the G1 pose in which robot chain lengths are measured (its T-pose), rad.
    """

    method: str
    root_group: str
    joint_group: Mapping[str, str]
    nominal_height_m: float | None
    scale_at_nominal_height: Mapping[str, float] | None
    reference_chains: Mapping[str, tuple[tuple[tuple[str, ...], tuple[str, ...]], ...]] | None
    robot_reference_pose_rad: tuple[float, ...]

    @property
    def groups(self) -> tuple[str, ...]:
        return tuple(sorted(set(self.joint_group.values()) | {self.root_group}))


@dataclass(frozen=True)
class TargetFilterConfig:
    """Zero-phase low-pass of the scaled targets before contacts, locking and IK (mocap noise removal).

    Attributes:
        cutoff_hz: Butterworth cutoff, Hz (0 = no filtering).
        order: order of the one-way filter (run forwards and backwards).
    """

    cutoff_hz: float
    order: int


@dataclass(frozen=True)
class FeetConfig:
    """The foot targets and their contact handling.

    Attributes:
        left_frame, right_frame: G1 frames (among the targets) whose positions carry the feet.
        flatten_in_contact: keep only the heading of a planted foot's orientation target.
        flatten_blend_s: blend length into and out of the flattening, s.
    """

    left_frame: str
    right_frame: str
    flatten_in_contact: bool
    flatten_blend_s: float


@dataclass(frozen=True)
class SelfCollisionConfig:
    """placo's self-collision avoidance in the IK (``solver.self_collision``; see :mod:`wbdata.retarget.ik`).

    Attributes:
        enabled: add the constraint to every IK stage (needs the official collision meshes).
        margin_m: the closest points of a checked pair are kept at least this far apart, m (placo
            ``self_collisions_margin``).
        trigger_m: a pair is constrained in a QP step only while its distance is below this, m (placo
            ``self_collisions_trigger``; >= margin_m).
        weight: 0 = a hard constraint; > 0 = a soft one of this QP weight (kept feasible where the targets, the
            limits and the collision bounds conflict).
        excluded_pairs: ((link_a, link_b), ...) link pairs never checked, besides the adjacent ones.
    """

    enabled: bool
    margin_m: float
    trigger_m: float
    weight: float
    excluded_pairs: tuple[tuple[str, str], ...]


#: ``solver.self_collision`` absent: off (configs written before the option keep their meaning and hash).
SELF_COLLISION_OFF = SelfCollisionConfig(enabled=False, margin_m=0.0, trigger_m=0.0, weight=0.0, excluded_pairs=())


@dataclass(frozen=True)
class AdaptiveDampingConfig:
    """Per-frame adaptive damping of the warm-started IK iterations (``solver.adaptive_damping``; see
    :mod:`wbdata.retarget.ik`).

    Attributes:
        enabled: adapt the damping (off: every step uses ``damping``, the solver from before the option).
        reversal_factor: when a step points against the previous one (negative dot product: the iterate oscillates
            across a minimum, e.g. a straight knee asked to stretch further), the iterate moves to the midpoint of
            that step and the damping is multiplied by this (>= 1).
        recovery_factor: after a step that does not reverse, the damping is divided by this (>= 1), down to
            ``damping``.
        max_factor: the damping never exceeds ``damping`` times this (>= 1).
    """

    enabled: bool
    reversal_factor: float
    recovery_factor: float
    max_factor: float


#: ``solver.adaptive_damping`` absent: off (configs written before the option keep their meaning and hash).
ADAPTIVE_DAMPING_OFF = AdaptiveDampingConfig(enabled=False, reversal_factor=1.0, recovery_factor=1.0, max_factor=1.0)


@dataclass(frozen=True)
class SolverConfig:
    """placo KinematicsSolver settings (see :mod:`wbdata.retarget.ik`).

    Attributes:
        damping: Tikhonov weight on each step (placo regularization task), dimensionless like the QP weights.
        first_frame_lm_damping: Levenberg-Marquardt factor of the first frame's iterations: the step weight also grows
            by it * sum(cost^2 * error^2) (warm-started frames use plain damping).
        posture_cost: cost pulling the joints to the initial pose, 1/rad (0 = off).
        velocity_limit_scale: fraction (0, 1] of the model's joint speed limits the output may use.
        convergence_tol: stop iterating a stage when max |step| * (damping of that step / damping) < this (rad; m
            for base translation): the step the configured damping would take from there is at most that (the
            factor is 1 without adaptive damping).
        first_frame_max_iterations: per stage, from the standing pose.
        max_iterations_per_frame: (S,) per stage, warm-started frames.
        initial_joint_pos_rad: (29,) standing pose, rad, SDK order.
        self_collision: self-collision avoidance settings (off unless ``enabled``).
        adaptive_damping: per-frame adaptive damping of warm-started frames (off unless ``enabled``).
        warm_start: where each warm frame's iterations start: ``previous`` (the previous frame's solution) or
            ``constant_velocity`` (that solution moved on by the last frame-to-frame change, clipped to the frame's
            joint box).
    """

    damping: float
    first_frame_lm_damping: float
    posture_cost: float
    velocity_limit_scale: float
    convergence_tol: float
    first_frame_max_iterations: int
    max_iterations_per_frame: tuple[int, ...]
    initial_joint_pos_rad: tuple[float, ...]
    self_collision: SelfCollisionConfig = SELF_COLLISION_OFF
    adaptive_damping: AdaptiveDampingConfig = ADAPTIVE_DAMPING_OFF
    warm_start: str = "previous"


@dataclass(frozen=True)
class RetargetConfig:
    """A validated retarget config.

    Attributes:
        name: config id (the file stem of packaged configs).
        description: one line.
        path: the file it was loaded from.
        applies_to: ((format, skeleton or None), ...) sources it is the default for.
        robot: robot model name the frames belong to.
        scaling, targets, feet, solver: see the classes.
        sha256: hash of the canonical parsed content (:meth:`canonical`).
    """

    name: str
    description: str
    path: str
    applies_to: tuple[tuple[str, str | None], ...]
    robot: str
    scaling: ScalingConfig
    targets: tuple[TargetEntry, ...]
    target_filter: TargetFilterConfig
    feet: FeetConfig
    solver: SolverConfig
    sha256: str

    @property
    def num_stages(self) -> int:
        return len(self.targets[0].position_cost)

    @property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(t.frame for t in self.targets)

    def canonical(self) -> dict[str, Any]:
        """The content as plain JSON-able data with a fixed key order (what :attr:`sha256` hashes)."""
        return _canonical(
            self.name,
            self.description,
            self.applies_to,
            self.robot,
            self.scaling,
            self.targets,
            self.target_filter,
            self.feet,
            self.solver,
        )

    def stage_costs(self, stage: int) -> tuple[np.ndarray, np.ndarray]:
        """(K,) position costs and (K,) orientation costs of one stage (0-based)."""
        pos = np.array([t.position_cost[stage] for t in self.targets])
        ori = np.array([t.orientation_cost[stage] for t in self.targets])
        return pos, ori


def _canonical(name, description, applies_to, robot, scaling, targets, target_filter, feet, solver) -> dict[str, Any]:
    return {
        "schema": f"{CONFIG_KIND}/{CONFIG_VERSION}",
        "name": name,
        "description": description,
        "applies_to": [{"format": f, "skeleton": s} for f, s in applies_to],
        "robot": robot,
        "scaling": {
            "method": scaling.method,
            "root_group": scaling.root_group,
            "joint_group": dict(sorted(scaling.joint_group.items())),
            "nominal_height_m": scaling.nominal_height_m,
            "scale_at_nominal_height": (
                None
                if scaling.scale_at_nominal_height is None
                else dict(sorted(scaling.scale_at_nominal_height.items()))
            ),
            "reference_chains": (
                None
                if scaling.reference_chains is None
                else {
                    g: [{"human": list(h), "robot": list(r)} for h, r in chains]
                    for g, chains in sorted(scaling.reference_chains.items())
                }
            ),
            "robot_reference_pose_rad": list(scaling.robot_reference_pose_rad),
        },
        "targets": [
            {
                "frame": t.frame,
                "human": t.human_joint,
                "position_cost": list(t.position_cost),
                "orientation_cost": list(t.orientation_cost),
                "rotation_offset_wxyz": list(t.rotation_offset_wxyz),
                "position_offset_m": list(t.position_offset_m),
            }
            for t in targets
        ],
        "target_filter": {"cutoff_hz": target_filter.cutoff_hz, "order": target_filter.order},
        "feet": {
            "left": feet.left_frame,
            "right": feet.right_frame,
            "flatten_in_contact": feet.flatten_in_contact,
            "flatten_blend_s": feet.flatten_blend_s,
        },
        "solver": {
            "damping": solver.damping,
            "first_frame_lm_damping": solver.first_frame_lm_damping,
            "posture_cost": solver.posture_cost,
            "velocity_limit_scale": solver.velocity_limit_scale,
            "convergence_tol": solver.convergence_tol,
            "first_frame_max_iterations": solver.first_frame_max_iterations,
            "max_iterations_per_frame": list(solver.max_iterations_per_frame),
            "initial_joint_pos_rad": list(solver.initial_joint_pos_rad),
            # Only when on: the option off leaves the hash (recorded in every output) as before the option existed.
            **(
                {"self_collision": _canonical_self_collision(solver.self_collision)}
                if solver.self_collision.enabled
                else {}
            ),
            # Likewise: only when on.
            **(
                {"adaptive_damping": dataclasses.asdict(solver.adaptive_damping)}
                if solver.adaptive_damping.enabled
                else {}
            ),
            # Likewise: only when not the default.
            **({"warm_start": solver.warm_start} if solver.warm_start != "previous" else {}),
        },
    }


def _canonical_self_collision(sc: SelfCollisionConfig) -> dict[str, Any]:
    return {
        "enabled": sc.enabled,
        "margin_m": sc.margin_m,
        "trigger_m": sc.trigger_m,
        "weight": sc.weight,
        "excluded_pairs": [list(p) for p in sc.excluded_pairs],
    }


def _digest(canonical: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(canonical, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def with_self_collision(config: RetargetConfig, enabled: bool = True) -> RetargetConfig:
    """``config`` with ``solver.self_collision.enabled`` set (its hash recomputed).

    Raises:
        SchemaError: enabling a config that has no ``solver.self_collision`` parameters.
    """
    sc = config.solver.self_collision
    if sc.enabled == enabled:
        return config
    if enabled and sc.trigger_m <= 0:
        raise SchemaError(
            config.path,
            "solver.self_collision",
            "the config has no self-collision parameters (margin_m, trigger_m, weight, excluded_pairs)",
        )
    new = replace(config, solver=replace(config.solver, self_collision=replace(sc, enabled=enabled)))
    return replace(new, sha256=_digest(new.canonical()))


# ------------------------------------------------------------------------------------------------------ parsing


class _Ctx(SchemaChecker):
    """Validation helpers that raise SchemaError naming the file and the key."""

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, found {value!r}")
        return value

    def number(
        self, value: Any, key: str, *, ge: float | None = None, gt: float | None = None, le: float | None = None
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise self.fail(key, f"expected a finite number, found {value!r}")
        value = float(value)
        if ge is not None and value < ge:
            raise self.fail(key, f"expected >= {ge}, found {value}")
        if gt is not None and value <= gt:
            raise self.fail(key, f"expected > {gt}, found {value}")
        if le is not None and value > le:
            raise self.fail(key, f"expected <= {le}, found {value}")
        return value

    def integer(self, value: Any, key: str, *, ge: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"expected an integer, found {value!r}")
        if value < ge:
            raise self.fail(key, f"expected >= {ge}, found {value}")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true/false, found {value!r}")
        return value

    def vector(self, value: Any, key: str, n: int) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            raise self.fail(key, f"expected a list of {n} numbers, found {value!r}")
        return tuple(self.number(v, f"{key}[{i}]") for i, v in enumerate(value))

    def number_list(self, value: Any, key: str, *, ge: float) -> tuple[float, ...]:
        if not isinstance(value, list) or not value:
            raise self.fail(key, f"expected a non-empty list of numbers (one per IK stage), found {value!r}")
        return tuple(self.number(v, f"{key}[{i}]", ge=ge) for i, v in enumerate(value))


def _rotation_offset(ctx: _Ctx, value: Any, key: str) -> tuple[float, float, float, float]:
    if value is None:
        return (1.0, 0.0, 0.0, 0.0)
    entry = ctx.mapping(value, key, set(), {"wxyz", "rpy_rad"})
    if len(entry) != 1:
        raise ctx.fail(key, "expected exactly one of wxyz or rpy_rad")
    if "wxyz" in entry:
        quat = np.array(ctx.vector(entry["wxyz"], f"{key}.wxyz", 4))
        norm = np.linalg.norm(quat)
        if abs(norm - 1.0) > 1e-4:
            raise ctx.fail(f"{key}.wxyz", f"expected a unit quaternion (norm within 1e-4 of 1), norm is {norm:.6f}")
        quat = quat / norm
    else:
        roll, pitch, yaw = ctx.vector(entry["rpy_rad"], f"{key}.rpy_rad", 3)
        # URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll) = intrinsic "ZYX" with angles (y, p, r).
        quat = matrix_to_quat_wxyz(euler_to_matrix("ZYX", np.array([yaw, pitch, roll])))
    return tuple(float(v) for v in quat)  # type: ignore[return-value]


def _applies_to(ctx: _Ctx, value: Any) -> tuple[tuple[str, str | None], ...]:
    if not isinstance(value, list):
        raise ctx.fail("applies_to", "expected a list of {format, skeleton?} entries")
    out = []
    for i, entry in enumerate(value):
        key = f"applies_to[{i}]"
        entry = ctx.mapping(entry, key, {"format"}, {"skeleton"})
        skeleton = entry.get("skeleton")
        out.append(
            (
                ctx.string(entry["format"], f"{key}.format"),
                None if skeleton is None else ctx.string(skeleton, f"{key}.skeleton"),
            )
        )
    return tuple(out)


def _joint_angles(ctx: _Ctx, value: Any, key: str, description: RobotDescription) -> tuple[float, ...]:
    """(J,) joint angles from a mapping joint name -> rad (unlisted joints 0), each within its limits."""
    if not isinstance(value, dict):
        raise ctx.fail(key, "expected a mapping joint name -> angle (rad)")
    names = description.actuated_joint_names
    q = np.zeros(len(names))
    for name, angle in value.items():
        if name not in names:
            raise ctx.fail(f"{key}.{name}", "not an actuated joint of the robot model")
        lower, upper = description.joint(name).position_limits_rad
        q[names.index(name)] = ctx.number(angle, f"{key}.{name}", ge=lower, le=upper)
    return tuple(float(v) for v in q)


def _chains(ctx: _Ctx, value: Any, groups: set[str], frames: set[str]):
    key = "scaling.reference_chains"
    if not isinstance(value, dict) or not value:
        raise ctx.fail(key, "expected a mapping group -> list of {human: [joints], robot: [frames]}")
    skeleton = smpl24()
    out = {}
    for group, chains in value.items():
        gkey = f"{key}.{group}"
        if group not in groups:
            raise ctx.fail(gkey, f"'{group}' is not a group of joint_groups ({', '.join(sorted(groups))})")
        if not isinstance(chains, list) or not chains:
            raise ctx.fail(gkey, "expected a non-empty list of {human, robot} chains")
        pairs = []
        for i, chain in enumerate(chains):
            ckey = f"{gkey}[{i}]"
            chain = ctx.mapping(chain, ckey, {"human", "robot"})
            human, robot = chain["human"], chain["robot"]
            if not isinstance(human, list) or len(human) < 2:
                raise ctx.fail(f"{ckey}.human", "expected a list of at least 2 SMPL-24 joints")
            if not isinstance(robot, list) or len(robot) < 2:
                raise ctx.fail(f"{ckey}.robot", "expected a list of at least 2 robot frames")
            for j, name in enumerate(human):
                if name not in skeleton.joint_names:
                    raise ctx.fail(f"{ckey}.human[{j}]", f"'{name}' is not an SMPL-24 joint")
            for j, name in enumerate(robot):
                if name not in frames:
                    raise ctx.fail(f"{ckey}.robot[{j}]", f"'{name}' is not a frame of the robot model")
            pairs.append((tuple(human), tuple(robot)))
        out[str(group)] = tuple(pairs)
    return out


def _scaling(ctx: _Ctx, value: Any, description: RobotDescription) -> ScalingConfig:
    data = ctx.mapping(
        value,
        "scaling",
        {"method", "root_group", "joint_groups", "robot_reference_pose_rad"},
        {"nominal_height_m", "scale_at_nominal_height", "reference_chains"},
    )
    method = data["method"]
    if method not in SCALING_METHODS:
        raise ctx.fail("scaling.method", f"expected one of {', '.join(SCALING_METHODS)}, found {method!r}")
    groups = data["joint_groups"]
    if not isinstance(groups, dict) or not groups:
        raise ctx.fail("scaling.joint_groups", "expected a mapping group -> list of SMPL-24 joints")
    skeleton = smpl24()
    root_joint = skeleton.joint_names[int(np.flatnonzero(skeleton.parents < 0)[0])]
    joint_group: dict[str, str] = {}
    for group, joints in groups.items():
        key = f"scaling.joint_groups.{group}"
        if not isinstance(joints, list):
            raise ctx.fail(key, "expected a list of SMPL-24 joint names")
        for i, joint in enumerate(joints):
            if joint not in skeleton.joint_names:
                raise ctx.fail(f"{key}[{i}]", f"'{joint}' is not an SMPL-24 joint")
            if joint == root_joint:
                raise ctx.fail(f"{key}[{i}]", f"'{joint}' is the root: it is scaled by root_group")
            if joint in joint_group:
                raise ctx.fail(f"{key}[{i}]", f"'{joint}' is already in group '{joint_group[joint]}'")
            joint_group[joint] = str(group)
    missing = [j for j in skeleton.joint_names if j != root_joint and j not in joint_group]
    if missing:
        raise ctx.fail("scaling.joint_groups", f"joints without a group: {', '.join(missing)}")
    group_names = set(groups)
    root_group = ctx.string(data["root_group"], "scaling.root_group")
    if root_group not in group_names:
        raise ctx.fail(
            "scaling.root_group", f"'{root_group}' is not a group of joint_groups ({', '.join(sorted(group_names))})"
        )
    nominal = scales = chains = None
    if method == "subject_height":
        for key in ("nominal_height_m", "scale_at_nominal_height"):
            if key not in data:
                raise ctx.fail(f"scaling.{key}", "missing (required by method subject_height)")
        nominal = ctx.number(data["nominal_height_m"], "scaling.nominal_height_m", gt=0.0)
        raw = data["scale_at_nominal_height"]
        if not isinstance(raw, dict):
            raise ctx.fail("scaling.scale_at_nominal_height", "expected a mapping group -> scale")
        scales = {str(g): ctx.number(v, f"scaling.scale_at_nominal_height.{g}", gt=0.0) for g, v in raw.items()}
        for group in sorted(group_names - set(scales)):
            raise ctx.fail(f"scaling.scale_at_nominal_height.{group}", "missing (a group of joint_groups)")
        for group in sorted(set(scales) - group_names):
            raise ctx.fail(f"scaling.scale_at_nominal_height.{group}", "not a group of joint_groups")
    else:
        if "reference_chains" not in data:
            raise ctx.fail("scaling.reference_chains", "missing (required by method segment_lengths)")
        chains = _chains(ctx, data["reference_chains"], group_names, set(description.frame_names))
        for group in sorted(group_names - set(chains)):
            raise ctx.fail(f"scaling.reference_chains.{group}", "missing (a group of joint_groups)")
    pose = _joint_angles(ctx, data["robot_reference_pose_rad"], "scaling.robot_reference_pose_rad", description)
    return ScalingConfig(method, root_group, joint_group, nominal, scales, chains, pose)


def _targets(ctx: _Ctx, value: Any, frames: set[str]) -> tuple[TargetEntry, ...]:
    if not isinstance(value, list) or not value:
        raise ctx.fail("targets", "expected a non-empty list of target entries")
    skeleton = smpl24()
    out: list[TargetEntry] = []
    seen: set[str] = set()
    num_stages = None
    for i, raw in enumerate(value):
        key = f"targets[{i}]"
        entry = ctx.mapping(
            raw, key, {"frame", "human", "position_cost", "orientation_cost"}, {"rotation_offset", "position_offset_m"}
        )
        frame = ctx.string(entry["frame"], f"{key}.frame")
        if frame not in frames:
            raise ctx.fail(f"{key}.frame", f"'{frame}' is not a frame of the robot model")
        if frame in seen:
            raise ctx.fail(f"{key}.frame", f"'{frame}' has two entries")
        seen.add(frame)
        human = ctx.string(entry["human"], f"{key}.human")
        if human not in skeleton.joint_names:
            raise ctx.fail(f"{key}.human", f"'{human}' is not an SMPL-24 joint")
        pos_cost = ctx.number_list(entry["position_cost"], f"{key}.position_cost", ge=0.0)
        ori_cost = ctx.number_list(entry["orientation_cost"], f"{key}.orientation_cost", ge=0.0)
        num_stages = num_stages or len(pos_cost)
        for name, costs in (("position_cost", pos_cost), ("orientation_cost", ori_cost)):
            if len(costs) != num_stages:
                raise ctx.fail(
                    f"{key}.{name}", f"expected {num_stages} stage costs (as targets[0]), found {len(costs)}"
                )
        if not any(pos_cost) and not any(ori_cost):
            raise ctx.fail(key, "every cost is 0: the entry tracks nothing")
        offset = entry.get("position_offset_m")
        out.append(
            TargetEntry(
                frame=frame,
                human_joint=human,
                position_cost=pos_cost,
                orientation_cost=ori_cost,
                rotation_offset_wxyz=_rotation_offset(ctx, entry.get("rotation_offset"), f"{key}.rotation_offset"),
                position_offset_m=(0.0, 0.0, 0.0)
                if offset is None
                else ctx.vector(offset, f"{key}.position_offset_m", 3),
            )
        )
    return tuple(out)


def _target_filter(ctx: _Ctx, value: Any) -> TargetFilterConfig:
    data = ctx.mapping(value, "target_filter", {"cutoff_hz", "order"})
    return TargetFilterConfig(
        ctx.number(data["cutoff_hz"], "target_filter.cutoff_hz", ge=0.0),
        ctx.integer(data["order"], "target_filter.order", ge=1),
    )


def _feet(ctx: _Ctx, value: Any, target_frames: tuple[str, ...]) -> FeetConfig:
    data = ctx.mapping(value, "feet", {"left", "right", "flatten_in_contact", "flatten_blend_s"})
    sides = []
    for side in ("left", "right"):
        frame = ctx.string(data[side], f"feet.{side}")
        if frame not in target_frames:
            raise ctx.fail(f"feet.{side}", f"'{frame}' is not the frame of a target entry")
        sides.append(frame)
    if sides[0] == sides[1]:
        raise ctx.fail("feet.right", "left and right are the same frame")
    return FeetConfig(
        sides[0],
        sides[1],
        ctx.boolean(data["flatten_in_contact"], "feet.flatten_in_contact"),
        ctx.number(data["flatten_blend_s"], "feet.flatten_blend_s", ge=0.0),
    )


def _initial_pose(ctx: _Ctx, value: Any, description: RobotDescription) -> tuple[float, ...]:
    data = ctx.mapping(value, "initial_pose", {"joint_pos_rad"})
    return _joint_angles(ctx, data["joint_pos_rad"], "initial_pose.joint_pos_rad", description)


def _self_collision(ctx: _Ctx, value: Any, links: set[str]) -> SelfCollisionConfig:
    key = "solver.self_collision"
    data = ctx.mapping(value, key, {"enabled", "margin_m", "trigger_m", "weight", "excluded_pairs"})
    margin = ctx.number(data["margin_m"], f"{key}.margin_m", ge=0.0)
    trigger = ctx.number(data["trigger_m"], f"{key}.trigger_m", gt=0.0)
    if trigger < margin:
        raise ctx.fail(f"{key}.trigger_m", f"expected >= margin_m ({margin}), found {trigger}")
    pairs_value = data["excluded_pairs"]
    if not isinstance(pairs_value, list):
        raise ctx.fail(f"{key}.excluded_pairs", "expected a list of [link_a, link_b] pairs")
    pairs = []
    for i, pair in enumerate(pairs_value):
        if not isinstance(pair, list) or len(pair) != 2:
            raise ctx.fail(f"{key}.excluded_pairs[{i}]", f"expected [link_a, link_b], found {pair!r}")
        for j, link in enumerate(pair):
            if link not in links:
                raise ctx.fail(f"{key}.excluded_pairs[{i}][{j}]", f"unknown link {link!r}")
        pairs.append(tuple(sorted(pair)))
    return SelfCollisionConfig(
        enabled=ctx.boolean(data["enabled"], f"{key}.enabled"),
        margin_m=margin,
        trigger_m=trigger,
        weight=ctx.number(data["weight"], f"{key}.weight", ge=0.0),
        excluded_pairs=tuple(sorted(set(pairs))),
    )


def _solver(
    ctx: _Ctx, value: Any, num_stages: int, initial: tuple[float, ...], description: RobotDescription
) -> SolverConfig:
    data = ctx.mapping(
        value,
        "solver",
        {
            "damping",
            "first_frame_lm_damping",
            "posture_cost",
            "velocity_limit_scale",
            "convergence_tol",
            "first_frame_max_iterations",
            "max_iterations_per_frame",
        },
        {"self_collision", "adaptive_damping", "warm_start"},
    )
    per_frame = data["max_iterations_per_frame"]
    if not isinstance(per_frame, list) or len(per_frame) != num_stages:
        raise ctx.fail("solver.max_iterations_per_frame", f"expected a list of {num_stages} integers (one per stage)")
    warm_start = data.get("warm_start", "previous")
    if warm_start not in WARM_STARTS:
        raise ctx.fail("solver.warm_start", f"expected one of {', '.join(WARM_STARTS)}, found {warm_start!r}")
    return SolverConfig(
        damping=ctx.number(data["damping"], "solver.damping", ge=0.0),
        first_frame_lm_damping=ctx.number(data["first_frame_lm_damping"], "solver.first_frame_lm_damping", ge=0.0),
        posture_cost=ctx.number(data["posture_cost"], "solver.posture_cost", ge=0.0),
        velocity_limit_scale=ctx.number(data["velocity_limit_scale"], "solver.velocity_limit_scale", gt=0.0, le=1.0),
        convergence_tol=ctx.number(data["convergence_tol"], "solver.convergence_tol", gt=0.0),
        first_frame_max_iterations=ctx.integer(
            data["first_frame_max_iterations"], "solver.first_frame_max_iterations", ge=1
        ),
        max_iterations_per_frame=tuple(
            ctx.integer(v, f"solver.max_iterations_per_frame[{i}]", ge=1 if i == num_stages - 1 else 0)
            for i, v in enumerate(per_frame)
        ),
        initial_joint_pos_rad=initial,
        self_collision=(
            _self_collision(ctx, data["self_collision"], {link.name for link in description.links})
            if "self_collision" in data
            else SELF_COLLISION_OFF
        ),
        adaptive_damping=(
            _adaptive_damping(ctx, data["adaptive_damping"]) if "adaptive_damping" in data else ADAPTIVE_DAMPING_OFF
        ),
        warm_start=warm_start,
    )


def _adaptive_damping(ctx: _Ctx, value: Any) -> AdaptiveDampingConfig:
    key = "solver.adaptive_damping"
    data = ctx.mapping(value, key, {"enabled", "reversal_factor", "recovery_factor", "max_factor"})
    return AdaptiveDampingConfig(
        enabled=ctx.boolean(data["enabled"], f"{key}.enabled"),
        **{
            name: ctx.number(data[name], f"{key}.{name}", ge=1.0)
            for name in ("reversal_factor", "recovery_factor", "max_factor")
        },
    )


def parse_config(
    data: Mapping[str, Any], source: str | Path, description: RobotDescription | None = None
) -> RetargetConfig:
    """Validate a parsed YAML mapping into a :class:`RetargetConfig`.

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    ctx = _Ctx(source)
    description = description or g1()
    data = ctx.mapping(dict(data), "", _TOP_KEYS - {"description"}, {"description"})
    if data["schema"] != CONFIG_KIND:
        raise ctx.fail("schema", f"expected '{CONFIG_KIND}', found {data['schema']!r}")
    version = data["version"]
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= CONFIG_VERSION:
        raise ctx.fail("version", f"expected an integer in 1..{CONFIG_VERSION}, found {version!r}")
    name = ctx.string(data["name"], "name")
    description_text = data.get("description", "")
    if not isinstance(description_text, str):
        raise ctx.fail("description", "expected a string")
    robot = ctx.string(data["robot"], "robot")
    if robot != description.robot:
        raise ctx.fail("robot", f"config is for robot '{robot}', the model is '{description.robot}'")
    applies_to = _applies_to(ctx, data["applies_to"])
    scaling = _scaling(ctx, data["scaling"], description)
    targets = _targets(ctx, data["targets"], set(description.frame_names))
    target_filter = _target_filter(ctx, data["target_filter"])
    feet = _feet(ctx, data["feet"], tuple(t.frame for t in targets))
    initial = _initial_pose(ctx, data["initial_pose"], description)
    solver = _solver(ctx, data["solver"], len(targets[0].position_cost), initial, description)
    canonical = _canonical(name, description_text, applies_to, robot, scaling, targets, target_filter, feet, solver)
    digest = _digest(canonical)
    return RetargetConfig(
        name, description_text, str(source), applies_to, robot, scaling, targets, target_filter, feet, solver, digest
    )


# ------------------------------------------------------------------------------------------------------ loading


def config_dir() -> Path:
    """Directory of the packaged retarget configs (``schemas/retarget/``)."""
    return schemas_root() / CONFIG_DIR


def packaged_config_names() -> tuple[str, ...]:
    """Names (file stems) of the packaged files of kind ``wbdata.retarget_config``, sorted.

    Other contracts in the same directory (the artifact-step parameters) are skipped by their ``schema`` kind.
    """
    names = []
    for path in sorted(config_dir().glob("*.yaml")):
        if load_yaml(path).get("schema") == CONFIG_KIND:
            names.append(path.stem)
    return tuple(names)


@lru_cache(maxsize=None)
def _load_cached(path: str, mtime_ns: int, size: int) -> RetargetConfig:
    return parse_config(load_yaml(path), path)


def load_config(name_or_path: str | Path) -> RetargetConfig:
    """A packaged config by name (``"smpl24_pico"``) or a config file by path.

    A string that names an existing file, or ends in ``.yaml``/``.yml``, or contains a path separator is a path.

    Raises:
        SchemaError: unknown name (listing the packaged ones), missing file, or an invalid config.
    """
    text = str(name_or_path)
    as_path = Path(text).expanduser()
    if isinstance(name_or_path, Path) or as_path.is_file() or as_path.suffix in (".yaml", ".yml") or "/" in text:
        path = as_path.resolve()
        if not path.is_file():
            raise SchemaError(path, "<file>", "file not found")
    else:
        path = config_dir() / f"{text}.yaml"
        if not path.is_file() or text not in packaged_config_names():
            raise SchemaError(
                f"<config {text}>",
                "name",
                f"no packaged retarget config '{text}' (known: {', '.join(packaged_config_names())})",
            )
    stat = path.stat()
    config = _load_cached(str(path), stat.st_mtime_ns, stat.st_size)
    if config.name != path.stem and path.parent == config_dir():
        raise SchemaError(path, "name", f"expected '{path.stem}' (the file stem), found '{config.name}'")
    return config


def config_for_source(source: Mapping[str, Any]) -> RetargetConfig:
    """The packaged config whose ``applies_to`` matches a HumanMotion ``source`` (format, and skeleton if given).

    An entry naming the skeleton beats one naming only the format.

    Raises:
        SchemaError: no config or two equally specific configs match (naming them), or the source has no format.
    """
    fmt = source.get("format")
    skeleton = source.get("skeleton")
    if not isinstance(fmt, str):
        raise SchemaError(
            "<human motion source>", "format", "missing: cannot choose a retarget config (pass one explicitly)"
        )
    matches: dict[int, list[str]] = {}
    for name in packaged_config_names():
        config = load_config(name)
        for entry_format, entry_skeleton in config.applies_to:
            if entry_format != fmt:
                continue
            if entry_skeleton is None:
                matches.setdefault(1, []).append(name)
            elif entry_skeleton == skeleton:
                matches.setdefault(2, []).append(name)
    if not matches:
        what = f"format '{fmt}'" + (f", skeleton '{skeleton}'" if skeleton else "")
        raise SchemaError(
            config_dir(),
            "applies_to",
            f"no packaged retarget config applies to {what} "
            f"(configs: {', '.join(packaged_config_names())}); pass one explicitly",
        )
    best = matches[max(matches)]
    if len(set(best)) > 1:
        raise SchemaError(
            config_dir(),
            "applies_to",
            f"configs {', '.join(sorted(set(best)))} all apply to format '{fmt}'"
            + (f", skeleton '{skeleton}'" if skeleton else ""),
        )
    return load_config(best[0])


def resolve_config(config: RetargetConfig | str | Path | None, source: Mapping[str, Any]) -> RetargetConfig:
    """``config`` as a RetargetConfig: as is, loaded by name/path, or (None) chosen by ``source``."""
    if isinstance(config, RetargetConfig):
        return config
    if config is None:
        return config_for_source(source)
    return load_config(config)
