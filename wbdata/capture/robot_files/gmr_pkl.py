"""GMR (General Motion Retargeting) output pkl -> RobotMotion.

``gmr_pkl`` (.pkl, .pickle)
    GMR output: a pickled dict with ``fps``, ``root_pos`` (T, 3, m), ``root_rot`` (T, 4) **xyzw** (converted to
    wxyz here), ``dof_pos`` (T, 29, rad, SDK order; or the order of ``dof_names`` when present). ``local_body_pos``
    and ``link_body_list`` are ignored. Read only with ``IngestConfig.trust_pickle`` (CLI ``--trust-pickle``), and
    even then in a child process by the hardened unpickler of :mod:`wbdata.capture.trusted_unpickle` (numpy arrays
    of simple dtypes rebuilt from validated state, plain containers, nothing else; a crash rejects this file only).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.robot_files.track import (
    RobotReaderBase,
    Track,
    columns,
    finish,
    float_array,
    frame_rate_hz,
    require_nonempty_file,
    sdk_order,
)
from wbdata.capture.safe_npz import untrusted_error
from wbdata.capture.trusted_unpickle import trusted_loads
from wbdata.errors import CaptureError
from wbdata.rotations import quat_xyzw_to_wxyz
from wbdata.skeleton import g1_joint_names

_PICKLE_SUFFIXES = (".pkl", ".pickle")


class GmrPickleReader(RobotReaderBase):
    """GMR (General Motion Retargeting) output pkl.

    Root quaternion convention: ``root_rot`` is **xyzw** (scalar last) in the file; converted to wxyz.
    Needs ``IngestConfig.trust_pickle``; even then unpickled by the hardened unpickler in a child process.
    """

    name = "gmr_pkl"
    version = 1
    suffixes = _PICKLE_SUFFIXES

    def sniff(self, path: Path, head: bytes) -> bool:
        """Suffix .pkl/.pickle, or pickle protocol 2-5 magic (0x80 then the protocol byte)."""
        if Path(path).suffix.lower() in _PICKLE_SUFFIXES:
            return True
        return len(head) >= 2 and head[0] == 0x80 and 2 <= head[1] <= 5

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        path = Path(path)
        require_nonempty_file(path)
        if not config.trust_pickle:
            raise untrusted_error(path, "a GMR .pkl file is a Python pickle; reading it")
        try:
            with open(path, "rb") as fh:
                data = trusted_loads(path, fh.read())
        except OSError as exc:
            raise CaptureError(path, f"cannot read the file: {exc.strerror or exc}") from None
        if not isinstance(data, dict):
            raise CaptureError(
                path, f"expected a dict with root_pos, root_rot, dof_pos, fps; found {type(data).__name__}"
            )
        for key in ("root_pos", "root_rot", "dof_pos", "fps"):
            if key not in data:
                raise CaptureError(path, "missing (a GMR pkl has root_pos, root_rot, dof_pos and fps)", field=key)
        fps = frame_rate_hz(path, "fps", data["fps"])
        num_joints = len(g1_joint_names())
        root_pos = float_array(path, "root_pos", data["root_pos"], (None, 3))
        num_frames = root_pos.shape[0]
        root_rot_xyzw = float_array(path, "root_rot", data["root_rot"], (num_frames, 4))
        dof_pos = float_array(path, "dof_pos", data["dof_pos"], (num_frames, num_joints))
        conversions = ["root quaternion xyzw -> wxyz"]
        if data.get("dof_names") is not None:
            order = sdk_order(path, "dof_names", data["dof_names"])
            dof_pos = dof_pos[:, order]
            if not np.array_equal(order, np.arange(num_joints)):
                conversions.append("joints reordered from the file's dof_names to the Unitree SDK order")
        track = Track(
            root_pos,
            quat_xyzw_to_wxyz(root_rot_xyzw),
            dof_pos,
            fps,
            pos_fields=columns("root_pos", ("x", "y", "z")),
            quat_field="root_rot",
            quat_fields=columns("root_rot", ("w", "x", "y", "z")),
            joint_fields=columns("dof_pos", g1_joint_names()),
        )
        details = {"layout": "GMR pkl dict", "root_quat_convention_in_file": "xyzw", "conversions": conversions}
        return finish(path, self, track, config, details)
