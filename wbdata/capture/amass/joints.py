"""SMPL-24 joint positions of an AMASS-style capture, m, AMASS world.

Joint positions come from the first of these that the file and config allow:
    1. the capture's own skeleton (``skeleton_rest_joints_m``): rigid FK of the pose chain
       (``wbdata.capture.skeleton_fk``); a body model with the file's betas would not be that skeleton;
    2. the SMPL-family body model of the file's family and gender, when ``config.smpl_model_dir`` holds it
       (``wbdata.capture.body_model``); subject height from its rest mesh;
    3. a ``joints`` array in the file: (N, 24, 3) in SMPL-24 order, or (N, >= J, 3) in the model's own joint order
       (J = 24 / 52 / 55, as smplx outputs them; SMPL-24 joints are picked as in ``smpl_families.yaml``);
    4. otherwise a CaptureError that says what to provide.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from wbdata.capture.amass.sequence import SmplSequence, float_field
from wbdata.capture.body_model import (
    BodyModelError,
    FamilyLayout,
    body_joints_m,
    load_body_model,
    model_file_candidates,
    rest_height_m,
)
from wbdata.capture.config import IngestConfig
from wbdata.capture.skeleton_fk import joint_positions
from wbdata.errors import CaptureError
from wbdata.skeleton import smpl24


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
