"""wbdata's own robot motion npz (what ``wbdata retarget`` and ``RobotMotion.save`` write) -> RobotMotion.

``wbdata_robot`` (.npz)
    Recognised by its JSON metadata record (``format: wbdata.robot_motion/1``), read with
    :meth:`wbdata.motion.RobotMotion.load` (never unpickles; G1 joints in SDK order, root quaternion wxyz, hands
    kept). So a retargeted motion goes on to ``label-uwbc``, ``render`` or ``ingest`` like any other robot file.
    ``min_segment_s`` does not apply: the file is already one of our segments (the stage that wrote it segmented it);
    ``target_fps`` does.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.limits import check_npz_sizes
from wbdata.capture.robot_files.track import require_nonempty_file
from wbdata.capture.safe_npz import npz_member_names
from wbdata.errors import CaptureError, WbdataError
from wbdata.io import META_KEY, load_npz_meta
from wbdata.motion import ROBOT_MOTION_FORMAT, RobotMotion
from wbdata.robot.resample import resample_robot_motion


class WbdataRobotNpzReader:
    """A RobotMotion npz written by wbdata (see the module docstring)."""

    name = "wbdata_robot"
    version = 1
    suffixes = (".npz",)

    def sniff(self, path: Path, head: bytes) -> bool:
        """An npz with wbdata's metadata member saying it is a robot motion (only that member is decoded)."""
        if f"{META_KEY}.npy" not in npz_member_names(path, head):
            return False
        try:
            return load_npz_meta(path).get("format") == ROBOT_MOTION_FORMAT
        except (OSError, ValueError, zipfile.BadZipFile):
            return False

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        path = Path(path)
        require_nonempty_file(path)
        check_npz_sizes(path)  # declared array sizes, before anything is decompressed
        try:
            motion = RobotMotion.load(path)
        except (KeyError, ValueError, TypeError) as exc:
            raise CaptureError(path, f"not a valid wbdata robot motion: {exc}") from exc
        except WbdataError as exc:
            raise CaptureError(path, str(exc)) from exc
        repairs: list[str] = []
        if config.target_fps is not None:
            try:
                resampled = resample_robot_motion(motion, config.target_fps)
            except WbdataError as exc:
                raise CaptureError(path, str(exc)) from exc
            if resampled is not motion:
                repairs.append(f"resampled from {motion.fps:g} Hz to {resampled.fps:g} Hz")
            motion = resampled
        return CaptureResult(segments=[motion], repairs=repairs, format=self.name)
