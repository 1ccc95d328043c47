"""Ground height of a clip, estimated from the feet while they are in contact (no hard-coded offsets).

The estimate is the *contact level of the given foot points*: the median height those points have while their
foot is planted, both feet pooled. For sole points that is the floor itself; for ankle (or toe) joints it is the
floor plus the ankle (toe) height, i.e. exactly the level a planted foot of that point should be pinned to
(``foot_lock.lock_feet``) and the level to map onto the robot's own planted-foot height. The median ignores
tracking glitches and the heel/toe roll at the ends of each phase. A clip without any contact falls back to a
low percentile of all foot heights (``schemas/retarget/artifacts.yaml`` section ``ground``).

Frames and units: Z-up world, metres.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from wbdata.retarget.artifact_params import resolve_params
from wbdata.retarget.contacts import check_contacts, check_foot_positions
from wbdata.schema import Contract


class GroundParams(Contract):
    """See ``schemas/retarget/artifacts.yaml`` (section ``ground``)."""

    fallback_percentile: Annotated[float, Field(ge=0.0, le=100.0)]


def estimate_ground_height_m(
    foot_pos_world_m: np.ndarray, contacts: np.ndarray, params: GroundParams | Mapping[str, Any] | None = None
) -> float:
    """Height (world z, m) of the given foot points when their foot stands on the ground.

    Args:
        foot_pos_world_m: (T, 2, 3) a point of each foot [left, right], Z-up world, m.
        contacts: (T, 2) bool, True where that foot is planted (``contacts.detect_foot_contacts``).
        params: :class:`GroundParams`, a partial override mapping, or None (packaged defaults).

    Raises:
        MotionValidationError: bad shapes or non-finite positions.
    """
    pos = check_foot_positions(foot_pos_world_m)
    planted = check_contacts(contacts, pos.shape[0])
    heights_m = pos[..., 2]
    if planted.any():
        return float(np.median(heights_m[planted]))
    p = resolve_params(GroundParams, params, section="ground")
    return float(np.percentile(heights_m, p.fallback_percentile))
