"""HumanMotion -> AMASS-style SMPL motion sequence npz (the paper's "PICO -> SMPL motion sequence" export).

The export writes SMPL (24-joint, 72-value) poses in the AMASS Z-up world, plus the capture's own rigid skeleton so
that the sequence is reproduced without SMPL model files (``wbdata.capture.amass.reader.AmassReader`` reads it back
through that skeleton):

    poses (T, 72)              local axis-angle rotations, rad, SMPL convention; root_orient (poses[:, :3]) holds
                               the world turn, so the body stands in the AMASS Z-up world.
    trans (T, 3)               m; pelvis world position = skeleton_rest_joints_m[0] + trans (AMASS).
    mocap_framerate ()         Hz.
    gender (), betas (10,)     "neutral", zeros: no SMPL shape is fitted (the skeleton below is the body).
    skeleton_rest_joints_m (24, 3)  rest (T-pose) joint positions, m, SMPL model frame (Y up, facing +Z).
    skeleton_parents (24,)     SMPL-24 parents.
    joints (T, 24, 3)          the captured joint positions, m, AMASS world.
    frame_valid (T,), subject_height_m ()  carried over from the motion (wbdata extensions).

Inverse of the reader's mapping: canonical joint rotation R_j (wbdata world) -> SMPL global rotation
G_j = M^T R_j C^T (M, C of ``frame_convention("amass_zup")``), local R_j = G_parent^T G_j. The rest skeleton is
the median bone offset in each parent's frame (``skeleton_fk.rest_offsets_from_motion``) over valid frames.

Non-rigid captures: if FK of that rigid skeleton misses a captured joint by more than ``max_fk_error_m``
(``schemas/capture/smpl_export.yaml``) on any valid frame, the export refuses with MotionValidationError naming the
joint, the frame, the error and the bone's length range; nothing is written. The SMPL pose format cannot
represent varying bone lengths, and a silently distorted export would be worse than none.
Hand joints (the 26-joint OpenXR hands) are not exported: SMPL-24 has no fingers.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Annotated

import numpy as np
import pydantic
from pydantic import NonNegativeInt, PositiveFloat

from wbdata.capture.frames import frame_convention
from wbdata.capture.skeleton_fk import (
    joint_positions,
    local_rotations,
    rest_offsets_from_motion,
    rest_positions_from_offsets,
)
from wbdata.errors import MotionValidationError
from wbdata.io import save_npz_atomic
from wbdata.motion import HumanMotion
from wbdata.rotations import matrix_to_axis_angle, quat_wxyz_to_matrix
from wbdata.schema import Contract, load_contract
from wbdata.skeleton import smpl24

SMPL_SEQUENCE_FORMAT = "wbdata.smpl_sequence/1"
CONVENTION = "amass_zup"
_REL = "capture/smpl_export.yaml"


class ExportSettings(Contract):
    """``schemas/capture/smpl_export.yaml`` (see the file for each key)."""

    max_fk_error_m: PositiveFloat
    gender: str
    num_betas: NonNegativeInt
    rest_root_m: Annotated[list[float], pydantic.Field(min_length=3, max_length=3)]


@lru_cache(maxsize=1)
def export_settings() -> ExportSettings:
    """``schemas/capture/smpl_export.yaml``, validated."""
    return load_contract(ExportSettings, _REL, kind="wbdata.smpl_export")


def smpl_global_rotations(motion: HumanMotion) -> np.ndarray:
    """(T, 24, 3, 3) SMPL global joint rotations (rest axes -> AMASS world) of the motion's canonical frames."""
    conv = frame_convention(CONVENTION)
    canonical = quat_wxyz_to_matrix(motion.joint_quat_world_wxyz)
    return conv.world_to_wbdata.T @ canonical @ conv.canonical_to_joint_rest.T


def fit_rest_skeleton(global_rot: np.ndarray, joint_pos_m: np.ndarray, frame_valid: np.ndarray) -> np.ndarray:
    """(24, 3) rest joint positions, m, SMPL model frame, root at ``rest_root_m``, from the valid frames."""
    parents = smpl24().parents
    offsets = rest_offsets_from_motion(global_rot[frame_valid], joint_pos_m[frame_valid], parents)
    return rest_positions_from_offsets(offsets, parents, np.asarray(export_settings().rest_root_m, float))


def _check_rigid(fk_m: np.ndarray, joint_pos_m: np.ndarray, frame_valid: np.ndarray, tol_m: float) -> None:
    err = np.linalg.norm(fk_m - joint_pos_m, axis=-1)
    err[~frame_valid] = 0.0
    frame, joint = np.unravel_index(int(np.argmax(err)), err.shape)
    worst = float(err[frame, joint])
    if worst <= tol_m:
        return
    skel = smpl24()
    parent = int(skel.parents[joint])
    detail = ""
    if parent >= 0:
        length = np.linalg.norm(joint_pos_m[frame_valid, joint] - joint_pos_m[frame_valid, parent], axis=-1)
        detail = (
            f"; bone {skel.joint_names[parent]}->{skel.joint_names[joint]} length varies "
            f"{length.min():.3f}..{length.max():.3f} m"
        )
    raise MotionValidationError(
        f"not a rigid skeleton: the fitted SMPL skeleton misses {skel.joint_names[joint]} by {worst:.4f} m at frame "
        f"{frame} (max_fk_error_m {tol_m:g} m, {_REL}){detail}"
    )


def smpl_sequence_arrays(motion: HumanMotion, max_fk_error_m: float | None = None) -> dict[str, np.ndarray]:
    """The arrays of the export (see the module docstring); MotionValidationError for a non-rigid capture."""
    settings = export_settings()
    tol = float(settings.max_fk_error_m if max_fk_error_m is None else max_fk_error_m)
    skel = smpl24()
    conv = frame_convention(CONVENTION)
    pos = motion.joint_pos_world_m @ conv.world_to_wbdata  # p_amass = M^T p_wbdata, row vectors
    glob = smpl_global_rotations(motion)
    valid = np.asarray(motion.frame_valid)
    rest = fit_rest_skeleton(glob, pos, valid)
    trans = pos[:, 0] - rest[0]
    _check_rigid(joint_positions(glob, skel.parents, rest, trans), pos, valid, tol)
    poses = matrix_to_axis_angle(local_rotations(glob, skel.parents)).reshape(motion.num_frames, 3 * skel.num_joints)
    return {
        "poses": poses,
        "trans": trans,
        "mocap_framerate": np.array(motion.fps),
        "gender": np.array(settings.gender),
        "betas": np.zeros(settings.num_betas),
        "skeleton_rest_joints_m": rest,
        "skeleton_parents": np.asarray(skel.parents, dtype=np.int64),
        "joints": pos,
        "frame_valid": valid,
        "subject_height_m": np.array(motion.subject_height_m),
    }


def export_smpl_sequence(motion: HumanMotion, path: str | Path, *, max_fk_error_m: float | None = None) -> Path:
    """Write ``motion`` as an AMASS-style SMPL npz at ``path``, atomically (pickle-free); returns the path.

    Args:
        motion: the motion to export (its hand joints are not exported).
        path: destination ``.npz``.
        max_fk_error_m: override of the rigidity tolerance of ``schemas/capture/smpl_export.yaml``, m.

    Raises:
        MotionValidationError: the capture is not a rigid skeleton within the tolerance (nothing is written).
    """
    arrays = smpl_sequence_arrays(motion, max_fk_error_m)
    meta = {
        "format": SMPL_SEQUENCE_FORMAT,
        "skeleton": "smpl24",
        "convention": CONVENTION,
        "exported_from": motion.source,
    }
    path = Path(path)
    save_npz_atomic(path, arrays, meta)
    return path
