"""The file contract of a retarget config (kind ``wbdata.retarget_config``), and :func:`parse_config`.

The pydantic models mirror the YAML file (every key, type and range; the meaning of every key is documented at the
top of ``schemas/retarget/smpl24_pico.yaml``); :func:`parse_config` validates a parsed file with them, then checks
what needs the robot model and the SMPL-24 skeleton (frames, joints, limits, groups) and builds the frozen
:class:`~wbdata.retarget.config.content.RetargetConfig`. Every error is a :class:`~wbdata.errors.SchemaError`
naming the file and the dotted key (``targets[3].frame``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt

from wbdata.errors import SchemaError
from wbdata.robot.description import RobotDescription, g1
from wbdata.rotations import matrix_to_quat_wxyz, rpy_to_matrix
from wbdata.schema import Contract, parse_contract
from wbdata.skeleton import smpl24

from .content import (
    ADAPTIVE_DAMPING_OFF,
    CONFIG_KIND,
    CONFIG_VERSION,
    SELF_COLLISION_OFF,
    AdaptiveDampingConfig,
    FeetConfig,
    RetargetConfig,
    ScalingConfig,
    ScalingMethod,
    SelfCollisionConfig,
    SolverConfig,
    TargetEntry,
    TargetFilterConfig,
    WarmStart,
    content_sha256,
)

Name = Annotated[str, Field(min_length=1)]
#: One cost per IK stage (GMR-style, QP weight = cost^2).
StageCosts = Annotated[list[NonNegativeFloat], Field(min_length=1)]
#: A joint name -> angle (rad) mapping; unlisted joints are 0.
JointAngles = dict[str, float]
Factor = Annotated[float, Field(ge=1.0)]


class AppliesToFile(Contract):
    format: Name
    skeleton: Name | None = None


class ReferenceChainFile(Contract):
    human: Annotated[list[str], Field(min_length=2)]
    robot: Annotated[list[str], Field(min_length=2)]


class ScalingFile(Contract):
    method: ScalingMethod
    root_group: Name
    joint_groups: Annotated[dict[str, list[str]], Field(min_length=1)]
    robot_reference_pose_rad: JointAngles
    # Required by one method each (checked in parse_config).
    nominal_height_m: PositiveFloat | None = None
    scale_at_nominal_height: dict[str, PositiveFloat] | None = None
    reference_chains: (
        Annotated[dict[str, Annotated[list[ReferenceChainFile], Field(min_length=1)]], Field(min_length=1)] | None
    ) = None


class RotationOffsetFile(Contract):
    """Exactly one of the two (checked in parse_config)."""

    wxyz: Annotated[list[float], Field(min_length=4, max_length=4)] | None = None
    rpy_rad: Annotated[list[float], Field(min_length=3, max_length=3)] | None = None


class TargetFile(Contract):
    frame: Name
    human: Name
    position_cost: StageCosts
    orientation_cost: StageCosts
    rotation_offset: RotationOffsetFile | None = None
    position_offset_m: Annotated[list[float], Field(min_length=3, max_length=3)] | None = None


class TargetFilterFile(Contract):
    cutoff_hz: NonNegativeFloat
    order: PositiveInt


class FeetFile(Contract):
    left: Name
    right: Name
    flatten_in_contact: bool
    flatten_blend_s: NonNegativeFloat


class InitialPoseFile(Contract):
    joint_pos_rad: JointAngles


class SelfCollisionFile(Contract):
    enabled: bool
    margin_m: NonNegativeFloat
    trigger_m: PositiveFloat
    weight: NonNegativeFloat
    excluded_pairs: list[Annotated[list[str], Field(min_length=2, max_length=2)]]


class AdaptiveDampingFile(Contract):
    enabled: bool
    reversal_factor: Factor
    recovery_factor: Factor
    max_factor: Factor


class SolverFile(Contract):
    damping: NonNegativeFloat
    first_frame_lm_damping: NonNegativeFloat
    posture_cost: NonNegativeFloat
    velocity_limit_scale: Annotated[float, Field(gt=0.0, le=1.0)]
    convergence_tol: PositiveFloat
    first_frame_max_iterations: PositiveInt
    max_iterations_per_frame: list[NonNegativeInt]
    # Optional in the contract: absent = off / ``previous`` (configs written before the options keep their hash).
    self_collision: SelfCollisionFile | None = None
    adaptive_damping: AdaptiveDampingFile | None = None
    warm_start: WarmStart = "previous"


class RetargetConfigFile(Contract):
    """A retarget config file without its ``schema``/``version`` envelope."""

    name: Name
    description: str = ""
    applies_to: list[AppliesToFile]
    robot: Name
    scaling: ScalingFile
    targets: Annotated[list[TargetFile], Field(min_length=1)]
    target_filter: TargetFilterFile
    feet: FeetFile
    initial_pose: InitialPoseFile
    solver: SolverFile


def parse_config(
    data: Mapping[str, Any], source: str | Path, description: RobotDescription | None = None
) -> RetargetConfig:
    """Validate a parsed YAML mapping (with its ``schema``/``version`` envelope) into a :class:`RetargetConfig`.

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    description = description or g1()
    data = dict(data)
    for key in ("schema", "version"):
        if key not in data:
            raise SchemaError(source, key, "missing")
    kind, version = data.pop("schema"), data.pop("version")
    if kind != CONFIG_KIND:
        raise SchemaError(source, "schema", f"expected '{CONFIG_KIND}', found {kind!r}")
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= CONFIG_VERSION:
        raise SchemaError(source, "version", f"expected an integer in 1..{CONFIG_VERSION}, found {version!r}")
    file = parse_contract(RetargetConfigFile, data, source)
    return _Builder(str(source), description).config(file)


class _Builder:
    """The checks that need the robot model and the skeleton, and the conversion to the content dataclasses."""

    def __init__(self, source: str, description: RobotDescription):
        self.source, self.description = source, description
        self.frames = set(description.frame_names)
        self.joints = smpl24().joint_names

    def fail(self, key: str, reason: str) -> SchemaError:
        return SchemaError(self.source, key, reason)

    def config(self, file: RetargetConfigFile) -> RetargetConfig:
        if file.robot != self.description.robot:
            raise self.fail("robot", f"config is for robot '{file.robot}', the model is '{self.description.robot}'")
        targets = self.targets(file.targets)
        config = RetargetConfig(
            name=file.name,
            description=file.description,
            path=self.source,
            applies_to=tuple((a.format, a.skeleton) for a in file.applies_to),
            robot=file.robot,
            scaling=self.scaling(file.scaling),
            targets=targets,
            target_filter=TargetFilterConfig(file.target_filter.cutoff_hz, file.target_filter.order),
            feet=self.feet(file.feet, tuple(t.frame for t in targets)),
            solver=self.solver(
                file.solver,
                len(targets[0].position_cost),
                self.joint_angles(file.initial_pose.joint_pos_rad, "initial_pose.joint_pos_rad"),
            ),
            sha256="",
        )
        return replace(config, sha256=content_sha256(config.canonical()))

    def joint_angles(self, value: dict[str, float], key: str) -> tuple[float, ...]:
        """(J,) joint angles in SDK order from a mapping joint name -> rad (unlisted joints 0), within limits."""
        names = self.description.actuated_joint_names
        q = np.zeros(len(names))
        for name, angle in value.items():
            if name not in names:
                raise self.fail(f"{key}.{name}", "not an actuated joint of the robot model")
            lower, upper = self.description.joint(name).position_limits_rad
            if not lower <= angle <= upper:
                raise self.fail(f"{key}.{name}", f"expected within the joint limits [{lower}, {upper}], found {angle}")
            q[names.index(name)] = angle
        return tuple(float(v) for v in q)

    def human_joint(self, name: str, key: str) -> str:
        if name not in self.joints:
            raise self.fail(key, f"'{name}' is not an SMPL-24 joint")
        return name

    def robot_frame(self, name: str, key: str) -> str:
        if name not in self.frames:
            raise self.fail(key, f"'{name}' is not a frame of the robot model")
        return name

    def scaling(self, data: ScalingFile) -> ScalingConfig:
        skeleton = smpl24()
        root_joint = skeleton.joint_names[int(np.flatnonzero(skeleton.parents < 0)[0])]
        joint_group: dict[str, str] = {}
        for group, joints in data.joint_groups.items():
            for i, joint in enumerate(joints):
                key = f"scaling.joint_groups.{group}[{i}]"
                self.human_joint(joint, key)
                if joint == root_joint:
                    raise self.fail(key, f"'{joint}' is the root: it is scaled by root_group")
                if joint in joint_group:
                    raise self.fail(key, f"'{joint}' is already in group '{joint_group[joint]}'")
                joint_group[joint] = group
        missing = [j for j in self.joints if j != root_joint and j not in joint_group]
        if missing:
            raise self.fail("scaling.joint_groups", f"joints without a group: {', '.join(missing)}")
        groups = set(data.joint_groups)
        known = f"({', '.join(sorted(groups))})"
        if data.root_group not in groups:
            raise self.fail("scaling.root_group", f"'{data.root_group}' is not a group of joint_groups {known}")
        nominal = scales = chains = None
        if data.method == "subject_height":
            for key in ("nominal_height_m", "scale_at_nominal_height"):
                if getattr(data, key) is None:
                    raise self.fail(f"scaling.{key}", "missing (required by method subject_height)")
            nominal, scales = data.nominal_height_m, dict(data.scale_at_nominal_height or {})
            self.same_groups(scales, groups, "scaling.scale_at_nominal_height")
        else:
            if data.reference_chains is None:
                raise self.fail("scaling.reference_chains", "missing (required by method segment_lengths)")
            chains = {}
            for group, entries in data.reference_chains.items():
                key = f"scaling.reference_chains.{group}"
                if group not in groups:
                    raise self.fail(key, f"'{group}' is not a group of joint_groups {known}")
                for i, chain in enumerate(entries):
                    for j, name in enumerate(chain.human):
                        self.human_joint(name, f"{key}[{i}].human[{j}]")
                    for j, name in enumerate(chain.robot):
                        self.robot_frame(name, f"{key}[{i}].robot[{j}]")
                chains[group] = tuple((tuple(c.human), tuple(c.robot)) for c in entries)
            self.same_groups(chains, groups, "scaling.reference_chains")
        pose = self.joint_angles(data.robot_reference_pose_rad, "scaling.robot_reference_pose_rad")
        return ScalingConfig(data.method, data.root_group, joint_group, nominal, scales, chains, pose)

    def same_groups(self, per_group: Mapping[str, Any], groups: set[str], key: str) -> None:
        for group in sorted(groups - set(per_group)):
            raise self.fail(f"{key}.{group}", "missing (a group of joint_groups)")
        for group in sorted(set(per_group) - groups):
            raise self.fail(f"{key}.{group}", "not a group of joint_groups")

    def targets(self, entries: list[TargetFile]) -> tuple[TargetEntry, ...]:
        out: list[TargetEntry] = []
        num_stages = len(entries[0].position_cost)
        for i, entry in enumerate(entries):
            key = f"targets[{i}]"
            self.robot_frame(entry.frame, f"{key}.frame")
            if any(t.frame == entry.frame for t in out):
                raise self.fail(f"{key}.frame", f"'{entry.frame}' has two entries")
            self.human_joint(entry.human, f"{key}.human")
            for name in ("position_cost", "orientation_cost"):
                if len(getattr(entry, name)) != num_stages:
                    found = len(getattr(entry, name))
                    raise self.fail(
                        f"{key}.{name}", f"expected {num_stages} stage costs (as targets[0]), found {found}"
                    )
            if not any(entry.position_cost) and not any(entry.orientation_cost):
                raise self.fail(key, "every cost is 0: the entry tracks nothing")
            out.append(
                TargetEntry(
                    frame=entry.frame,
                    human_joint=entry.human,
                    position_cost=tuple(entry.position_cost),
                    orientation_cost=tuple(entry.orientation_cost),
                    rotation_offset_wxyz=self.rotation_offset(entry.rotation_offset, f"{key}.rotation_offset"),
                    position_offset_m=tuple(entry.position_offset_m or (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
                )
            )
        return tuple(out)

    def rotation_offset(self, value: RotationOffsetFile | None, key: str) -> tuple[float, float, float, float]:
        if value is None:
            return (1.0, 0.0, 0.0, 0.0)
        if (value.wxyz is None) == (value.rpy_rad is None):
            raise self.fail(key, "expected exactly one of wxyz or rpy_rad")
        if value.wxyz is not None:
            quat = np.array(value.wxyz)
            norm = np.linalg.norm(quat)
            if abs(norm - 1.0) > 1e-4:
                raise self.fail(
                    f"{key}.wxyz", f"expected a unit quaternion (norm within 1e-4 of 1), norm is {norm:.6f}"
                )
            quat = quat / norm
        else:
            quat = matrix_to_quat_wxyz(rpy_to_matrix(np.array(value.rpy_rad)))
        return tuple(float(v) for v in quat)  # type: ignore[return-value]

    def feet(self, data: FeetFile, target_frames: tuple[str, ...]) -> FeetConfig:
        for side in ("left", "right"):
            if getattr(data, side) not in target_frames:
                raise self.fail(f"feet.{side}", f"'{getattr(data, side)}' is not the frame of a target entry")
        if data.left == data.right:
            raise self.fail("feet.right", "left and right are the same frame")
        return FeetConfig(data.left, data.right, data.flatten_in_contact, data.flatten_blend_s)

    def solver(self, data: SolverFile, num_stages: int, initial: tuple[float, ...]) -> SolverConfig:
        per_frame = data.max_iterations_per_frame
        if len(per_frame) != num_stages:
            raise self.fail(
                "solver.max_iterations_per_frame", f"expected a list of {num_stages} integers (one per stage)"
            )
        if per_frame[-1] < 1:
            raise self.fail(
                f"solver.max_iterations_per_frame[{num_stages - 1}]", "expected >= 1 (the last stage), found 0"
            )
        return SolverConfig(
            damping=data.damping,
            first_frame_lm_damping=data.first_frame_lm_damping,
            posture_cost=data.posture_cost,
            velocity_limit_scale=data.velocity_limit_scale,
            convergence_tol=data.convergence_tol,
            first_frame_max_iterations=data.first_frame_max_iterations,
            max_iterations_per_frame=tuple(per_frame),
            initial_joint_pos_rad=initial,
            self_collision=SELF_COLLISION_OFF
            if data.self_collision is None
            else self.self_collision(data.self_collision),
            adaptive_damping=(
                ADAPTIVE_DAMPING_OFF
                if data.adaptive_damping is None
                else AdaptiveDampingConfig(**data.adaptive_damping.model_dump())
            ),
            warm_start=data.warm_start,
        )

    def self_collision(self, data: SelfCollisionFile) -> SelfCollisionConfig:
        key = "solver.self_collision"
        if data.trigger_m < data.margin_m:
            raise self.fail(f"{key}.trigger_m", f"expected >= margin_m ({data.margin_m}), found {data.trigger_m}")
        links = {link.name for link in self.description.links}
        for i, pair in enumerate(data.excluded_pairs):
            for j, link in enumerate(pair):
                if link not in links:
                    raise self.fail(f"{key}.excluded_pairs[{i}][{j}]", f"unknown link {link!r}")
        return SelfCollisionConfig(
            enabled=data.enabled,
            margin_m=data.margin_m,
            trigger_m=data.trigger_m,
            weight=data.weight,
            excluded_pairs=tuple(sorted({tuple(sorted(p)) for p in data.excluded_pairs})),  # type: ignore[misc]
        )
