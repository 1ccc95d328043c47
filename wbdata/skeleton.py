"""Skeleton definitions (joint names + parents) loaded from ``schemas/skeletons/``."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Annotated

import numpy as np
from pydantic import Field

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_contract


@dataclass(frozen=True)
class Skeleton:
    """A named joint list with kinematic parents.

    Attributes:
        name: skeleton id, e.g. ``"smpl24"``.
        joint_names: joint names in storage order.
        parents: (J,) int parent index per joint, -1 for the root.
        mirror_pairs: (left index, right index) pairs.
    """

    name: str
    joint_names: tuple[str, ...]
    parents: np.ndarray
    mirror_pairs: tuple[tuple[int, int], ...]

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def index(self, joint_name: str) -> int:
        """Index of a joint by name; raises KeyError naming the skeleton."""
        try:
            return self.joint_names.index(joint_name)
        except ValueError:
            raise KeyError(f"joint '{joint_name}' is not in skeleton '{self.name}'") from None


class _JointEntry(Contract):
    name: Annotated[str, Field(min_length=1)]
    parent: str | None


class SkeletonFile(Contract):
    """``schemas/skeletons/<name>.yaml`` (kind ``wbdata.skeleton``) without its envelope."""

    name: str
    joints: Annotated[list[_JointEntry], Field(min_length=1)]
    mirror_pairs: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = []


class RobotJointsFile(Contract):
    """``schemas/robots/unitree_g1_29dof_joints.yaml`` (kind ``wbdata.robot_joints``) without its envelope."""

    robot: str
    joints: Annotated[list[str], Field(min_length=29, max_length=29)]


@cache
def load_skeleton(name: str) -> Skeleton:
    """Load ``schemas/skeletons/<name>.yaml``."""
    rel = f"skeletons/{name}.yaml"
    file = load_contract(SkeletonFile, rel, kind="wbdata.skeleton")
    names = [joint.name for joint in file.joints]
    if len(set(names)) != len(names):
        raise SchemaError(rel, "joints", "duplicate joint names")
    parents = np.full(len(names), -1, dtype=np.int64)
    for i, joint in enumerate(file.joints):
        if joint.parent is None:
            continue
        if joint.parent not in names:
            raise SchemaError(rel, f"joints[{i}].parent", f"unknown joint '{joint.parent}'")
        parents[i] = names.index(joint.parent)
    pairs = []
    for k, pair in enumerate(file.mirror_pairs):
        if not all(p in names for p in pair):
            raise SchemaError(rel, f"mirror_pairs[{k}]", "expected [left joint, right joint]")
        pairs.append((names.index(pair[0]), names.index(pair[1])))
    parents.setflags(write=False)
    return Skeleton(file.name, tuple(names), parents, tuple(pairs))


def smpl24() -> Skeleton:
    """The canonical SMPL-24 skeleton of every HumanMotion."""
    return load_skeleton("smpl24")


def hand26() -> Skeleton:
    """The 26-joint OpenXR hand of HumanMotion hand arrays."""
    return load_skeleton("hand26")


@cache
def g1_joint_names() -> tuple[str, ...]:
    """The 29 G1 joint names in Unitree SDK order."""
    rel = "robots/unitree_g1_29dof_joints.yaml"
    names = load_contract(RobotJointsFile, rel, kind="wbdata.robot_joints").joints
    if len(set(names)) != 29:
        raise SchemaError(rel, "joints", f"expected 29 distinct names, found {len(set(names))}")
    return tuple(names)
