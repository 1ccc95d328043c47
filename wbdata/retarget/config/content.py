"""The validated content of a retarget config (``schemas/retarget/*.yaml``, kind ``wbdata.retarget_config``).

A config is data: which human joint drives which G1 frame with which costs per IK stage and which offsets, how the
human is scaled per body group, which targets are the feet, the standing pose the first frame starts from and the
solver settings. These frozen dataclasses are what the retarget stages read; the file contract that produces them
is :mod:`wbdata.retarget.config.contract`. :attr:`RetargetConfig.sha256` hashes the canonical parsed content (not
the YAML text), so comments and formatting do not change it; it is recorded with every retarget.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal, get_args

import numpy as np

from wbdata.errors import SchemaError

CONFIG_KIND = "wbdata.retarget_config"
CONFIG_VERSION = 1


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


ScalingMethod = Literal["subject_height", "segment_lengths"]
SCALING_METHODS: tuple[str, ...] = get_args(ScalingMethod)
#: ``solver.warm_start`` values (absent = ``previous``): where a warm frame's IK iterations start (wbdata/retarget/ik.py).
WarmStart = Literal["previous", "constant_velocity"]
WARM_STARTS: tuple[str, ...] = get_args(WarmStart)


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
    """Self-collision avoidance in the IK (``solver.self_collision``; see :mod:`wbdata.retarget.avoidance`).

    Attributes:
        enabled: avoid self-collisions of the robot's embedded convex hulls (the pairs of its pair list).
        margin_m: the hulls of a near pair are kept at least this far apart, m (placo
            ``self_collisions_margin``).
        trigger_m: a pair is constrained in a QP step only while its distance is below this, m (placo
            ``self_collisions_trigger``; >= margin_m); pairs are pre-selected per frame within twice this.
        weight: 0 = a hard constraint; > 0 = a soft one of this QP weight (kept feasible where the targets, the
            limits and the collision bounds conflict).
        excluded_pairs: ((link_a, link_b), ...) link pairs of the robot's pair list never checked.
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


def content_sha256(canonical: dict[str, Any]) -> str:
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
    return replace(new, sha256=content_sha256(new.canonical()))
