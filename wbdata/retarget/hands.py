"""Finger retargeting: captured OpenXR hand joints (hand26) -> the joint values of a robot hand model.

Each joint of a hand model (``wbdata/robot/hands.py``, ``schemas/hands/``) names a *derivation kind* and a chain
of hand26 joints; the kind measures one human angle (rad) per frame from joint *positions*, and the model's linear
map turns it into the joint's value (``offset + gain * angle``, clipped to the joint's limits).

Derivation kinds (all vectorised over frames):

- ``flexion``: at each interior joint b of the chain (a -> b -> c), the signed angle from bone a->b to bone b->c
  measured about the palm's flexion axis, after projecting both bones onto the plane normal to that axis; bending
  toward the palm is positive, hyperextension negative, and finger spread (a turn about the palm normal) does not
  count. The chain's angles are averaged: with 3 joints this is one joint's flexion, with more a finger's curl.
- ``bone_angle``: at each interior joint, the unsigned angle between consecutive bones (0 for a straight chain),
  averaged. Used for the thumb, whose bending axes are not the palm's.
- ``thumb_opposition``: the elevation of bone joints[0] -> joints[1] out of the palm plane, toward the palm
  positive (0 when the thumb lies in the plane of a flat hand).

The palm frame of each hand and frame, from positions: finger axis f = Wrist -> MiddleProximal; lateral axis
l = LittleProximal -> IndexProximal made orthogonal to f; palm normal (toward the palm) n = s (f x l) with s = +1
for the left hand, -1 for the right (the hands are mirror images); flexion axis a = f x n (a turn about a moves the
fingers toward the palm).

Joint orientations are not used: ``HumanMotion`` keeps each source's own hand joint-frame axes (OpenXR for PICO),
while joint positions mean the same for every source, so every kind is defined on positions alone. The orientation
argument of :func:`finger_angles` is checked and kept for kinds that need a bone's twist.
"""

from __future__ import annotations

import numpy as np

from wbdata.errors import MotionValidationError
from wbdata.robot.hands import DERIVATION_KINDS, HandJoint, HandModel
from wbdata.skeleton import hand26

#: Hand26 joints spanning the palm frame (see the module docstring).
PALM_FINGER_AXIS = ("Wrist", "MiddleProximal")
PALM_LATERAL_AXIS = ("LittleProximal", "IndexProximal")
#: Palm-normal sign per hand index (0 left, 1 right): n = s (f x l).
PALM_NORMAL_SIGN = (1.0, -1.0)
#: Numerical guard, not a tuning parameter: a vector shorter than this (m) has no direction (e.g. the all-zero
#: pose of a hand that was never tracked); the frame is then not valid for the joints that need it.
DEGENERATE_LENGTH_M = 1e-9


def _joint_index(name: str) -> int:
    return hand26().index(name)


def _unit(vec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 3) vectors -> (unit vectors, ok): ok False where the vector is degenerate (unit vector then 0)."""
    norm = np.sqrt(_dot(vec, vec))[..., None]
    ok = norm[..., 0] > DEGENERATE_LENGTH_M
    return np.where(ok[..., None], vec / np.where(ok[..., None], norm, 1.0), 0.0), ok


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _palm_frames(joints: np.ndarray, side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The palm frame of one hand over frames.

    Args:
        joints: (T, 26, 3) hand26 joint positions of one hand (any frame, m).
        side: 0 for the left hand, 1 for the right.

    Returns:
        palm_normal (T, 3) (pointing out of the palm), flexion_axis (T, 3): unit vectors in the frame of
        ``joints``; ok (T,) bool, False where the frame is degenerate.
    """
    base, tip = (_joint_index(n) for n in PALM_FINGER_AXIS)
    little, index = (_joint_index(n) for n in PALM_LATERAL_AXIS)
    finger, ok_f = _unit(joints[:, tip] - joints[:, base])
    lateral = joints[:, index] - joints[:, little]
    lateral, ok_l = _unit(lateral - _dot(lateral, finger)[:, None] * finger)
    normal = PALM_NORMAL_SIGN[side] * np.cross(finger, lateral)
    return normal, np.cross(finger, normal), ok_f & ok_l


def _chain_bones(joints: np.ndarray, chain: tuple[str, ...]) -> np.ndarray:
    """(T, len(chain) - 1, 3) bone vectors joint[k] -> joint[k + 1] of (T, 26, 3) positions."""
    return np.diff(joints[:, [_joint_index(n) for n in chain]], axis=1)


def _norm(vec: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(vec, vec))


def _flexion_rad(joints: np.ndarray, chain: tuple[str, ...], flexion_axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean signed flexion (rad) about ``flexion_axis`` (T, 3) at the chain's interior joints -> ((T,), ok (T,))."""
    bones = _chain_bones(joints, chain)
    axis = flexion_axis[:, None]
    planar = bones - _dot(bones, axis)[..., None] * axis
    u, v = planar[:, :-1], planar[:, 1:]
    angles = np.arctan2(_dot(np.cross(u, v), axis), _dot(u, v))
    ok = np.all(_norm(planar) > DEGENERATE_LENGTH_M, axis=1)
    return angles.mean(axis=1), ok


def _bone_angle_rad(joints: np.ndarray, chain: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Mean unsigned angle (rad, [0, pi]) between consecutive bones of the chain -> ((T,), ok (T,))."""
    bones = _chain_bones(joints, chain)
    u, v = bones[:, :-1], bones[:, 1:]
    angles = np.arctan2(_norm(np.cross(u, v)), _dot(u, v))
    ok = np.all(_norm(bones) > DEGENERATE_LENGTH_M, axis=1)
    return angles.mean(axis=1), ok


def _thumb_opposition_rad(
    joints: np.ndarray, chain: tuple[str, ...], palm_normal: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Elevation (rad, [-pi/2, pi/2]) of bone chain[0] -> chain[1] out of the palm plane, toward the palm > 0."""
    bone = _chain_bones(joints, chain)[:, 0]
    along = _dot(bone, palm_normal)
    in_plane = _norm(bone - along[:, None] * palm_normal)
    return np.arctan2(along, in_plane), _norm(bone) > DEGENERATE_LENGTH_M


def _derive(
    joint: HandJoint, joints: np.ndarray, normal: np.ndarray, flexion_axis: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    kind = joint.derive_kind
    if kind == "flexion":
        return _flexion_rad(joints, joint.derive_joints, flexion_axis)
    if kind == "bone_angle":
        return _bone_angle_rad(joints, joint.derive_joints)
    if kind == "thumb_opposition":
        return _thumb_opposition_rad(joints, joint.derive_joints, normal)
    raise NotImplementedError(
        f"derivation kind '{kind}' of joint '{joint.name}' (declared in wbdata.robot.hands."
        f"DERIVATION_KINDS: {sorted(DERIVATION_KINDS)}) has no implementation"
    )


def _check(name: str, arr: np.ndarray, shape: tuple[int | None, ...], dtype: type) -> np.ndarray:
    arr = np.asarray(arr)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("T" if s is None else str(s) for s in shape) + ")"
        raise MotionValidationError(f"{name}: expected shape {want}, got {arr.shape}")
    if dtype is bool and arr.dtype != bool:
        raise MotionValidationError(f"{name}: expected a bool array, got dtype {arr.dtype}")
    return arr.astype(dtype, copy=False)


def derived_angles_rad(hand_pos_world_m: np.ndarray, model: HandModel) -> tuple[np.ndarray, np.ndarray]:
    """The human angle behind each joint of ``model``, before the map.

    Args:
        hand_pos_world_m: (T, 2, 26, 3) hand26 joint positions (left, right), m.
        model: the hand model.

    Returns:
        angles_rad (T, H) in the model's joint order (left then right; 0 where not ok), ok (T, H) bool: False where
        the geometry is degenerate or not finite. Tracking state is not considered here.
    """
    pos = _check("hand_pos_world_m", hand_pos_world_m, (None, 2, hand26().num_joints, 3), np.float64)
    finite = np.all(np.isfinite(pos), axis=(2, 3))
    num_frames = pos.shape[0]
    angles = np.zeros((num_frames, model.num_joints))
    ok = np.zeros((num_frames, model.num_joints), bool)
    for side in (0, 1):
        joints = pos[:, side]
        if not finite[:, side].all():
            joints = np.where(finite[:, side, None, None], joints, 0.0)
        normal, flexion_axis, palm_ok = _palm_frames(joints, side)
        for k in np.flatnonzero(model.side_index == side):
            value, value_ok = _derive(model.joints[k], joints, normal, flexion_axis)
            ok[:, k] = value_ok & palm_ok & finite[:, side]
            angles[:, k] = np.where(ok[:, k], value, 0.0)
    return angles, ok


def _hold_last_valid(values: np.ndarray, valid: np.ndarray, before_first: np.ndarray) -> np.ndarray:
    """(T, H): where not valid, the last valid value of that column, or ``before_first`` (H,) before any."""
    num_frames = values.shape[0]
    last = np.where(valid, np.arange(num_frames)[:, None], -1)
    last = np.maximum.accumulate(last, axis=0)
    held = np.take_along_axis(values, np.maximum(last, 0), axis=0)
    return np.where(last >= 0, held, before_first[None, :])


def finger_angles(
    hand_pos_world_m: np.ndarray, hand_quat_world_wxyz: np.ndarray, hand_active: np.ndarray, model: HandModel
) -> tuple[np.ndarray, np.ndarray]:
    """Captured hand joints -> the joint values of a robot hand model, per frame.

    Args:
        hand_pos_world_m: (T, 2, 26, 3) hand26 joint positions (left hand index 0, right 1), Z-up world, m.
        hand_quat_world_wxyz: (T, 2, 26, 4) hand26 joint orientations (checked for shape; not used by the current
            derivation kinds, see the module docstring).
        hand_active: (T, 2) bool, True where that hand was tracked.
        model: the hand model (``wbdata.robot.hands.hand_model(name)``).

    Returns:
        values (T, H): in the model's joint order (left then right) and each joint's unit (rad or normalized),
            within the joint's limits. Where a value is not valid it holds the joint's last valid value, or the
            model's open pose before the first.
        valid (T, H) bool: False where that hand was not active or its joints' geometry was degenerate.
    """
    pos = _check("hand_pos_world_m", hand_pos_world_m, (None, 2, hand26().num_joints, 3), np.float64)
    num_frames = pos.shape[0]
    _check("hand_quat_world_wxyz", hand_quat_world_wxyz, (num_frames, 2, hand26().num_joints, 4), np.float64)
    active = _check("hand_active", hand_active, (num_frames, 2), bool)
    angles, ok = derived_angles_rad(pos, model)
    gain = np.array([j.gain for j in model.joints])
    offset = np.array([j.offset for j in model.joints])
    values = np.clip(offset + gain * angles, model.lower, model.upper)
    valid = ok & active[:, model.side_index]
    return _hold_last_valid(values, valid, model.open_pose), valid
