"""Synthetic SMPL / SMPL+H / SMPL-X model files with the keys the real (licensed) ones have, for tests.

The mesh is small by default: for every model joint a cube of 8 vertices (+-1 cm) whose mean is the joint, so that
the J_regressor (1/8 on each cube) regresses exactly the designed joint; plus a head-top vertex and sole vertices
that make the rest mesh ~1.71 m tall (neutral; male x1.04, female x0.96), and filler vertices along the bones.
``num_vertices`` pads the mesh to a real model's size (6890 SMPL/SMPL+H, 10475 SMPL-X), which smplx's own
``forward`` needs (it picks extra keypoints by fixed vertex ids).

Model frame as SMPL's: Y up, the subject faces +Z, the subject's left is +X. Joint names and order are the smplx
package's (``smplx.joint_names``). Shape blend shapes: beta 0 scales the body by 5 % per unit, beta 1 widens it
(x by 3 % per unit), the others are small seeded noise; SMPL-X files carry 10 shape + 10 expression components.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# Rest joint positions, m, SMPL model frame (Y up, facing +Z, left = +X). Right side = mirror (x -> -x).
_BODY = {
    "pelvis": (0.0, 0.0, 0.0),
    "left_hip": (0.09, -0.09, 0.0),
    "spine1": (0.0, 0.11, -0.01),
    "left_knee": (0.10, -0.47, 0.01),
    "spine2": (0.0, 0.25, 0.0),
    "left_ankle": (0.10, -0.87, -0.03),
    "spine3": (0.0, 0.30, 0.01),
    "left_foot": (0.11, -0.93, 0.09),
    "neck": (0.0, 0.52, -0.02),
    "left_collar": (0.08, 0.43, 0.0),
    "head": (0.0, 0.61, 0.02),
    "left_shoulder": (0.18, 0.46, -0.01),
    "left_elbow": (0.44, 0.45, -0.02),
    "left_wrist": (0.69, 0.45, -0.01),
    "left_hand": (0.77, 0.45, -0.01),
    "jaw": (0.0, 0.58, 0.04),
    "left_eye_smplhf": (0.03, 0.66, 0.09),
}
_FINGER_BASE = {  # left hand, first joint of each finger
    "index": (0.78, 0.45, 0.03),
    "middle": (0.79, 0.45, 0.0),
    "pinky": (0.76, 0.45, -0.05),
    "ring": (0.78, 0.45, -0.03),
    "thumb": (0.72, 0.43, 0.04),
}
HEAD_TOP_Y_M = 0.73
SOLE_Y_M = -0.98
GENDER_SCALE = {"neutral": 1.0, "male": 1.04, "female": 0.96}
NUM_SHAPE = {"smpl": 10, "smplh": 16, "smplx": 20}
REAL_NUM_VERTICES = {"smpl": 6890, "smplh": 6890, "smplx": 10475}
FILE_NAME = {"smpl": "SMPL_{G}.pkl", "smplh": "SMPLH_{G}.npz", "smplx": "SMPLX_{G}.npz"}


def joint_names(family: str) -> list[str]:
    from smplx.joint_names import JOINT_NAMES, SMPLH_JOINT_NAMES

    if family == "smpl":
        return SMPLH_JOINT_NAMES[:22] + ["left_hand", "right_hand"]
    if family == "smplh":
        return SMPLH_JOINT_NAMES[:52]
    if family == "smplx":
        return JOINT_NAMES[:55]
    raise ValueError(family)


def _parent_name(name: str) -> str | None:
    side = "left" if name.startswith("left") else "right"
    fixed = {
        "pelvis": None,
        "spine1": "pelvis",
        "spine2": "spine1",
        "spine3": "spine2",
        "neck": "spine3",
        "head": "neck",
        "jaw": "head",
        "left_eye_smplhf": "head",
        "right_eye_smplhf": "head",
    }
    if name in fixed:
        return fixed[name]
    limb = name.split("_", 1)[1]
    chain = {
        "hip": "pelvis",
        "knee": f"{side}_hip",
        "ankle": f"{side}_knee",
        "foot": f"{side}_ankle",
        "collar": "spine3",
        "shoulder": f"{side}_collar",
        "elbow": f"{side}_shoulder",
        "wrist": f"{side}_elbow",
        "hand": f"{side}_wrist",
    }
    if limb in chain:
        return chain[limb]
    finger, k = limb[:-1], int(limb[-1])  # e.g. "middle1"
    return f"{side}_wrist" if k == 1 else f"{side}_{finger}{k - 1}"


def _position(name: str) -> np.ndarray:
    mirror = name.startswith("right")
    key = name.replace("right", "left", 1) if mirror else name
    if key in _BODY:
        p = np.array(_BODY[key], float)
    else:
        limb = key.split("_", 1)[1]
        finger, k = limb[:-1], int(limb[-1])
        p = np.array(_FINGER_BASE[finger], float) + [0.025 * (k - 1), 0.0, 0.0]
    if mirror:
        p[0] = -p[0]
    return p


@dataclass(frozen=True)
class SyntheticModel:
    """What was written, for independent checks in tests.

    Attributes:
        path: the model file.
        joint_names: model joint names (smplx order).
        parents: (J,) parent index, -1 at the root.
        v_template: (V, 3) m.
        shapedirs: (V, 3, S).
        j_regressor: (J, V) dense.
    """

    path: Path
    joint_names: list[str]
    parents: np.ndarray
    v_template: np.ndarray
    shapedirs: np.ndarray
    j_regressor: np.ndarray

    def rest_joints_m(self, betas: np.ndarray | None = None) -> np.ndarray:
        """(J, 3) J_regressor @ (v_template + shapedirs . betas), numpy only."""
        v = self.v_template.copy()
        if betas is not None:
            b = np.asarray(betas, float)[: self.shapedirs.shape[-1]]
            v = v + self.shapedirs[:, :, : b.size] @ b
        return self.j_regressor @ v


def build_model_arrays(
    family: str, gender: str = "neutral", num_vertices: int | None = None, seed: int = 0
) -> dict[str, np.ndarray]:
    """The model dictionary (real key names; float64, dense J_regressor)."""
    rng = np.random.default_rng(seed)
    names = joint_names(family)
    num_joints = len(names)
    joints = np.stack([_position(n) for n in names]) * GENDER_SCALE[gender]
    parents = np.array([-1 if _parent_name(n) is None else names.index(_parent_name(n)) for n in names])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * 0.01
    verts = [joints[j] + corners for j in range(num_joints)]
    owner = [np.full(8, max(parents[j], 0)) for j in range(num_joints)]  # a joint's cube moves with its parent
    s = GENDER_SCALE[gender]
    head, feet = names.index("head"), [names.index("left_foot"), names.index("right_foot")]
    extra = [np.array([0.0, HEAD_TOP_Y_M * s, joints[head, 2]])]
    extra += [np.array([joints[f, 0], SOLE_Y_M * s, joints[f, 2] + dz]) for f in feet for dz in (-0.1, 0.05)]
    verts.append(np.stack(extra))
    owner.append(np.array([head] + [feet[0]] * 2 + [feet[1]] * 2))
    v = np.concatenate(verts)
    w_owner = np.concatenate(owner)
    if num_vertices is not None and num_vertices > len(v):
        # Filler along the bones (parent -> child), skinned to the parent.
        pad = num_vertices - len(v)
        child = rng.integers(1, num_joints, pad)
        t = rng.uniform(0.1, 0.9, (pad, 1))
        filler = joints[parents[child]] + t * (joints[child] - joints[parents[child]]) + rng.normal(0, 0.005, (pad, 3))
        v = np.concatenate([v, filler])
        w_owner = np.concatenate([w_owner, parents[child]])
    num_v = len(v)
    j_regressor = np.zeros((num_joints, num_v))
    for j in range(num_joints):
        j_regressor[j, 8 * j : 8 * j + 8] = 1.0 / 8
    weights = np.zeros((num_v, num_joints))
    weights[np.arange(num_v), w_owner] = 1.0
    num_shape = NUM_SHAPE[family]
    shapedirs = rng.normal(0.0, 0.002, (num_v, 3, num_shape))
    shapedirs[:, :, 0] = 0.05 * v
    shapedirs[:, :, 1] = 0.0
    shapedirs[:, 0, 1] = 0.03 * v[:, 0]
    if family == "smplx":
        shapedirs[:, :, 10:] = 0.0  # expression components
    posedirs = rng.normal(0.0, 1e-3, (num_v, 3, 9 * (num_joints - 1))).astype(np.float32)
    faces = np.arange(3 * (num_v // 3), dtype=np.uint32).reshape(-1, 3)
    kintree = np.stack([parents, np.arange(num_joints)]).astype(np.int64)
    kintree[0, 0] = 4294967295  # as in the real files (uint32 -1)
    data: dict[str, np.ndarray] = {
        "v_template": v,
        "shapedirs": shapedirs,
        "posedirs": posedirs,
        "J_regressor": j_regressor,
        "kintree_table": kintree,
        "weights": weights,
        "f": faces,
        "J": joints,
    }
    if family in ("smplh", "smplx"):
        for side in "lr":
            data[f"hands_components{side}"] = np.eye(45)
            data[f"hands_mean{side}"] = rng.normal(0.0, 0.1, 45)
    if family == "smplx":
        num_faces = len(faces)
        data["lmk_faces_idx"] = rng.integers(0, num_faces, 51).astype(np.int64)
        bary = rng.uniform(0.1, 1.0, (51, 3))
        data["lmk_bary_coords"] = bary / bary.sum(1, keepdims=True)
        data["dynamic_lmk_faces_idx"] = rng.integers(0, num_faces, (79, 17)).astype(np.int64)
        dyn = rng.uniform(0.1, 1.0, (79, 17, 3))
        data["dynamic_lmk_bary_coords"] = dyn / dyn.sum(-1, keepdims=True)
    return data


def write_model(
    directory: str | Path,
    family: str,
    gender: str = "neutral",
    *,
    num_vertices: int | None = None,
    subdir: bool = True,
    file_name: str | None = None,
    sparse_regressor: bool = True,
) -> SyntheticModel:
    """Write one synthetic model file where smplx expects it (``<directory>/<family>/SMPLH_MALE.npz`` ...).

    ``subdir=False`` writes directly into ``directory``; ``file_name`` overrides the standard name. SMPL is written
    as a pickle (as the real SMPL release), with a scipy sparse J_regressor when ``sparse_regressor``.
    """
    data = build_model_arrays(family, gender, num_vertices)
    folder = Path(directory) / family if subdir else Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / (file_name or FILE_NAME[family].format(G=gender.upper()))
    if path.suffix == ".pkl":
        payload = dict(data)
        if sparse_regressor:
            import scipy.sparse

            payload["J_regressor"] = scipy.sparse.csc_matrix(data["J_regressor"])
        with open(path, "wb") as fh:
            pickle.dump(payload, fh)  # our own test file: trusted
    else:
        np.savez(path, **data)
    parents = data["kintree_table"][0].copy()
    parents[0] = -1
    return SyntheticModel(
        path, joint_names(family), parents, data["v_template"], data["shapedirs"], data["J_regressor"]
    )
