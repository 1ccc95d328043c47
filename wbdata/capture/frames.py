"""Source-world to wbdata-world conversions (``schemas/capture/frames.yaml``), vectorised over frames/joints."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, lru_cache
from typing import Annotated

import numpy as np
import pydantic

from wbdata.errors import SchemaError
from wbdata.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from wbdata.schema import Contract, load_contract, schemas_root

_REL = "capture/frames.yaml"


@dataclass(frozen=True)
class FrameConvention:
    """One source convention.

    Attributes:
        world_to_wbdata: (3, 3) M with p_wbdata = M @ p_source.
        canonical_to_joint_rest: (3, 3) C mapping wbdata canonical joint axes into the source joint's rest axes.
    """

    name: str
    world_to_wbdata: np.ndarray
    canonical_to_joint_rest: np.ndarray

    def positions(self, pos_source: np.ndarray) -> np.ndarray:
        """(..., 3) source-world positions -> wbdata world."""
        return np.asarray(pos_source, dtype=np.float64) @ self.world_to_wbdata.T

    def rotations(self, rot_source: np.ndarray) -> np.ndarray:
        """(..., 3, 3) source-world joint rotations (rest axes -> source world) -> canonical joint rotations."""
        return self.world_to_wbdata @ np.asarray(rot_source, dtype=np.float64) @ self.canonical_to_joint_rest

    def quats_wxyz(self, quat_source_wxyz: np.ndarray) -> np.ndarray:
        """(..., 4) source-world joint quaternions wxyz -> canonical joint quaternions wxyz in the wbdata world."""
        return matrix_to_quat_wxyz(self.rotations(quat_wxyz_to_matrix(quat_source_wxyz)))


def _proper_rotation(value: list[list[float]]) -> list[list[float]]:
    m = np.asarray(value, dtype=np.float64)
    if m.shape != (3, 3) or not np.allclose(m @ m.T, np.eye(3)) or not np.isclose(np.linalg.det(m), 1.0):
        raise ValueError("expected a 3x3 proper rotation matrix")
    return value


Rotation3 = Annotated[list[list[float]], pydantic.AfterValidator(_proper_rotation)]


class _Convention(Contract):
    world_to_wbdata: Rotation3
    canonical_to_joint_rest: Rotation3


class _FramesFile(Contract):
    """``schemas/capture/frames.yaml``."""

    conventions: dict[str, _Convention]


@lru_cache(maxsize=1)
def _frames_file() -> _FramesFile:
    return load_contract(_FramesFile, _REL, kind="wbdata.frames")


@cache
def frame_convention(name: str) -> FrameConvention:
    """Load one convention by name (``yup_face_z``, ``openxr``, ``amass_zup``)."""
    conventions = _frames_file().conventions
    if name not in conventions:
        raise SchemaError(schemas_root() / _REL, f"conventions.{name}", "unknown convention")
    entry = conventions[name]
    m = np.array(entry.world_to_wbdata, dtype=np.float64)
    c = np.array(entry.canonical_to_joint_rest, dtype=np.float64)
    m.setflags(write=False)
    c.setflags(write=False)
    return FrameConvention(name, m, c)
