"""Sanity bounds of the robot-file readers: ``schemas/capture/robot_files.yaml`` (root body, root quaternion norm,
joint units), loaded as a :class:`~wbdata.schema.Contract`; errors name the file and the dotted key."""

from __future__ import annotations

from functools import lru_cache

import pydantic
from pydantic import PositiveFloat

from wbdata.schema import Contract, load_contract

BOUNDS_SCHEMA = "capture/robot_files.yaml"


class _RootBody(Contract):
    name: str = pydantic.Field(min_length=1)
    agreement_m: PositiveFloat


class _RootQuaternion(Contract):
    renormalise_within: PositiveFloat
    report_above: PositiveFloat

    @pydantic.model_validator(mode="after")
    def _report_below_renormalise(self) -> _RootQuaternion:
        if self.report_above >= self.renormalise_within:
            raise ValueError("report_above must be smaller than renormalise_within")
        return self


class _JointPositions(Contract):
    max_abs_rad: PositiveFloat


class RobotFileBounds(Contract):
    """Sanity bounds shared by the robot-file readers (see the YAML for each key).

    ``root_body.name``: the root body in ``body_names`` of BeyondMimic npz files; ``root_body.agreement_m``: how far
    the (T, 36) layout's root position may be from the root body's, m; root quaternions with |norm - 1| up to
    ``root_quaternion.renormalise_within`` are renormalised (beyond: rejected), recorded as a repair above
    ``report_above``; ``joint_positions.max_abs_rad``: |q| above this (rad) means the file is in degrees.
    """

    root_body: _RootBody
    root_quaternion: _RootQuaternion
    joint_positions: _JointPositions


@lru_cache(maxsize=1)
def robot_file_bounds() -> RobotFileBounds:
    """Load and check ``schemas/capture/robot_files.yaml``."""
    return load_contract(RobotFileBounds, BOUNDS_SCHEMA, kind="wbdata.robot_files")
