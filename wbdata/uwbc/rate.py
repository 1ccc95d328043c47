"""The rate labels are made at: the controllers' command rate, so a label frame is one command tick.

Every profile declares ``control_rate_hz`` (schemas/controllers/). Labels default to the profiles' common rate when
they agree and to the motion's own rate when they do not (a dataset has one rate, and no controller's rate is then
more right than another's); an explicit rate, or ``"source"`` for the motion's own, always wins. The motion is
resampled to that rate (wbdata/robot/resample.py) before labelling, so derivatives are taken at the command rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from wbdata.errors import WbdataError
from wbdata.motion import RobotMotion
from wbdata.robot.resample import resample_robot_motion

#: The requested rate meaning "the motion's own rate".
SOURCE_RATE = "source"


def parse_rate(text: str | float | None) -> float | str | None:
    """A ``--fps`` value: None (the default rule), ``"source"``, or a positive rate in Hz.

    Raises:
        WbdataError: anything else (naming the value).
    """
    if text is None or text == SOURCE_RATE:
        return text
    try:
        rate = float(text)
    except (TypeError, ValueError):
        raise WbdataError(f"--fps: expected a rate in Hz or '{SOURCE_RATE}', got {text!r}") from None
    if not math.isfinite(rate) or not 0 < rate <= 10_000:
        raise WbdataError(f"--fps: expected a rate in (0, 10000] Hz, got {text!r}")
    return rate


def common_control_rate_hz(profiles: Sequence[object]) -> float | None:
    """The ``control_rate_hz`` all ``profiles`` share, or None when they differ (or there are none)."""
    rates = {float(p.control_rate_hz) for p in profiles}
    return rates.pop() if len(rates) == 1 else None


def label_rate(profiles: Sequence[object], requested: float | str | None = None) -> float | str:
    """The rate to label at, Hz, or ``"source"`` (the motion's own): ``requested`` when given, else the profiles'
    common control rate, else ``"source"``."""
    if requested is not None:
        return requested
    common = common_control_rate_hz(profiles)
    return SOURCE_RATE if common is None else common


def target_fps(rate: float | str, motion_fps: float) -> float:
    """The frame rate a motion at ``motion_fps`` is labelled at under ``rate`` (:func:`label_rate`)."""
    return float(motion_fps) if rate == SOURCE_RATE else float(rate)


def at_label_rate(motion: RobotMotion, rate: float | str) -> RobotMotion:
    """``motion`` resampled to the label rate ``rate`` (:func:`label_rate`): the motion the labels are made from."""
    return resample_robot_motion(motion, target_fps(rate, motion.fps))
