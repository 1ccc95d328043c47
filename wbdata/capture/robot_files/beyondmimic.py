"""BeyondMimic / holosoma / mjlab motion npz -> RobotMotion.

``beyondmimic`` (.npz)
    BeyondMimic / holosoma / mjlab motion npz. ``fps``: one number (shape () or (1,)). Two layouts:

    - holosoma: ``joint_pos`` (T, 36) = MuJoCo ``qpos``: pelvis position (3, m), pelvis quaternion **wxyz** (4),
      29 joint positions (rad). Joints in SDK order, or in the order of ``joint_names`` when the file has it.
    - BeyondMimic / mjlab: ``joint_pos`` (T, 29) joint positions (rad) in the order of ``joint_names``; the root
      pose is the pelvis row of ``body_pos_w`` (T, B, 3) and ``body_quat_w`` (T, B, 4, **wxyz**), found by
      ``body_names`` (the first body when the file has none). Such a file *without* ``joint_names`` is refused:
      HybridRobotics' csv_to_npz writes Isaac Lab's breadth-first articulation order while mjlab writes the
      MuJoCo (SDK) order, and nothing in the file tells which.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.limits import check_npz_sizes
from wbdata.capture.robot_files.bounds import RobotFileBounds, robot_file_bounds
from wbdata.capture.robot_files.track import (
    RobotReaderBase,
    Track,
    as_array,
    columns,
    finish,
    float_array,
    frame_rate_hz,
    name_list,
    require_nonempty_file,
    sdk_order,
)
from wbdata.capture.safe_npz import npz_member_names, read_npz_arrays
from wbdata.errors import CaptureError
from wbdata.skeleton import g1_joint_names

_NPZ_KEYS = ("joint_pos", "fps", "joint_names", "body_pos_w", "body_quat_w", "body_names")
_ROOT_XYZ = ("root_x", "root_y", "root_z")
_ROOT_WXYZ = ("root_qw", "root_qx", "root_qy", "root_qz")


class BeyondMimicReader(RobotReaderBase):
    """BeyondMimic / holosoma / mjlab motion npz (see the module docstring for both layouts).

    Root quaternion convention: **wxyz** in the file (``joint_pos[:, 3:7]`` of the (T, 36) layout, and
    ``body_quat_w``: Isaac Lab and MuJoCo are scalar-first), kept as is.
    """

    name = "beyondmimic"
    version = 1
    suffixes = (".npz",)

    def sniff(self, path: Path, head: bytes) -> bool:
        """A zip whose members include joint_pos.npy and fps.npy (names only, nothing is loaded)."""
        return {"joint_pos.npy", "fps.npy"} <= npz_member_names(path, head)

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        path = Path(path)
        require_nonempty_file(path)
        bounds = robot_file_bounds()
        check_npz_sizes(path)  # declared array sizes, before anything is decompressed
        arrays = read_npz_arrays(path, _NPZ_KEYS, config.trust_pickle)
        for key in ("joint_pos", "fps"):
            if key not in arrays:
                raise CaptureError(path, "missing (a BeyondMimic/holosoma motion npz has joint_pos and fps)", field=key)
        fps = frame_rate_hz(path, "fps", arrays["fps"])
        num_joints = len(g1_joint_names())
        raw = as_array(path, "joint_pos", arrays["joint_pos"])
        if raw.ndim != 2 or raw.shape[1] not in (7 + num_joints, num_joints):
            raise CaptureError(
                path,
                f"expected shape (T, {7 + num_joints}) (root xyz + root wxyz + {num_joints} joints) or "
                f"(T, {num_joints}) (joints, root in body_pos_w/body_quat_w), got {raw.shape}",
                field="joint_pos",
            )
        joint_pos = float_array(path, "joint_pos", raw, (None, raw.shape[1]))
        num_frames, width = joint_pos.shape
        holosoma = width == 7 + num_joints
        joints = joint_pos[:, 7:] if holosoma else joint_pos
        conversions: list[str] = []
        if "joint_names" in arrays:
            order = sdk_order(path, "joint_names", arrays["joint_names"])
            joints = joints[:, order]
            if not np.array_equal(order, np.arange(num_joints)):
                conversions.append("joints reordered from the file's joint_names to the Unitree SDK order")
        elif not holosoma:
            raise CaptureError(
                path,
                f"joint_pos is (T, {num_joints}) and the file has no joint_names, so its joint order is unknown "
                "(BeyondMimic's Isaac Lab csv_to_npz writes the breadth-first articulation order, mjlab the SDK "
                "order); add a joint_names array of the 29 names in file order",
                field="joint_names",
            )

        body = self._root_body(path, arrays, num_frames, bounds, required=not holosoma)
        if holosoma:
            root_pos, root_quat = joint_pos[:, 0:3], joint_pos[:, 3:7]
            if body is not None:
                gap = np.linalg.norm(body[0] - root_pos, axis=1)
                far = gap > bounds.root_body.agreement_m  # NaN compares False: reported by the finite check
                if far.any():
                    frame = int(np.argmax(far))
                    raise CaptureError(
                        path,
                        f"the root position in joint_pos[:, 0:3] is {gap[frame]:.3g} m from body "
                        f"'{bounds.root_body.name}' in body_pos_w (is joint_pos really [xyz, wxyz, joints]?)",
                        frame=frame,
                        field="joint_pos",
                    )
            track = Track(
                root_pos,
                root_quat,
                joints,
                fps,
                pos_fields=columns("joint_pos", _ROOT_XYZ),
                quat_field="joint_pos[:, 3:7]",
                quat_fields=columns("joint_pos", _ROOT_WXYZ),
                joint_fields=columns("joint_pos", g1_joint_names()),
            )
            layout = "holosoma joint_pos (T, 36): root xyz, root wxyz, 29 joints"
        else:
            if body is None:
                raise CaptureError(
                    path,
                    f"joint_pos is (T, {num_joints}): the root pose must come from body_pos_w and body_quat_w, "
                    "which the file lacks",
                    field="body_pos_w",
                )
            body_label = f"{bounds.root_body.name}" if body[2] else "body 0"
            track = Track(
                body[0],
                body[1],
                joints,
                fps,
                pos_fields=columns(f"body_pos_w[{body_label}]", ("x", "y", "z")),
                quat_field=f"body_quat_w[{body_label}]",
                quat_fields=columns(f"body_quat_w[{body_label}]", ("w", "x", "y", "z")),
                joint_fields=columns("joint_pos", g1_joint_names()),
            )
            layout = f"BeyondMimic joint_pos (T, 29), root from body_pos_w/body_quat_w[{body_label}]"
        details = {"layout": layout, "root_quat_convention_in_file": "wxyz", "conversions": conversions}
        return finish(path, self, track, config, details)

    @staticmethod
    def _root_body(
        path: Path, arrays: dict[str, np.ndarray], num_frames: int, bounds: RobotFileBounds, required: bool
    ) -> tuple[np.ndarray, np.ndarray, bool] | None:
        """(root pos (T, 3), root quat wxyz (T, 4), found by name) from body_pos_w / body_quat_w.

        ``required`` (the (T, 29) layout): the root body is the one named in body_names, else body 0.
        Not required (the (T, 36) layout, root body used only as a cross-check): only a body found by name
        counts; None otherwise.
        """
        if "body_pos_w" not in arrays or "body_quat_w" not in arrays:
            return None
        if not required and "body_names" not in arrays:
            return None
        body_pos = float_array(path, "body_pos_w", arrays["body_pos_w"], (num_frames, None, 3))
        body_quat = float_array(path, "body_quat_w", arrays["body_quat_w"], (num_frames, body_pos.shape[1], 4))
        if body_pos.shape[1] == 0:
            raise CaptureError(path, "expected at least one body, got shape (T, 0, 3)", field="body_pos_w")
        if "body_names" not in arrays:
            return body_pos[:, 0], body_quat[:, 0], False
        names = name_list(path, "body_names", arrays["body_names"])
        if len(names) != body_pos.shape[1]:
            raise CaptureError(
                path, f"{len(names)} names for {body_pos.shape[1]} bodies of body_pos_w", field="body_names"
            )
        if bounds.root_body.name not in names:
            if not required:
                return None
            raise CaptureError(path, f"no body named '{bounds.root_body.name}' (the G1 root)", field="body_names")
        index = names.index(bounds.root_body.name)
        return body_pos[:, index], body_quat[:, index], True
