"""Readers for robot-motion files that were already retargeted to the Unitree G1 (29 DoF), so teams can label them.

Each reader turns one file into one :class:`~wbdata.motion.RobotMotion` (root = pelvis, Z-up world, metres,
radians, root quaternion wxyz, joints in Unitree SDK order ``schemas/robots/unitree_g1_29dof_joints.yaml``).

Formats (what each producer writes, as read from its source code):

``beyondmimic`` (.npz)
    BeyondMimic / holosoma / mjlab motion npz. ``fps``: one number (shape () or (1,)). Two layouts:

    - holosoma: ``joint_pos`` (T, 36) = MuJoCo ``qpos``: pelvis position (3, m), pelvis quaternion **wxyz** (4),
      29 joint positions (rad). Joints in SDK order, or in the order of ``joint_names`` when the file has it.
    - BeyondMimic / mjlab: ``joint_pos`` (T, 29) joint positions (rad) in the order of ``joint_names``; the root
      pose is the pelvis row of ``body_pos_w`` (T, B, 3) and ``body_quat_w`` (T, B, 4, **wxyz**), found by
      ``body_names`` (the first body when the file has none). Such a file *without* ``joint_names`` is refused:
      HybridRobotics' csv_to_npz writes Isaac Lab's breadth-first articulation order while mjlab writes the
      MuJoCo (SDK) order, and nothing in the file tells which.

``gmr_pkl`` (.pkl, .pickle)
    GMR output: a pickled dict with ``fps``, ``root_pos`` (T, 3, m), ``root_rot`` (T, 4) **xyzw** (converted to
    wxyz here), ``dof_pos`` (T, 29, rad, SDK order; or the order of ``dof_names`` when present). ``local_body_pos``
    and ``link_body_list`` are ignored. Read only with ``IngestConfig.trust_pickle`` (CLI ``--trust-pickle``), and
    even then in a child process by the hardened unpickler of :mod:`wbdata.capture.trusted_unpickle` (numpy arrays
    of simple dtypes rebuilt from validated state, plain containers, nothing else; a crash rejects this file only).

``robot_csv`` (.csv)
    One row per frame, 36 comma-separated numbers: ``x, y, z`` (m), ``qx, qy, qz, qw`` (**xyzw**, converted), then
    the 29 joint positions (rad, SDK order); the layout of BeyondMimic's / Unitree's retargeted LAFAN1 CSVs. No time
    column: the rate is ``IngestConfig.robot_csv_fps``. An optional header row (non-numeric first row) is skipped.

Every reader validates shapes (the error names the field and the expected shape), NaN/inf (frame and field), root
quaternion norms (zero/garbage -> error with the frame, slightly off -> renormalised), joint units (|q| above a full
turn -> "looks like degrees"; values outside the G1 limits are kept, the labeller reports ranges) and fps > 0. The
bounds live in ``schemas/capture/robot_files.yaml``. ``IngestConfig.target_fps`` resamples (linear joints and
position, slerp root); a motion shorter than ``min_segment_s`` yields no segment. Frames in errors are 0-based
sample indices (for CSVs: data rows, header and blank lines not counted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.resample import resample_uniform
from wbdata.capture.limits import check_count, check_fps, check_npz_sizes, check_positions
from wbdata.capture.safe_npz import npz_member_names, read_npz_arrays, restricted_load, untrusted_error
from wbdata.errors import CaptureError, MotionValidationError, SchemaError
from wbdata.io import sha256_file
from wbdata.motion import RobotMotion
from wbdata.rotations import quat_xyzw_to_wxyz
from wbdata.schema import load_schema, schemas_root
from wbdata.skeleton import g1_joint_names

_BOUNDS_SCHEMA = "capture/robot_files.yaml"

# ---- bounds (schemas/capture/robot_files.yaml) ---------------------------------------------------------------


@dataclass(frozen=True)
class RobotFileBounds:
    """Sanity bounds shared by the robot-file readers.

    Attributes:
        root_body_name: name of the root body in ``body_names`` of BeyondMimic npz files.
        root_body_agreement_m: how far the (T, 36) layout's root position may be from the root body's, m.
        quat_renormalise_within: root quaternions with |norm - 1| up to this are renormalised, beyond rejected.
        quat_report_above: a renormalisation is recorded as a repair when some |norm - 1| exceeds this.
        max_abs_joint_rad: |q| above this (rad) means the file is in degrees.
    """

    root_body_name: str
    root_body_agreement_m: float
    quat_renormalise_within: float
    quat_report_above: float
    max_abs_joint_rad: float


def _section(data: dict[str, Any], key: str) -> dict[str, Any]:
    value = data.get(key)
    if not isinstance(value, dict):
        raise SchemaError(schemas_root() / _BOUNDS_SCHEMA, key, "expected a mapping")
    return value


def _positive(section: dict[str, Any], prefix: str, key: str) -> float:
    value = section.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise SchemaError(
            schemas_root() / _BOUNDS_SCHEMA, f"{prefix}.{key}", f"expected a positive number, found {value!r}"
        )
    return float(value)


@lru_cache(maxsize=1)
def robot_file_bounds() -> RobotFileBounds:
    """Load and check ``schemas/capture/robot_files.yaml``."""
    data = load_schema(_BOUNDS_SCHEMA, "wbdata.robot_files")
    body = _section(data, "root_body")
    quat = _section(data, "root_quaternion")
    joints = _section(data, "joint_positions")
    name = body.get("name")
    if not isinstance(name, str) or not name:
        raise SchemaError(schemas_root() / _BOUNDS_SCHEMA, "root_body.name", f"expected a body name, found {name!r}")
    bounds = RobotFileBounds(
        root_body_name=name,
        root_body_agreement_m=_positive(body, "root_body", "agreement_m"),
        quat_renormalise_within=_positive(quat, "root_quaternion", "renormalise_within"),
        quat_report_above=_positive(quat, "root_quaternion", "report_above"),
        max_abs_joint_rad=_positive(joints, "joint_positions", "max_abs_rad"),
    )
    if bounds.quat_report_above >= bounds.quat_renormalise_within:
        raise SchemaError(
            schemas_root() / _BOUNDS_SCHEMA, "root_quaternion.report_above", "must be smaller than renormalise_within"
        )
    return bounds


# ---- values -> validated arrays ---------------------------------------------------------------------------------


def _shape_text(shape: tuple[int | None, ...]) -> str:
    """'(T, 3)', '(T, N, 4)': None is T (frames) on the first axis, N (any length) elsewhere."""
    dims = [str(s) if s is not None else ("T" if axis == 0 else "N") for axis, s in enumerate(shape)]
    return "(" + ", ".join(dims) + ")"


def _float_array(path: Path, field: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (None = any length); CaptureError naming the field otherwise."""
    try:
        arr = np.asarray(value)
        if arr.dtype == object:  # only reachable for trusted pickles / object arrays
            arr = arr.astype(np.float64)
    except (ValueError, TypeError, OverflowError) as exc:  # OverflowError: an int like 10**400 from a pickle
        raise CaptureError(path, f"expected numbers of shape {_shape_text(shape)}: {exc}", field=field) from None
    if arr.dtype.kind not in "iuf":
        raise CaptureError(path, f"expected numbers, found dtype {arr.dtype}", field=field)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise CaptureError(path, f"expected shape {_shape_text(shape)}, got {arr.shape}", field=field)
    return arr.astype(np.float64, copy=False)


def _asarray(path: Path, field: str, value: Any) -> np.ndarray:
    try:
        return np.asarray(value)
    except (ValueError, TypeError, OverflowError) as exc:  # ragged lists from a pickle
        raise CaptureError(path, f"not an array: {exc}", field=field) from None


def _fps(path: Path, field: str, value: Any) -> float:
    """One positive, finite rate (Hz) from a scalar, a 0-d or a one-element array."""
    arr = _asarray(path, field, value)
    if arr.dtype.kind not in "iuf" or arr.size != 1:
        raise CaptureError(
            path, f"expected one positive number (Hz), found {arr.dtype} of shape {arr.shape}", field=field
        )
    fps = float(arr.reshape(-1)[0])
    if not math.isfinite(fps) or fps <= 0:
        raise CaptureError(path, f"expected a positive frame rate (Hz), got {fps}", field=field)
    return check_fps(path, fps, field)


def _names(path: Path, field: str, value: Any) -> list[str]:
    arr = _asarray(path, field, value)
    if arr.dtype.kind not in "USO" or arr.ndim != 1:
        raise CaptureError(path, f"expected a list of names, found {arr.dtype} of shape {arr.shape}", field=field)
    return [item.decode("utf-8", "replace") if isinstance(item, bytes) else str(item) for item in arr.tolist()]


def _sdk_order(path: Path, field: str, value: Any) -> np.ndarray:
    """Column index per SDK joint: ``q_sdk = q_file[:, index]``, from the file's joint names."""
    names = _names(path, field, value)
    expected = g1_joint_names()
    if len(names) != len(expected) or len(set(names)) != len(names):
        raise CaptureError(
            path, f"expected the {len(expected)} distinct G1 joint names, got {len(names)} names", field=field
        )
    missing = [n for n in expected if n not in names]
    if missing:
        unknown = [n for n in names if n not in expected]
        raise CaptureError(path, f"not the G1 29-DoF joints: missing {missing[:3]}, unknown {unknown[:3]}", field=field)
    return np.array([names.index(n) for n in expected])


@dataclass(frozen=True)
class _Track:
    """A robot file's content in wbdata conventions (wxyz, SDK order), values not yet checked.

    ``*_fields`` label each column for error messages (the file's own field names); ``quat_field`` labels the
    quaternion as a whole.
    """

    root_pos_m: np.ndarray
    root_quat_wxyz: np.ndarray
    joint_pos_rad: np.ndarray
    fps: float
    pos_fields: tuple[str, ...]
    quat_field: str
    quat_fields: tuple[str, ...]
    joint_fields: tuple[str, ...]


def _columns(base: str, labels: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"{base}[{label}]" for label in labels)


def _check_finite(path: Path, arr: np.ndarray, fields: tuple[str, ...]) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        frame, col = (int(i) for i in np.argwhere(bad)[0])
        raise CaptureError(path, f"value is {arr[frame, col]} (not a finite number)", frame=frame, field=fields[col])


def _unit_root_quats(path: Path, track: _Track, bounds: RobotFileBounds) -> tuple[np.ndarray, list[str]]:
    """Renormalise near-unit root quaternions; reject zero / garbage ones naming the frame."""
    norm = np.linalg.norm(track.root_quat_wxyz, axis=1)
    off = np.abs(norm - 1.0)
    bad = off > bounds.quat_renormalise_within
    if bad.any():
        frame = int(np.argmax(bad))
        raise CaptureError(
            path,
            f"root quaternion has norm {norm[frame]:.4g} (zero or garbage, a rotation has norm 1)",
            frame=frame,
            field=track.quat_field,
        )
    repairs = []
    if off.max() > bounds.quat_report_above:
        count = int(np.count_nonzero(off > bounds.quat_report_above))
        repairs.append(f"renormalised {count} root quaternions (max |norm - 1| = {off.max():.2g})")
    return track.root_quat_wxyz / norm[:, None], repairs


def _check_joint_units(path: Path, track: _Track, bounds: RobotFileBounds) -> None:
    over = np.abs(track.joint_pos_rad) > bounds.max_abs_joint_rad
    if over.any():
        frame, joint = (int(i) for i in np.argwhere(over)[0])
        value = track.joint_pos_rad[frame, joint]
        raise CaptureError(
            path,
            f"joint position {value:.4g} is beyond a full turn ({bounds.max_abs_joint_rad:.4g} rad): "
            "the values look like degrees, not radians (convert with numpy.deg2rad)",
            frame=frame,
            field=track.joint_fields[joint],
        )


def _resample(track: _Track, target_fps: float) -> _Track:
    """Resample to ``target_fps`` over the same time span: linear position and joints, slerp root quaternion."""
    times_s = np.arange(track.joint_pos_rad.shape[0]) / track.fps
    out = resample_uniform(
        times_s,
        target_fps,
        positions={"root_pos": track.root_pos_m, "joints": track.joint_pos_rad},
        quaternions_wxyz={"root_quat": track.root_quat_wxyz},
    )
    return replace(
        track,
        root_pos_m=out.positions["root_pos"],
        root_quat_wxyz=out.quaternions_wxyz["root_quat"],
        joint_pos_rad=out.positions["joints"],
        fps=out.fps,
    )


def _finish(
    path: Path, reader: _RobotReaderBase, track: _Track, config: IngestConfig, details: dict[str, Any]
) -> CaptureResult:
    """Check values, apply target_fps / min_segment_s, and build the CaptureResult with one RobotMotion."""
    bounds = robot_file_bounds()
    num_frames = track.joint_pos_rad.shape[0]
    if num_frames < 2:
        raise CaptureError(path, f"a motion needs at least 2 frames, the file has {num_frames}")
    _check_finite(path, track.root_pos_m, track.pos_fields)
    check_positions(path, track.root_pos_m, lambda col: track.pos_fields[col])
    _check_finite(path, track.root_quat_wxyz, track.quat_fields)
    _check_finite(path, track.joint_pos_rad, track.joint_fields)
    quat, repairs = _unit_root_quats(path, track, bounds)
    track = replace(track, root_quat_wxyz=quat)
    _check_joint_units(path, track, bounds)

    duration_s = (num_frames - 1) / track.fps
    if duration_s < config.min_segment_s:
        repairs.append(
            f"dropped the motion: {duration_s:.3f} s is shorter than min_segment_s ({config.min_segment_s} s)"
        )
        return CaptureResult(segments=[], repairs=repairs, format=reader.name)
    conversions = list(details.pop("conversions", []))
    source_fps = track.fps
    if config.target_fps is not None and not math.isclose(config.target_fps, track.fps, rel_tol=1e-9):
        track = _resample(track, config.target_fps)
        if track.joint_pos_rad.shape[0] < 2:
            raise CaptureError(path, f"too short to resample to {config.target_fps} Hz")
        conversions.append(f"resampled from {source_fps:g} Hz to {track.fps:g} Hz")
    source = {
        "format": reader.name,
        "path": str(path.resolve()),
        "sha256": sha256_file(path),
        "reader_version": reader.version,
        "fps": track.fps,
        "frames": int(track.joint_pos_rad.shape[0]),
        "source_fps": source_fps,
        "source_frames": num_frames,
        **details,
        "conversions": conversions,
        "repairs": list(repairs),
    }
    try:
        motion = RobotMotion(
            root_pos_world_m=track.root_pos_m,
            root_quat_world_wxyz=track.root_quat_wxyz,
            joint_pos_rad=track.joint_pos_rad,
            fps=track.fps,
            source=source,
        )
    except MotionValidationError as exc:  # the checks above should make this unreachable
        raise CaptureError(path, f"invalid robot motion: {exc}") from None
    return CaptureResult(segments=[motion], repairs=repairs, format=reader.name)


def _require_nonempty_file(path: Path) -> None:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise CaptureError(path, f"cannot read the file: {exc.strerror or exc}") from None
    if not path.is_file():
        raise CaptureError(path, "not a file")
    if size == 0:
        raise CaptureError(path, "empty file")


class _RobotReaderBase:
    name = ""
    version = 1
    suffixes: tuple[str, ...] = ()


# ---- BeyondMimic / holosoma npz -----------------------------------------------------------------------------------

_NPZ_KEYS = ("joint_pos", "fps", "joint_names", "body_pos_w", "body_quat_w", "body_names")
_ROOT_XYZ = ("root_x", "root_y", "root_z")
_ROOT_WXYZ = ("root_qw", "root_qx", "root_qy", "root_qz")


class BeyondMimicReader(_RobotReaderBase):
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
        _require_nonempty_file(path)
        bounds = robot_file_bounds()
        check_npz_sizes(path)  # declared array sizes, before anything is decompressed
        arrays = read_npz_arrays(path, _NPZ_KEYS, config.trust_pickle)
        for key in ("joint_pos", "fps"):
            if key not in arrays:
                raise CaptureError(path, "missing (a BeyondMimic/holosoma motion npz has joint_pos and fps)", field=key)
        fps = _fps(path, "fps", arrays["fps"])
        num_joints = len(g1_joint_names())
        raw = _asarray(path, "joint_pos", arrays["joint_pos"])
        if raw.ndim != 2 or raw.shape[1] not in (7 + num_joints, num_joints):
            raise CaptureError(
                path,
                f"expected shape (T, {7 + num_joints}) (root xyz + root wxyz + {num_joints} joints) or "
                f"(T, {num_joints}) (joints, root in body_pos_w/body_quat_w), got {raw.shape}",
                field="joint_pos",
            )
        joint_pos = _float_array(path, "joint_pos", raw, (None, raw.shape[1]))
        num_frames, width = joint_pos.shape
        holosoma = width == 7 + num_joints
        joints = joint_pos[:, 7:] if holosoma else joint_pos
        conversions: list[str] = []
        if "joint_names" in arrays:
            order = _sdk_order(path, "joint_names", arrays["joint_names"])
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
                far = gap > bounds.root_body_agreement_m  # NaN compares False: reported by the finite check
                if far.any():
                    frame = int(np.argmax(far))
                    raise CaptureError(
                        path,
                        f"the root position in joint_pos[:, 0:3] is {gap[frame]:.3g} m from body "
                        f"'{bounds.root_body_name}' in body_pos_w (is joint_pos really [xyz, wxyz, joints]?)",
                        frame=frame,
                        field="joint_pos",
                    )
            track = _Track(
                root_pos,
                root_quat,
                joints,
                fps,
                pos_fields=_columns("joint_pos", _ROOT_XYZ),
                quat_field="joint_pos[:, 3:7]",
                quat_fields=_columns("joint_pos", _ROOT_WXYZ),
                joint_fields=_columns("joint_pos", g1_joint_names()),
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
            body_label = f"{bounds.root_body_name}" if body[2] else "body 0"
            track = _Track(
                body[0],
                body[1],
                joints,
                fps,
                pos_fields=_columns(f"body_pos_w[{body_label}]", ("x", "y", "z")),
                quat_field=f"body_quat_w[{body_label}]",
                quat_fields=_columns(f"body_quat_w[{body_label}]", ("w", "x", "y", "z")),
                joint_fields=_columns("joint_pos", g1_joint_names()),
            )
            layout = f"BeyondMimic joint_pos (T, 29), root from body_pos_w/body_quat_w[{body_label}]"
        details = {"layout": layout, "root_quat_convention_in_file": "wxyz", "conversions": conversions}
        return _finish(path, self, track, config, details)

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
        body_pos = _float_array(path, "body_pos_w", arrays["body_pos_w"], (num_frames, None, 3))
        body_quat = _float_array(path, "body_quat_w", arrays["body_quat_w"], (num_frames, body_pos.shape[1], 4))
        if body_pos.shape[1] == 0:
            raise CaptureError(path, "expected at least one body, got shape (T, 0, 3)", field="body_pos_w")
        if "body_names" not in arrays:
            return body_pos[:, 0], body_quat[:, 0], False
        names = _names(path, "body_names", arrays["body_names"])
        if len(names) != body_pos.shape[1]:
            raise CaptureError(
                path, f"{len(names)} names for {body_pos.shape[1]} bodies of body_pos_w", field="body_names"
            )
        if bounds.root_body_name not in names:
            if not required:
                return None
            raise CaptureError(path, f"no body named '{bounds.root_body_name}' (the G1 root)", field="body_names")
        index = names.index(bounds.root_body_name)
        return body_pos[:, index], body_quat[:, index], True


# ---- GMR pkl ------------------------------------------------------------------------------------------------------

_PICKLE_SUFFIXES = (".pkl", ".pickle")


class GmrPickleReader(_RobotReaderBase):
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
        _require_nonempty_file(path)
        if not config.trust_pickle:
            raise untrusted_error(path, "a GMR .pkl file is a Python pickle; reading it")
        try:
            with open(path, "rb") as fh:
                data = restricted_load(path, fh)
        except OSError as exc:
            raise CaptureError(path, f"cannot read the file: {exc.strerror or exc}") from None
        if not isinstance(data, dict):
            raise CaptureError(
                path, f"expected a dict with root_pos, root_rot, dof_pos, fps; found {type(data).__name__}"
            )
        for key in ("root_pos", "root_rot", "dof_pos", "fps"):
            if key not in data:
                raise CaptureError(path, "missing (a GMR pkl has root_pos, root_rot, dof_pos and fps)", field=key)
        fps = _fps(path, "fps", data["fps"])
        num_joints = len(g1_joint_names())
        root_pos = _float_array(path, "root_pos", data["root_pos"], (None, 3))
        num_frames = root_pos.shape[0]
        root_rot_xyzw = _float_array(path, "root_rot", data["root_rot"], (num_frames, 4))
        dof_pos = _float_array(path, "dof_pos", data["dof_pos"], (num_frames, num_joints))
        conversions = ["root quaternion xyzw -> wxyz"]
        if data.get("dof_names") is not None:
            order = _sdk_order(path, "dof_names", data["dof_names"])
            dof_pos = dof_pos[:, order]
            if not np.array_equal(order, np.arange(num_joints)):
                conversions.append("joints reordered from the file's dof_names to the Unitree SDK order")
        track = _Track(
            root_pos,
            quat_xyzw_to_wxyz(root_rot_xyzw),
            dof_pos,
            fps,
            pos_fields=_columns("root_pos", ("x", "y", "z")),
            quat_field="root_rot",
            quat_fields=_columns("root_rot", ("w", "x", "y", "z")),
            joint_fields=_columns("dof_pos", g1_joint_names()),
        )
        details = {"layout": "GMR pkl dict", "root_quat_convention_in_file": "xyzw", "conversions": conversions}
        return _finish(path, self, track, config, details)


# ---- robot CSV ----------------------------------------------------------------------------------------------------

_CSV_ROOT = ("x", "y", "z", "qx", "qy", "qz", "qw")


def _csv_column_names() -> tuple[str, ...]:
    """Name of each of the 36 CSV columns, in file order."""
    return _CSV_ROOT + g1_joint_names()


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _numeric_row(line: str, width: int | None = None) -> bool:
    """True when every comma-separated field of ``line`` is a number (and there are ``width`` of them)."""
    fields = line.split(",")
    return (width is None or len(fields) == width) and all(_is_number(f) for f in fields)


def _locate_bad_row(path: Path, data_lines: list[str], first_line_no: int, width: int) -> CaptureError | None:
    """Error path only: the first data row that does not parse as ``width`` numbers, as a CaptureError."""
    frame = 0
    for offset, line in enumerate(data_lines):
        content = line.split("#", 1)[0]
        if not content.strip():
            continue
        fields = content.split(",")
        line_no = first_line_no + offset
        if len(fields) != width:
            return CaptureError(
                path,
                f"line {line_no} has {len(fields)} values, expected {width} (truncated or malformed row)",
                frame=frame,
                field="row",
            )
        for col, text in enumerate(fields):
            if not _is_number(text):
                return CaptureError(
                    path,
                    f"line {line_no}: {text.strip()!r} is not a number",
                    frame=frame,
                    field=f"column {col + 1} ({_csv_column_names()[col]})",
                )
        frame += 1
    return None


class RobotCsvReader(_RobotReaderBase):
    """Robot CSV: ``x, y, z, qx, qy, qz, qw, q0..q28`` per row, rate ``IngestConfig.robot_csv_fps``.

    Root quaternion convention: **xyzw** (scalar last, columns 4-7) in the file; converted to wxyz.
    """

    name = "robot_csv"
    version = 1
    suffixes = (".csv",)

    def sniff(self, path: Path, head: bytes) -> bool:
        """Suffix .csv, or a first line of 36 comma-separated numbers."""
        if Path(path).suffix.lower() == ".csv":
            return True
        first = head.split(b"\n", 1)[0].decode("utf-8-sig", "replace").strip()
        return _numeric_row(first, len(_csv_column_names()))

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        path = Path(path)
        _require_nonempty_file(path)
        columns = _csv_column_names()
        width = len(columns)
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise CaptureError(path, f"not a UTF-8 text file (byte {exc.start})") from None
        except OSError as exc:
            raise CaptureError(path, f"cannot read the file: {exc.strerror or exc}") from None
        check_count(path, text.count("\n") + 1, "max_lines", "lines")
        lines = text.splitlines()
        first = next((i for i, line in enumerate(lines) if line.strip()), None)
        if first is None:
            raise CaptureError(path, "empty file (no rows)")
        # A header names columns: no field of it is a number. A row with some numbers is data (maybe malformed).
        header = not any(_is_number(f) for f in lines[first].split("#", 1)[0].split(","))
        start = first + 1 if header else first
        data_lines = lines[start:]
        if not any(line.split("#", 1)[0].strip() for line in data_lines):
            raise CaptureError(path, "no data rows after the header")
        try:
            table = np.loadtxt(data_lines, delimiter=",", dtype=np.float64, ndmin=2, comments="#")
        except ValueError as exc:
            located = _locate_bad_row(path, data_lines, start + 1, width)
            raise (located or CaptureError(path, f"not a numeric CSV: {exc}")) from None
        if table.shape[1] != width:
            raise CaptureError(
                path,
                f"expected {width} columns (x, y, z, qx, qy, qz, qw, then {width - 7} joint positions in Unitree SDK "
                f"order), found {table.shape[1]}",
                field="columns",
            )
        fields = tuple(f"column {i + 1} ({name})" for i, name in enumerate(columns))
        track = _Track(
            table[:, 0:3],
            quat_xyzw_to_wxyz(table[:, 3:7]),
            table[:, 7:],
            float(config.robot_csv_fps),
            pos_fields=fields[0:3],
            quat_field="columns 4-7 (qx, qy, qz, qw)",
            quat_fields=(fields[6], fields[3], fields[4], fields[5]),
            joint_fields=fields[7:],
        )
        details = {
            "layout": "robot CSV: x, y, z, qx, qy, qz, qw, 29 joints",
            "root_quat_convention_in_file": "xyzw",
            "header_row": header,
            "conversions": ["root quaternion xyzw -> wxyz", f"rate {config.robot_csv_fps:g} Hz from robot_csv_fps"],
        }
        return _finish(path, self, track, config, details)
