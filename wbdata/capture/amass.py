"""AMASS-style SMPL-family npz captures -> HumanMotion.

File contents (AMASS conventions):
    poses: (N, 72) SMPL, (N, 156) SMPL+H or (N, 165) SMPL-X local axis-angle rotations, rad, 3 per model joint
        (``schemas/capture/smpl_families.yaml``); or the SMPL-X style separate keys ``root_orient`` (N, 3),
        ``pose_body`` (N, 63) and the optional ``pose_jaw`` / ``pose_eye`` / ``pose_hand`` (family from
        ``surface_model_type``, else SMPL-X when jaw/eye keys are present, else SMPL+H).
    trans: (N, 3) root translation, m: the pelvis joint is at J_0(betas) + trans.
    betas: (B,) shape coefficients (any B; missing = mean shape). gender: str or bytes (missing = neutral).
    mocap_framerate or mocap_frame_rate: Hz.
    wbdata extensions (written by ``wbdata.capture.smpl_export``): skeleton_rest_joints_m (24, 3) and
    skeleton_parents (24,), the capture's own rigid skeleton; joints (N, 24, 3) m; frame_valid (N,) bool;
    subject_height_m ().
World: AMASS is Z-up already (the root orientation carries SMPL's Y-up -> Z-up turn); positions are kept as they are.

Joint positions come from the first of these that the file and config allow:
    1. the capture's own skeleton (``skeleton_rest_joints_m``): rigid FK of the pose chain
       (``wbdata.capture.skeleton_fk``); a body model with the file's betas would not be that skeleton;
    2. the SMPL-family body model of the file's family and gender, when ``config.smpl_model_dir`` holds it
       (``wbdata.capture.body_model``); subject height from its rest mesh;
    3. a ``joints`` array in the file: (N, 24, 3) in SMPL-24 order, or (N, >= J, 3) in the model's own joint order
       (J = 24 / 52 / 55, as smplx outputs them; SMPL-24 joints are picked as in ``smpl_families.yaml``);
    4. otherwise a CaptureError that says what to provide.
SMPL-X expression coefficients, if a file has them, are not applied (zero expression).
Orientations: global rotations G_j = G_parent(j) @ R_j over the SMPL-24 chain (hand joints: the family's hand
joint, see ``smpl_families.yaml``), mapped to canonical joint frames with ``frame_convention("amass_zup")``.

The file is loaded with ``allow_pickle=False``; object members are refused (UntrustedFileError) unless
``config.trust_pickle`` is set.
"""

from __future__ import annotations

import pickle
import re
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.capture.anthropometry import estimate_subject_height_m
from wbdata.capture.base import CaptureResult
from wbdata.capture.body_model import (
    BodyModelError,
    FamilyLayout,
    body_joints_m,
    family_for_pose_width,
    family_layout,
    family_names,
    genders,
    load_body_model,
    model_file_candidates,
    rest_height_m,
)
from wbdata.capture.config import IngestConfig
from wbdata.capture.frames import frame_convention
from wbdata.capture.limits import check_fps, check_npz_sizes, check_positions
from wbdata.capture.resample import resample_uniform
from wbdata.capture.safe_npz import npz_member_names, read_npz_arrays
from wbdata.capture.skeleton_fk import global_rotations, joint_positions
from wbdata.errors import CaptureError, MotionValidationError
from wbdata.io import sha256_file
from wbdata.motion import HumanMotion
from wbdata.rotations import axis_angle_to_matrix, matrix_to_quat_wxyz
from wbdata.skeleton import smpl24

FRAME_RATE_KEYS = ("mocap_framerate", "mocap_frame_rate")
CONVENTION = "amass_zup"
_READ_ERRORS = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error)
_UNPICKLE_ERRORS = _READ_ERRORS + (pickle.UnpicklingError, AttributeError, ImportError, TypeError, IndexError)


# ---- loading ------------------------------------------------------------------------------------------------
def load_npz_members(path: Path, trust_pickle: bool) -> dict[str, np.ndarray]:
    """Every array member of an npz, never unpickled unless ``trust_pickle`` (then only through the restricted
    unpickler of :mod:`wbdata.capture.safe_npz`). A truncated or garbled file raises CaptureError, and so does one
    whose arrays declare more than the input limits allow (checked on the headers, before anything is decoded)."""
    check_npz_sizes(path)
    return read_npz_arrays(path, None, trust_pickle)


# ---- field parsing ------------------------------------------------------------------------------------------
def _first_bad_frame(arr: np.ndarray) -> int:
    return int(np.argwhere(~np.isfinite(arr))[0][0])


def float_field(
    path: Path, arrays: dict[str, np.ndarray], key: str, shape: tuple[int | None, ...], *, per_frame: bool = True
) -> np.ndarray:
    """``arrays[key]`` as float64 of ``shape`` (None = any), finite; CaptureError names the field (and frame)."""
    if key not in arrays:
        raise CaptureError(path, "missing", field=key)
    raw = arrays[key]
    if np.iscomplexobj(raw):
        raise CaptureError(path, f"expected real numbers, found dtype {np.asarray(raw).dtype}", field=key)
    try:
        arr = np.asarray(raw).astype(np.float64)
    except (TypeError, ValueError):
        raise CaptureError(path, f"expected numbers, found dtype {np.asarray(raw).dtype}", field=key) from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise CaptureError(path, f"expected shape {want}, got {arr.shape}", field=key)
    if not np.all(np.isfinite(arr)):
        frame = _first_bad_frame(arr) if per_frame and arr.ndim else None
        raise CaptureError(path, "non-finite value (NaN or inf)", frame=frame, field=key)
    return arr


def text_field(path: Path, arrays: dict[str, np.ndarray], key: str) -> str | None:
    """A one-element string field (str, bytes, np.bytes_, 0-d or 1-element arrays), lower-cased; None if absent."""
    if key not in arrays:
        return None
    value = np.asarray(arrays[key])
    if value.size != 1:
        raise CaptureError(path, f"expected one string, got shape {value.shape}", field=key)
    item = value.reshape(-1)[0]
    if isinstance(item, bytes):
        try:
            item = item.decode("utf-8")
        except UnicodeDecodeError:
            raise CaptureError(path, "bytes are not UTF-8 text", field=key) from None
    if not isinstance(item, str):
        raise CaptureError(path, f"expected a string, found {type(item).__name__}", field=key)
    text = item.strip().lower()
    match = re.fullmatch(r"b'(.*)'", text)  # str(b'male') written by some converters
    return match.group(1) if match else text


def frame_rate_hz(path: Path, arrays: dict[str, np.ndarray]) -> float:
    """The capture frame rate (``mocap_framerate`` or ``mocap_frame_rate``), Hz."""
    for key in FRAME_RATE_KEYS:
        if key in arrays:
            value = float_field(path, arrays, key, (None,) * np.asarray(arrays[key]).ndim, per_frame=False)
            if value.size != 1 or not value.reshape(-1)[0] > 0:
                raise CaptureError(path, f"expected one positive number, got {value.reshape(-1)[:3]}", field=key)
            return check_fps(path, float(value.reshape(-1)[0]), key)
    raise CaptureError(
        path,
        f"missing frame rate (expected '{FRAME_RATE_KEYS[0]}' or '{FRAME_RATE_KEYS[1]}')",
        field=FRAME_RATE_KEYS[0],
    )


@dataclass(frozen=True)
class SmplSequence:
    """The SMPL-family parameters of one file.

    Attributes:
        layout: the family.
        full_pose_rad: (N, 3 * layout.num_joints) local axis-angle per model joint, rad.
        trans_m: (N, 3) root translation, m, AMASS world.
        betas: (B,) shape coefficients.
        gender: neutral | male | female.
        fps: frame rate, Hz.
        pose_field: the field(s) the pose came from (for messages).
    """

    layout: FamilyLayout
    full_pose_rad: np.ndarray
    trans_m: np.ndarray
    betas: np.ndarray
    gender: str
    fps: float
    pose_field: str

    @property
    def num_frames(self) -> int:
        return int(self.full_pose_rad.shape[0])


def _family_of_separate_keys(path: Path, arrays: dict[str, np.ndarray]) -> FamilyLayout:
    declared = text_field(path, arrays, "surface_model_type")
    if declared is not None:
        name = declared.replace("+", "").replace("-", "")
        if name not in family_names():
            raise CaptureError(
                path,
                f"unknown body model '{declared}' (known: {', '.join(family_names())})",
                field="surface_model_type",
            )
        return family_layout(name)
    return family_layout("smplx" if ("pose_jaw" in arrays or "pose_eye" in arrays) else "smplh")


def _pose(path: Path, arrays: dict[str, np.ndarray]) -> tuple[FamilyLayout, np.ndarray, str]:
    """(family, (N, 3J) full pose, field name) from ``poses`` or the separate keys."""
    if "poses" in arrays:
        poses = float_field(path, arrays, "poses", (None, None))
        layout = family_for_pose_width(poses.shape[1])
        if layout is None:
            widths = ", ".join(f"{family_layout(n).pose_width} ({n})" for n in family_names())
            raise CaptureError(path, f"expected {widths} values per frame, got {poses.shape[1]}", field="poses")
        declared = text_field(path, arrays, "surface_model_type")
        if declared is not None and declared.replace("+", "").replace("-", "") != layout.name:
            raise CaptureError(
                path,
                f"poses has {poses.shape[1]} values per frame ({layout.name}) but surface_model_type is '{declared}'",
                field="surface_model_type",
            )
        return layout, poses, "poses"
    if "root_orient" not in arrays:
        raise CaptureError(path, "no pose: expected 'poses' or 'root_orient' + 'pose_body'", field="poses")
    layout = _family_of_separate_keys(path, arrays)
    num_frames = float_field(path, arrays, "root_orient", (None, 3)).shape[0]
    parts = []
    for key, width in layout.separate_keys:
        if key in arrays or key in ("root_orient", "pose_body"):
            parts.append(float_field(path, arrays, key, (num_frames, width)))
        else:
            parts.append(np.zeros((num_frames, width)))
    return layout, np.concatenate(parts, axis=1), "root_orient/pose_body"


def _betas(path: Path, arrays: dict[str, np.ndarray], repairs: list[str]) -> np.ndarray:
    if "betas" not in arrays:
        repairs.append("no betas in the file: mean body shape")
        return np.zeros(0)
    betas = float_field(path, arrays, "betas", (None,) * max(np.asarray(arrays["betas"]).ndim, 1), per_frame=False)
    if betas.ndim == 1:
        return betas
    if betas.ndim == 2 and np.allclose(betas, betas[:1]):
        return betas[0]
    raise CaptureError(path, f"expected shape (B,) (one body shape), got {betas.shape}", field="betas")


def parse_sequence(path: Path, arrays: dict[str, np.ndarray], repairs: list[str]) -> SmplSequence:
    """Validate and collect the SMPL parameters of a loaded file; notes go to ``repairs``."""
    layout, pose, pose_field = _pose(path, arrays)
    num_frames = pose.shape[0]
    if num_frames < 2:
        raise CaptureError(path, f"a motion needs at least 2 frames, got {num_frames}", field=pose_field)
    trans = float_field(path, arrays, "trans", (num_frames, 3))
    check_positions(path, trans, lambda col: f"trans[{'xyz'[col]}]")
    gender = text_field(path, arrays, "gender")
    if gender is None:
        repairs.append("no gender in the file: neutral")
        gender = "neutral"
    if gender not in genders():
        raise CaptureError(path, f"unknown gender '{gender}' (known: {', '.join(genders())})", field="gender")
    return SmplSequence(
        layout, pose, trans, _betas(path, arrays, repairs), gender, frame_rate_hz(path, arrays), pose_field
    )


def smpl24_local_rotations(seq: SmplSequence) -> np.ndarray:
    """(N, 24, 3, 3) local rotations of the SMPL-24 joints (SMPL model axes)."""
    pose = seq.full_pose_rad.reshape(seq.num_frames, seq.layout.num_joints, 3)
    return axis_angle_to_matrix(pose[:, seq.layout.smpl24_index])


# ---- joint positions ----------------------------------------------------------------------------------------
def _positions_from_skeleton(
    path: Path, arrays: dict[str, np.ndarray], global_rot: np.ndarray, trans: np.ndarray
) -> np.ndarray:
    skel = smpl24()
    rest = float_field(path, arrays, "skeleton_rest_joints_m", (skel.num_joints, 3), per_frame=False)
    if "skeleton_parents" in arrays:
        parents = np.asarray(arrays["skeleton_parents"])
        if parents.shape != skel.parents.shape or not np.array_equal(parents, skel.parents):
            raise CaptureError(
                path, "expected the SMPL-24 parents (schemas/skeletons/smpl24.yaml)", field="skeleton_parents"
            )
    return joint_positions(global_rot, skel.parents, rest, trans)


def _positions_from_array(
    path: Path, arrays: dict[str, np.ndarray], layout: FamilyLayout, num_frames: int
) -> np.ndarray:
    joints = float_field(path, arrays, "joints", (num_frames, None, 3))
    count = joints.shape[1]
    if count == smpl24().num_joints:
        return joints
    if count >= layout.num_joints:
        return joints[:, layout.smpl24_index]
    raise CaptureError(
        path,
        f"expected (N, 24, 3) SMPL-24 joints or (N, >= {layout.num_joints}, 3) {layout.name} "
        f"joints, got {count} joints",
        field="joints",
    )


def _missing_positions_error(path: Path, seq: SmplSequence, model_dir: str | None, reason: str = "") -> CaptureError:
    example = model_file_candidates("DIR", seq.layout.name, seq.gender)[0]
    where = f"{reason}; " if reason else ""
    return CaptureError(
        path,
        f"{where}joint positions need the {seq.layout.name} body model (gender {seq.gender}): pass --smpl-models DIR "
        f"or set WBDATA_SMPL_MODELS to a directory holding it (e.g. {example}), or store a 'joints' array "
        "(N, 24, 3) in SMPL-24 order in the file",
        field="joints" if model_dir is None else None,
    )


def joint_positions_m(
    path: Path,
    arrays: dict[str, np.ndarray],
    config: IngestConfig,
    seq: SmplSequence,
    global_rot: np.ndarray,
    repairs: list[str],
) -> tuple[np.ndarray, float | None, str, dict[str, Any] | None]:
    """(N, 24, 3) joint positions, m, AMASS world, by the first source available (see the module docstring).

    Returns:
        positions, the subject height (m) when the source defines it (body model rest mesh) else None, the
        source name (``capture_skeleton`` | ``body_model`` | ``joints_array``), body-model provenance or None.
    """
    if "skeleton_rest_joints_m" in arrays:
        return _positions_from_skeleton(path, arrays, global_rot, seq.trans_m), None, "capture_skeleton", None
    if config.smpl_model_dir:
        try:
            model = load_body_model(config.smpl_model_dir, seq.layout.name, seq.gender, max(seq.betas.size, 1))
        except BodyModelError as exc:
            if "joints" not in arrays:
                raise _missing_positions_error(path, seq, config.smpl_model_dir, str(exc)) from None
            repairs.append(f"body model unavailable ({exc}); used the file's joints array")
        else:
            if seq.betas.size > model.num_betas:
                repairs.append(
                    f"betas[{model.num_betas}:{seq.betas.size}] ignored: the model has "
                    f"{model.num_betas} shape components"
                )
            positions = body_joints_m(model, seq.full_pose_rad, seq.betas, seq.trans_m)
            provenance = {"path": str(model.path), "sha256": model.sha256, "num_betas": model.num_betas}
            return positions, rest_height_m(model, seq.betas), "body_model", provenance
    if "joints" in arrays:
        return _positions_from_array(path, arrays, seq.layout, seq.num_frames), None, "joints_array", None
    raise _missing_positions_error(path, seq, None)


# ---- the reader ---------------------------------------------------------------------------------------------
class AmassReader:
    """AMASS-style SMPL / SMPL+H / SMPL-X npz (see the module docstring)."""

    name = "amass"
    version = 1
    suffixes = (".npz",)

    def sniff(self, path: Path, head: bytes) -> bool:
        """A zip whose members include trans.npy and poses.npy (or root_orient.npy + pose_body.npy)."""
        names = npz_member_names(path, head)
        has_pose = "poses.npy" in names or {"root_orient.npy", "pose_body.npy"} <= names
        return "trans.npy" in names and has_pose

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        path = Path(path)
        arrays = load_npz_members(path, config.trust_pickle)
        repairs: list[str] = []
        seq = parse_sequence(path, arrays, repairs)
        skel = smpl24()
        global_rot = global_rotations(smpl24_local_rotations(seq), skel.parents)
        frame_valid = np.ones(seq.num_frames, bool)
        if "frame_valid" in arrays:
            frame_valid = np.asarray(arrays["frame_valid"])
            if frame_valid.dtype != bool or frame_valid.shape != (seq.num_frames,):
                raise CaptureError(path, f"expected ({seq.num_frames},) bool", field="frame_valid")
        positions, height, joints_from, body_model = joint_positions_m(path, arrays, config, seq, global_rot, repairs)
        conv = frame_convention(CONVENTION)
        positions = conv.positions(positions)
        quat = matrix_to_quat_wxyz(conv.rotations(global_rot))
        if height is None:
            if "subject_height_m" in arrays:
                height = float(float_field(path, arrays, "subject_height_m", (), per_frame=False))
            else:
                height = estimate_subject_height_m(positions, frame_valid)
        timestamps = np.arange(seq.num_frames) / seq.fps
        fps = seq.fps
        if config.target_fps is not None and not np.isclose(config.target_fps, seq.fps):
            grid = resample_uniform(
                timestamps,
                config.target_fps,
                positions={"joints": positions},
                quaternions_wxyz={"joints": quat},
                flags={"valid": frame_valid},
            )
            positions, quat = grid.positions["joints"], grid.quaternions_wxyz["joints"]
            frame_valid, timestamps, fps = grid.flags["valid"], grid.timestamps_s, grid.fps
            repairs.append(f"resampled {seq.fps:g} Hz -> {fps:g} Hz")
        source = {
            "format": self.name,
            "reader_version": self.version,
            "path": str(path),
            "sha256": sha256_file(path),
            "family": seq.layout.name,
            "gender": seq.gender,
            "num_betas": int(seq.betas.size),
            "fps_source": seq.fps,
            "joints_from": joints_from,
            "body_model": body_model,
            "conversions": [CONVENTION],
            "repairs": list(repairs),
        }
        try:
            motion = HumanMotion(
                joint_pos_world_m=positions,
                joint_quat_world_wxyz=quat,
                timestamps_s=timestamps,
                fps=fps,
                subject_height_m=height,
                frame_valid=frame_valid,
                source=source,
            )
        except MotionValidationError as exc:
            raise CaptureError(path, str(exc)) from None
        if motion.duration_s < config.min_segment_s:
            repairs.append(
                f"dropped the sequence: {motion.duration_s:.3f} s is shorter than min_segment_s "
                f"{config.min_segment_s:g} s"
            )
            return CaptureResult(segments=[], repairs=repairs, format=self.name)
        return CaptureResult(segments=[motion], repairs=repairs, format=self.name)
