"""BVH skeleton maps (``schemas/skeletons/bvh_*.yaml``): how one family of BVH files maps onto SMPL-24.

Which BVH joint stands for each SMPL-24 joint, the unit scale, the source world and the joint rest frames are data;
a file is matched to the skeleton whose ``identify_joints`` it contains.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Literal

import numpy as np
import pydantic
from pydantic import PositiveFloat

from wbdata.capture.bvh.parse import END_SITE
from wbdata.capture.frames import FrameConvention, frame_convention
from wbdata.errors import CaptureError, SchemaError
from wbdata.schema import Contract, load_contract, schemas_root
from wbdata.skeleton import smpl24


@dataclass(frozen=True)
class BvhSkeletonMap:
    """How one family of BVH files maps onto SMPL-24.

    Attributes:
        name: skeleton id (``cmu_cgspeed``, ``lafan1``).
        source: schema file it was loaded from.
        identify_joints: joints a file must contain to be this skeleton.
        unit_scale_m: metres per file length unit.
        convention: source-world convention (M = world_to_wbdata).
        rest: ``world_aligned`` (C of the convention for every joint) or ``per_joint``.
        joint_axes: per-joint C (3, 3) mapping canonical axes into the joint's local axes (``per_joint`` only).
        smpl24_joints: the BVH joint (or End Site) name for each SMPL-24 joint, in SMPL-24 order.
    """

    name: str
    source: str
    identify_joints: tuple[str, ...]
    unit_scale_m: float
    convention: FrameConvention
    rest: str
    joint_axes: dict[str, np.ndarray]
    smpl24_joints: tuple[str, ...]

    def canonical_to_rest(self, bvh_joint: str) -> np.ndarray:
        """(3, 3) C of one BVH joint (an End Site uses its joint's)."""
        if self.rest == "world_aligned":
            return self.convention.canonical_to_joint_rest
        return self.joint_axes[bvh_joint.split(END_SITE)[0]]

    def matches(self, joint_names: set[str]) -> bool:
        return set(self.identify_joints) <= joint_names


SignedAxis = Literal["+X", "-X", "+Y", "-Y", "+Z", "-Z"]
_SIGNED_AXES = {"+X": (0, 1.0), "-X": (0, -1.0), "+Y": (1, 1.0), "-Y": (1, -1.0), "+Z": (2, 1.0), "-Z": (2, -1.0)}


class JointAxes(Contract):
    """Which local axis of a BVH joint is the subject's forward, left and up in the T-pose."""

    forward: SignedAxis
    left: SignedAxis
    up: SignedAxis

    @pydantic.model_validator(mode="after")
    def _right_handed(self) -> JointAxes:
        if not np.isclose(np.linalg.det(self.matrix()), 1.0):
            raise ValueError("forward, left, up must be three different axes forming a right-handed frame")
        return self

    def matrix(self) -> np.ndarray:
        """C (3, 3): its columns are the local vectors of canonical x (forward), y (left), z (up)."""
        c = np.zeros((3, 3))
        for column, value in enumerate((self.forward, self.left, self.up)):
            row, sign = _SIGNED_AXES[value]
            c[row, column] = sign
        c.setflags(write=False)
        return c


class _Orientation(Contract):
    rest: Literal["world_aligned", "per_joint"]
    joint_axes: dict[str, JointAxes] | None = None  # optional: only a per_joint rest has it


class BvhSkeletonFile(Contract):
    """``schemas/skeletons/bvh_*.yaml`` as written (schema kind ``wbdata.bvh_skeleton``)."""

    name: str
    description: str
    identify_joints: list[str] = pydantic.Field(min_length=1)
    unit_name: str
    unit_scale_m: PositiveFloat
    frame_convention: str
    orientation: _Orientation
    smpl24: dict[str, str]


@cache
def load_bvh_skeleton(relative_path: str) -> BvhSkeletonMap:
    """Load and validate one ``schemas/skeletons/bvh_*.yaml`` (errors name the file and the key)."""
    source = schemas_root() / relative_path
    return skeleton_map(load_contract(BvhSkeletonFile, relative_path, kind="wbdata.bvh_skeleton"), source)


def skeleton_map(data: BvhSkeletonFile, source: Path) -> BvhSkeletonMap:
    """The map a validated file describes, cross-checked against SMPL-24 and its own joints."""
    try:
        convention = frame_convention(data.frame_convention)
    except SchemaError as exc:
        raise SchemaError(source, "frame_convention", f"unknown convention '{data.frame_convention}' ({exc})") from None
    smpl_names = smpl24().joint_names
    for key in data.smpl24:
        if key not in smpl_names:
            raise SchemaError(source, f"smpl24.{key}", "not an SMPL-24 joint name")
    joints = []
    for smpl_name in smpl_names:
        value = data.smpl24.get(smpl_name)
        if value is None:
            raise SchemaError(source, f"smpl24.{smpl_name}", "missing (expected a BVH joint name)")
        if value.split(END_SITE)[0] not in data.identify_joints:
            raise SchemaError(source, f"smpl24.{smpl_name}", f"'{value}' is not among identify_joints")
        joints.append(value)
    axes: dict[str, np.ndarray] = {}
    if data.orientation.rest == "per_joint":
        if data.orientation.joint_axes is None:
            raise SchemaError(source, "orientation.joint_axes", "expected a mapping joint -> {forward, left, up}")
        axes = {joint: entry.matrix() for joint, entry in data.orientation.joint_axes.items()}
        for smpl_name, value in zip(smpl_names, joints):
            bvh_joint = value.split(END_SITE)[0]
            if bvh_joint not in axes:
                key = f"orientation.joint_axes.{bvh_joint}"
                raise SchemaError(source, key, f"missing (used by smpl24.{smpl_name})")
    return BvhSkeletonMap(
        data.name,
        str(source),
        tuple(data.identify_joints),
        data.unit_scale_m,
        convention,
        data.orientation.rest,
        axes,
        tuple(joints),
    )


@lru_cache(maxsize=1)
def bvh_skeletons() -> tuple[BvhSkeletonMap, ...]:
    """Every supported BVH skeleton (``schemas/skeletons/bvh_*.yaml``), by name."""
    files = sorted((schemas_root() / "skeletons").glob("bvh_*.yaml"))
    skeletons = tuple(load_bvh_skeleton(f"skeletons/{f.name}") for f in files)
    names = [s.name for s in skeletons]
    if len(set(names)) != len(names):
        raise SchemaError(schemas_root() / "skeletons", "name", f"duplicate BVH skeleton names: {names}")
    return skeletons


def bvh_skeleton(name: str) -> BvhSkeletonMap:
    """One supported BVH skeleton by name."""
    for skeleton in bvh_skeletons():
        if skeleton.name == name:
            return skeleton
    known = ", ".join(s.name for s in bvh_skeletons())
    raise SchemaError(schemas_root() / "skeletons", name, f"unknown BVH skeleton (known: {known})")


def check_skeleton(skeleton: BvhSkeletonMap, joint_names: tuple[str, ...], path: str | Path) -> BvhSkeletonMap:
    """``skeleton`` if the file has every joint (and End Site) it needs, else CaptureError naming the missing ones."""
    present = set(joint_names)
    missing = [j for j in (*skeleton.identify_joints, *skeleton.smpl24_joints) if j not in present]
    if missing:
        reason = f"BVH skeleton '{skeleton.name}' needs joints the file lacks: {', '.join(dict.fromkeys(missing))}"
        raise CaptureError(path, reason, field="HIERARCHY")
    return skeleton


def detect_skeleton(joint_names: tuple[str, ...], path: str | Path) -> BvhSkeletonMap:
    """The supported skeleton whose identify_joints the file has; CaptureError listing the supported ones."""
    present = set(joint_names)
    matches = [s for s in bvh_skeletons() if s.matches(present)]
    if len(matches) == 1:
        return check_skeleton(matches[0], joint_names, path)
    if matches:
        reason = f"ambiguous BVH skeleton: matches {', '.join(s.name for s in matches)}"
        raise CaptureError(path, reason, field="HIERARCHY")
    lines = []
    for s in bvh_skeletons():
        missing = [j for j in s.identify_joints if j not in present]
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        lines.append(f"{s.name} (missing {', '.join(missing[:5])}{more})")
    shown = ", ".join(n for n in joint_names if not n.endswith(END_SITE))
    raise CaptureError(
        path,
        f"unknown BVH skeleton with joints [{shown}]; supported skeletons: {'; '.join(lines)}. "
        "Add a schemas/skeletons/bvh_<name>.yaml for it.",
        field="HIERARCHY",
    )
