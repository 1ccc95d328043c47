"""What one retarget produced (:class:`RetargetResult`), light to import (no placo/pinocchio)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from wbdata.motion import RobotMotion
    from wbdata.retarget.config import RetargetConfig
    from wbdata.retarget.quality import QualityReport
    from wbdata.retarget.targets import RetargetTargets


@dataclass(frozen=True, eq=False)
class RetargetResult:
    """What :func:`wbdata.api.retarget` made of one human segment.

    Attributes:
        motion: the G1 motion (root = pelvis, Z-up world, 29 joints in Unitree SDK order, rad; the human's fps).
        report: its quality report (verdict, reasons, per-keypoint errors in m, timings in s).
        targets: the keypoint targets the IK tracked: (T, K, 3) positions in m and (T, K, 4) wxyz orientations in
            the Z-up world, after filtering, ground shift and foot lock.
        contacts: (T, 2) bool foot contacts (left, right) detected on the raw foot targets.
        config: the retarget config actually used (resolved from a name, a path or the capture format).
    """

    motion: RobotMotion
    report: QualityReport
    targets: RetargetTargets
    contacts: np.ndarray
    config: RetargetConfig
