"""The SMPL-family parameters of an AMASS-style npz: loading (never unpickled unless trusted), field parsing with
errors naming the field and frame, and :class:`SmplSequence`.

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
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wbdata.capture.body_model import (
    FamilyLayout,
    family_for_pose_width,
    family_layout,
    family_names,
    genders,
)
from wbdata.capture.limits import check_fps, check_npz_sizes, check_positions
from wbdata.capture.safe_npz import read_npz_arrays
from wbdata.errors import CaptureError
from wbdata.rotations import axis_angle_to_matrix

FRAME_RATE_KEYS = ("mocap_framerate", "mocap_frame_rate")
CONVENTION = "amass_zup"


def load_npz_members(path: Path, trust_pickle: bool) -> dict[str, np.ndarray]:
    """Every array member of an npz, never unpickled unless ``trust_pickle`` (then only through the restricted
    unpickler of :mod:`wbdata.capture.safe_npz`). A truncated or garbled file raises CaptureError, and so does one
    whose arrays declare more than the input limits allow (checked on the headers, before anything is decoded)."""
    check_npz_sizes(path)
    return read_npz_arrays(path, None, trust_pickle)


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
