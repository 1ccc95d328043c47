"""Synthetic hand26 poses with known finger angles, built by rotating bones (for the finger retargeting tests).

Hand-local frame of both hands (a palm-down hand, fingers forward): x along the fingers, z out of the back of the
hand, so the palm faces -z; the index side is -y for the left hand and +y for the right (mirror images). Fingers
bend about the local y axis (toward -z); finger spread turns the phalanges about z. The thumb's metacarpal lies in
the palm plane in the flat hand and its opposition lifts it toward -z; its MCP and IP bend about one axis
perpendicular to it. So, by construction, in the terms of ``wbdata/retarget/hands.py``: ``flexion`` at a finger
joint = that joint's bend angle, ``bone_angle`` at a thumb joint = its bend angle, ``thumb_opposition`` = the
opposition angle.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from wbdata.rotations import matrix_to_quat_wxyz
from wbdata.skeleton import hand26

FINGERS = ("Index", "Middle", "Ring", "Little")
#: finger -> (metacarpal base (x, index-side offset), knuckle (x, index-side offset), phalanx lengths), m. The
#: middle knuckle lies on the x axis, so the palm frame's finger axis (Wrist -> MiddleProximal) is exactly x.
FINGER_GEOMETRY_M = {
    "Index": ((0.015, 0.012), (0.090, 0.022), (0.040, 0.023, 0.020)),
    "Middle": ((0.015, 0.002), (0.095, 0.0), (0.044, 0.027, 0.021)),
    "Ring": ((0.015, -0.010), (0.088, -0.020), (0.041, 0.026, 0.021)),
    "Little": ((0.015, -0.020), (0.078, -0.038), (0.032, 0.019, 0.019)),
}
THUMB_BASE_M = (0.020, 0.025)
THUMB_REST_DIRECTION = (0.6, 0.8)  # (x, index side), in the palm plane
THUMB_BONES_M = (0.045, 0.032, 0.027)


def _rotate(axis: np.ndarray, angle: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Rotate (T, 3) vectors about (T, 3) unit axes by (T,) angles."""
    return Rotation.from_rotvec(axis * angle[:, None]).apply(vec)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def hand_local(side: int, finger_flexion: np.ndarray, finger_spread: np.ndarray, thumb: np.ndarray) -> np.ndarray:
    """(T, 26, 3) joint positions of one hand in its hand-local frame, m.

    Args:
        side: 0 left, 1 right.
        finger_flexion: (T, 4, 3) bend (rad) of (MCP, PIP, DIP) of index, middle, ring, little; > 0 toward the palm.
        finger_spread: (T, 4) turn (rad) of each finger's phalanges about the palm normal at the MCP.
        thumb: (T, 3) thumb (opposition, MCP bend, IP bend), rad.
    """
    names = hand26().joint_names
    num_frames = finger_flexion.shape[0]
    x, index_side, dorsal = np.eye(3)[0], np.array([0.0, -1.0 if side == 0 else 1.0, 0.0]), np.eye(3)[2]
    flex_axis = np.tile(np.array([0.0, 1.0, 0.0]), (num_frames, 1))
    pos = np.zeros((num_frames, 26, 3))

    def put(name: str, p: np.ndarray) -> None:
        pos[:, names.index(name)] = p

    put("Wrist", np.zeros(3))
    for f, finger in enumerate(FINGERS):
        (bx, bl), (kx, kl), lengths = FINGER_GEOMETRY_M[finger]
        base, knuckle = bx * x + bl * index_side, kx * x + kl * index_side
        put(f"{finger}Metacarpal", base)
        p = np.tile(knuckle, (num_frames, 1))
        put(f"{finger}Proximal", p)
        rest = np.tile(_unit(knuckle - base), (num_frames, 1))
        spread = _rotate(np.tile(dorsal, (num_frames, 1)), finger_spread[:, f], rest)
        cum = np.zeros(num_frames)
        for k, joint in enumerate(("Intermediate", "Distal", "Tip")):
            cum = cum + finger_flexion[:, f, k]
            p = p + lengths[k] * _rotate(flex_axis, cum, spread)
            put(f"{finger}{joint}", p)
        if finger == "Middle":
            put("Palm", 0.5 * (base + knuckle))
    opposition, mcp, ip = thumb[:, 0], thumb[:, 1], thumb[:, 2]
    rest = np.tile(_unit(THUMB_REST_DIRECTION[0] * x + THUMB_REST_DIRECTION[1] * index_side), (num_frames, 1))
    palmar = np.tile(-dorsal, (num_frames, 1))
    meta = _rotate(_unit(np.cross(rest, palmar)), opposition, rest)
    bend_axis = _unit(np.cross(meta, palmar))
    directions = (meta, _rotate(bend_axis, mcp, meta), _rotate(bend_axis, mcp + ip, meta))
    p = np.tile(THUMB_BASE_M[0] * x + THUMB_BASE_M[1] * index_side, (num_frames, 1))
    put("ThumbMetacarpal", p)
    for joint, length, d in zip(("Proximal", "Distal", "Tip"), THUMB_BONES_M, directions):
        p = p + length * d
        put(f"Thumb{joint}", p)
    return pos


def synthetic_hands(
    finger_flexion: np.ndarray, finger_spread: np.ndarray, thumb: np.ndarray, seed: int | None = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Both hands, each placed in the world by a seeded random rigid transform per frame.

    Args:
        finger_flexion: (T, 2, 4, 3); finger_spread: (T, 2, 4); thumb: (T, 2, 3) (see :func:`hand_local`).
        seed: seed of the random world placement; None keeps the hand-local frames (identity placement).

    Returns:
        hand_pos_world_m (T, 2, 26, 3); hand_quat_world_wxyz (T, 2, 26, 4): each hand's placement rotation on every
        joint (valid unit quaternions; the retargeter does not use them).
    """
    num_frames = finger_flexion.shape[0]
    pos = np.zeros((num_frames, 2, 26, 3))
    quat = np.zeros((num_frames, 2, 26, 4))
    rng = np.random.default_rng(seed)
    for side in (0, 1):
        local = hand_local(side, finger_flexion[:, side], finger_spread[:, side], thumb[:, side])
        if seed is None:
            rot, shift = np.tile(np.eye(3), (num_frames, 1, 1)), np.zeros((num_frames, 3))
        else:
            rot = Rotation.random(num_frames, random_state=rng).as_matrix().reshape(num_frames, 3, 3)
            shift = rng.uniform(-1.0, 1.0, size=(num_frames, 3))
        pos[:, side] = np.einsum("tij,tkj->tki", rot, local) + shift[:, None]
        quat[:, side] = matrix_to_quat_wxyz(rot)[:, None]
    return pos, quat


def flat_hands(num_frames: int, seed: int | None = 0) -> tuple[np.ndarray, np.ndarray]:
    """Both hands flat and open (every bend, spread and opposition 0)."""
    return synthetic_hands(
        np.zeros((num_frames, 2, 4, 3)), np.zeros((num_frames, 2, 4)), np.zeros((num_frames, 2, 3)), seed
    )
