"""The PICO / XRoboToolkit recorded-file layout and its contract (``schemas/capture/pico.yaml``).

``trackingData_YYYYMMDD_HHMMSS.txt`` (written by the XRoboToolkit Unity client) is JSON lines:

- line 1, the header ``{"notice", "timeStampNs", "cameraExtrinsics", "cameraIntrinsics"}``: the time (ns, Unix
  epoch) and camera parameters at the first frame of the video recorded beside it;
- every later line, one frame: ``{"predictTime", "appState", "Head": {"pose", "status"}, "Controller": {"left",
  "right"}, "Hand": {"leftHand", "rightHand"}, "Body": {"joints": [{"p", "t", "va", "wva"} x 24]} | "Motion":
  {"joints": [{"p", "va", "wva", "sn"}], "len"}, "timeStampNs", "Input"}``.
  Every pose is a string ``"x,y,z,qx,qy,qz,qw"`` (metres, scalar-last quaternion). Hands carry ``isActive``,
  ``count``, ``scale`` and ``HandJointLocations: [{"p", "s", "r"} x 26]`` (OpenXR joint order).

Only poses and ``timeStampNs`` are used: velocities/accelerations (``va``, ``wva``) are packed inconsistently
between versions (derive them by finite differences), ``predictTime`` is the display clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Annotated, Literal

import numpy as np
import pydantic
from pydantic import PositiveFloat, PositiveInt

from wbdata.capture.frames import FrameConvention, frame_convention
from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_contract, schemas_root
from wbdata.skeleton import Skeleton, hand26, load_skeleton, smpl24

PICO_SCHEMA = "capture/pico.yaml"
#: keys only the header line has, and keys of a frame line (a header has none of these)
HEADER_KEYS = ("notice", "cameraExtrinsics", "cameraIntrinsics")
FRAME_KEYS = ("Body", "Motion", "Head", "Hand", "Controller", "predictTime")
#: ``Hand`` entries and ``Controller`` entries, in the (left, right) order of the parsed arrays
HANDS = ("leftHand", "rightHand")
CONTROLLERS = ("left", "right")
#: an absent pose: zero position, identity scalar-last quaternion
IDENTITY_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
IDENTITY_WXYZ = np.array([1.0, 0.0, 0.0, 0.0])


def _low_below_high(value: list[float]) -> list[float]:
    if not value[0] < value[1]:
        raise ValueError(f"expected [low, high] with 0 < low < high, found {value!r}")
    return value


UnitRange = Annotated[
    list[PositiveFloat], pydantic.Field(min_length=2, max_length=2), pydantic.AfterValidator(_low_below_high)
]


class _Units(Contract):
    metres: UnitRange
    centimetres: UnitRange
    millimetres: UnitRange


class _Handedness(Contract):
    min_agreement: float = pydantic.Field(gt=0.0, le=1.0)
    min_foot_vector_m: PositiveFloat


class _Video(Contract):
    candidates: list[Annotated[str, pydantic.StringConstraints(min_length=1)]] = pydantic.Field(min_length=1)


class _Devices(Contract):
    head: str
    left_controller: str
    right_controller: str
    tracker_prefix: str


class PicoFormatFile(Contract):
    """``schemas/capture/pico.yaml`` as written (see the file for the meaning of each key)."""

    world_convention: str
    body_skeleton: str
    hand_skeleton: str
    values_per_pose: Literal[7]
    timestamp_unit_s: PositiveFloat
    head_status_tracked_mask: PositiveInt
    quat_norm_tolerance: PositiveFloat
    units: _Units
    handedness: _Handedness
    video: _Video
    devices: _Devices


@dataclass(frozen=True)
class PicoFormat:
    """``schemas/capture/pico.yaml``, validated, with its convention and skeletons resolved."""

    convention: FrameConvention
    body: Skeleton
    hand: Skeleton
    timestamp_unit_s: float
    head_status_tracked_mask: int
    quat_norm_tolerance: float
    units: dict[str, tuple[float, float]]
    handedness_min_agreement: float
    min_foot_vector_m: float
    video_candidates: tuple[str, ...]
    devices: dict[str, str]


def resolve_format(data: PicoFormatFile) -> PicoFormat:
    """The convention and skeletons a validated file names, checked against HumanMotion's joints."""
    source = schemas_root() / PICO_SCHEMA
    body = load_skeleton(data.body_skeleton)
    hand = load_skeleton(data.hand_skeleton)
    if body.joint_names != smpl24().joint_names:
        raise SchemaError(source, "body_skeleton", "must list the SMPL-24 joints of HumanMotion, in order")
    if hand.joint_names != hand26().joint_names:
        raise SchemaError(source, "hand_skeleton", "must list the 26 OpenXR hand joints of HumanMotion, in order")
    units = data.units.model_dump()
    return PicoFormat(
        convention=frame_convention(data.world_convention),
        body=body,
        hand=hand,
        timestamp_unit_s=data.timestamp_unit_s,
        head_status_tracked_mask=data.head_status_tracked_mask,
        quat_norm_tolerance=data.quat_norm_tolerance,
        units={k: (float(v[0]), float(v[1])) for k, v in units.items()},
        handedness_min_agreement=data.handedness.min_agreement,
        min_foot_vector_m=data.handedness.min_foot_vector_m,
        video_candidates=tuple(data.video.candidates),
        devices=data.devices.model_dump(),
    )


@lru_cache(maxsize=1)
def pico_format() -> PicoFormat:
    """Load and validate ``schemas/capture/pico.yaml``."""
    return resolve_format(load_contract(PicoFormatFile, PICO_SCHEMA, kind="wbdata.pico_format"))
