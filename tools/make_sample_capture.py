#!/usr/bin/env python3
"""Generate the bundled PICO / XRoboToolkit sample capture (``wbdata/sample_data/pico_sample_pick.txt``).

The single source of truth of the sample: deterministic (seeded RNG, no wall clock), so running it again gives
the same bytes (a test checks this against the committed file).

What it synthesises (in the wbdata Z-up world, then written in the recorded-file format of the XRoboToolkit
Unity client: header line + one JSON frame per line, right-handed Y-up OpenXR world, poses "x,y,z,qx,qy,qz,qw"):

- a rigid SMPL-24 skeleton of a ~1.70 m person (plausible bone lengths), standing for 0.8 s;
- walking 2.0 m forward in 5 planned footsteps: each foot is placed, stays planted on the ground (z = 0) during
  stance, and swings on a min-jerk path; hips and knees come from analytic 2-link leg IK, the pelvis height is
  kept reachable (soft minimum), so stance feet never slide;
- a 90 deg left turn in two pivot steps, then bending (pelvis lowers and pitches, spine flexes, knees bend) to pick
  something up from low with the right hand, standing up, and reaching forward with the right arm;
- body joint orientations are the true segment frames of the forward kinematics (positions = FK of them);
- 26 OpenXR joints per hand from a rigid finger model attached to the wrists: the right hand opens, then closes
  around the object while picking; the left hand is inactive (untracked) for a short stretch while walking;
- the headset pose rigidly on the head; controllers present but untracked (hand tracking mode: zero pose);
- device-like timestamps: ~72 Hz with jitter, millisecond resolution, a few duplicated frames (same timestamp),
  one short dropout (shorter than the default max_gap_s).

Usage: ``python tools/make_sample_capture.py [--out PATH]`` (default: the bundled file).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "wbdata" / "sample_data" / "pico_sample_pick.txt"

SEED = 20260314
#: Unix time (ms) of the first frame line; the header is stamped HEADER_LEAD_MS earlier (video first frame).
START_MS = 1773483667123
HEADER_LEAD_MS = 41
#: Nominal display rate of the headset, Hz, and timing jitter (std, clip), ms.
RATE_HZ = 72.0
JITTER_MS = (1.2, 3.0)
#: Length of the capture, s (first to last frame line).
DURATION_S = 8.6
#: One dropout: no frame line between these times (s from the first frame) -> a ~0.12 s step.
DROPOUT_S = (2.86, 2.97)
#: Number of frame lines written twice (identical line, identical timestamp).
NUM_DUPLICATES = 3
#: The left hand is untracked (isActive 0) in this interval, s.
LEFT_HAND_INACTIVE_S = (1.9, 2.5)
#: Decimal places of positions and quaternion components in the pose strings: body and headset, hand joints
#: (1 mm / ~0.1 deg is below hand-tracking noise, and hands are most of the file).
DECIMALS = 4
HAND_DECIMALS = 3

# ---- skeleton (canonical frame: x forward, y left, z up; T-pose, standing on z = 0, facing +x) ----------------------
JOINTS = (
    "Pelvis",
    "Left_Hip",
    "Right_Hip",
    "Spine1",
    "Left_Knee",
    "Right_Knee",
    "Spine2",
    "Left_Ankle",
    "Right_Ankle",
    "Spine3",
    "Left_Foot",
    "Right_Foot",
    "Neck",
    "Left_Collar",
    "Right_Collar",
    "Head",
    "Left_Shoulder",
    "Right_Shoulder",
    "Left_Elbow",
    "Right_Elbow",
    "Left_Wrist",
    "Right_Wrist",
    "Left_Hand",
    "Right_Hand",
)
PARENTS = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21])
J = {name: i for i, name in enumerate(JOINTS)}
THIGH_M = 0.41
SHIN_M = 0.41
ANKLE_HEIGHT_M = 0.07
#: Bone offsets from the parent joint in the T-pose, m (left side; the right side mirrors y).
_OFFSETS_LEFT = {
    "Left_Hip": (0.0, 0.085, -0.08),
    "Spine1": (-0.01, 0.0, 0.11),
    "Left_Knee": (0.0, 0.0, -THIGH_M),
    "Spine2": (0.01, 0.0, 0.13),
    "Left_Ankle": (0.0, 0.0, -SHIN_M),
    "Spine3": (0.0, 0.0, 0.055),
    "Left_Foot": (0.12, 0.0, -0.045),
    "Neck": (0.0, 0.0, 0.22),
    "Left_Collar": (-0.01, 0.07, 0.14),
    "Head": (0.04, 0.0, 0.09),
    "Left_Shoulder": (0.0, 0.11, -0.02),
    "Left_Elbow": (0.0, 0.26, 0.0),
    "Left_Wrist": (0.0, 0.25, 0.0),
    "Left_Hand": (0.0, 0.08, 0.0),
}
PELVIS_REST_Z = ANKLE_HEIGHT_M + SHIN_M + THIGH_M + 0.08


def rest_positions() -> np.ndarray:
    """(24, 3) T-pose joint positions, m, feet flat on z = 0."""
    offsets = np.zeros((24, 3))
    for name, off in _OFFSETS_LEFT.items():
        offsets[J[name]] = off
        if name.startswith("Left_"):
            offsets[J[name.replace("Left_", "Right_")]] = (off[0], -off[1], off[2])
    rest = np.zeros((24, 3))
    rest[0] = (0.0, 0.0, PELVIS_REST_Z)
    for j in range(1, 24):
        rest[j] = rest[PARENTS[j]] + offsets[j]
    return rest


# ---- small math helpers ----------------------------------------------------------------------------------------------
def smoothstep(x: np.ndarray) -> np.ndarray:
    """Min-jerk 0 -> 1 ramp of x in [0, 1] (clipped)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


def ramp(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return smoothstep((t - t0) / (t1 - t0))


def rot(axis: str, angle: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about a canonical axis by angle (rad)."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(angle), np.ones_like(angle)
    if axis == "x":
        m = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == "y":
        m = [[c, z, s], [z, o, z], [-s, z, c]]
    else:
        m = [[c, -s, z], [s, c, z], [z, z, o]]
    return np.moveaxis(np.array(m), (0, 1), (-2, -1))


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def frame_from(z_axis: np.ndarray, x_hint: np.ndarray) -> np.ndarray:
    """(T, 3, 3) right-handed frame with columns x, y, z: z given, x the hint made orthogonal to z."""
    z = unit(z_axis)
    x = unit(x_hint - np.sum(x_hint * z, axis=-1, keepdims=True) * z)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def softmin(values: list[np.ndarray], k: float) -> np.ndarray:
    """Smooth lower bound of element-wise minimum (never above it)."""
    v = np.stack(values)
    m = v.min(axis=0)
    return m - k * np.log(np.sum(np.exp(-(v - m) / k), axis=0))


# ---- the motion plan ------------------------------------------------------------------------------------------------
HEADING0_RAD = 0.35
START_XY = np.array([0.3, -0.5])
FOOT_HALF_WIDTH_M = 0.10
WALK_M = 2.0
TURN_RAD = np.pi / 2
BEND_S = (5.0, 6.0, 6.5, 7.4)  # start down, reached bottom, start up, standing again
REACH_S = (7.4, 8.2)
OPEN_S = (5.2, 5.8)
CLOSE_S = (5.95, 6.35)


def _fwd(psi: float) -> np.ndarray:
    return np.array([np.cos(psi), np.sin(psi)])


def _left(psi: float) -> np.ndarray:
    return np.array([-np.sin(psi), np.cos(psi)])


def footsteps() -> list[tuple[str, float, float, tuple, tuple, float]]:
    """Planned steps: (foot, lift-off s, touch-down s, (x, y, yaw) before, (x, y, yaw) after, lift height m)."""
    psi0, psi1 = HEADING0_RAD, HEADING0_RAD + TURN_RAD
    f0, l0, l1 = _fwd(psi0), _left(psi0), _left(psi1)
    w = FOOT_HALF_WIDTH_M

    def place(side: str, along: float, psi: float = psi0, lat=None) -> tuple:
        lat = (l0 if lat is None else lat) * (w if side == "L" else -w)
        xy = START_XY + along * f0 + lat
        return (float(xy[0]), float(xy[1]), psi)

    steps = []
    t, swing, double = 0.8, 0.45, 0.12
    walk = [("R", 0.0, 0.5), ("L", 0.0, 1.0), ("R", 0.5, 1.5), ("L", 1.0, 2.0), ("R", 1.5, 2.0)]
    for side, a, b in walk:
        steps.append((side, t, t + swing, place(side, a), place(side, b), 0.06))
        t += swing + double
    t = 3.75
    for side in ("L", "R"):
        steps.append((side, t, t + swing, place(side, WALK_M), place(side, WALK_M, psi1, l1), 0.035))
        t += swing + 0.12
    return steps


def stance_intervals() -> dict[str, list[tuple[float, float]]]:
    """Per foot ("L", "R"): the intervals (s) during which it is planted on the ground."""
    out: dict[str, list[tuple[float, float]]] = {"L": [], "R": []}
    last = {"L": 0.0, "R": 0.0}
    for side, t0, t1, _, _, _ in footsteps():
        out[side].append((last[side], t0))
        last[side] = t1
    for side, intervals in out.items():
        intervals.append((last[side], DURATION_S))
    return out


def feet(t: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per foot: ankle position (T, 3) and foot yaw (T,) at times t."""
    steps = footsteps()
    out = {}
    for side in ("L", "R"):
        mine = [s for s in steps if s[0] == side]
        x = np.full(t.shape, mine[0][3][0])
        y = np.full(t.shape, mine[0][3][1])
        yaw = np.full(t.shape, mine[0][3][2])
        z = np.full(t.shape, ANKLE_HEIGHT_M)
        for _, t0, t1, a, b, lift in mine:
            u = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
            s = smoothstep(u)
            after = t >= t0
            x = np.where(after, a[0] + s * (b[0] - a[0]), x)
            y = np.where(after, a[1] + s * (b[1] - a[1]), y)
            yaw = np.where(after, a[2] + s * (b[2] - a[2]), yaw)
            z = z + np.where((t > t0) & (t < t1), lift * np.sin(np.pi * u), 0.0)
        out[side] = (np.stack([x, y, z], axis=-1), yaw)
    return out


def pelvis_plan(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pelvis horizontal position (T, 2), nominal height (T,), heading (T,), pitch (T,)."""
    psi0 = HEADING0_RAD
    f0, l0 = _fwd(psi0), _left(psi0)
    # along-track keyframes: midpoint of the feet in the middle of each double support
    steps = footsteps()[:5]
    key_t = [0.0, 0.8] + [s[2] + 0.06 for s in steps[:-1]] + [steps[-1][2] + 0.15, DURATION_S]
    key_s = [0.0, 0.0, 0.25, 0.75, 1.25, 1.75, WALK_M, WALK_M]
    along = PchipInterpolator(key_t, key_s)(np.clip(t, 0.0, DURATION_S))
    # lateral sway toward the stance foot during each walking step
    sway = np.zeros_like(t)
    for side, t0, t1, _, _, _ in steps:
        u = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        sway += (0.022 if side == "R" else -0.022) * np.sin(np.pi * u)
    heading = psi0 + TURN_RAD * ramp(t, 3.75, 4.85) + 0.06 * np.sin(2 * np.pi * (t - 0.8) / 1.14) * walk_env(t)
    xy = START_XY + along[:, None] * f0 + sway[:, None] * l0 + np.stack([wobble(t, 1, 0.006), wobble(t, 2, 0.006)], -1)
    bend = bend_env(t)
    psi1 = psi0 + TURN_RAD
    xy = xy - (0.11 * bend)[:, None] * _fwd(psi1) + (0.03 * reach_env(t))[:, None] * _fwd(psi1)
    z = 0.955 - 0.02 * walk_env(t) - 0.37 * bend + wobble(t, 3, 0.003)
    pitch = 0.04 * walk_env(t) + 0.72 * bend + 0.05 * reach_env(t) + wobble(t, 4, 0.01)
    return xy, z, heading, pitch


def wobble(t: np.ndarray, key: int, amplitude: float) -> np.ndarray:
    """Smooth quasi-random wobble (sum of 3 sines, 0.2-1.3 Hz, seeded by ``key``): postural sway and tracking
    jitter of a real subject (a perfectly still synthetic body would be bit-identical frame to frame)."""
    rng = np.random.default_rng([SEED, key])
    freq = rng.uniform(0.2, 1.3, 3)
    phase = rng.uniform(0.0, 2 * np.pi, 3)
    return amplitude / 3.0 * np.sum(np.sin(2 * np.pi * freq * t[:, None] + phase), axis=1)


def walk_env(t: np.ndarray) -> np.ndarray:
    return ramp(t, 0.6, 1.0) - ramp(t, 3.3, 3.8)


def bend_env(t: np.ndarray) -> np.ndarray:
    a, b, c, d = BEND_S
    return ramp(t, a, b) - ramp(t, c, d)


def reach_env(t: np.ndarray) -> np.ndarray:
    return ramp(t, *REACH_S)


# ---- body kinematics -------------------------------------------------------------------------------------------------
LEG_REACH_M = 0.985 * (THIGH_M + SHIN_M)


def leg_ik(hip: np.ndarray, ankle: np.ndarray, foot_yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic 2-link IK: thigh and shin frames (T, 3, 3) putting the ankle exactly at ``ankle``, knee forward."""
    d_vec = ankle - hip
    d = np.linalg.norm(d_vec, axis=-1, keepdims=True)
    if np.any(d > THIGH_M + SHIN_M - 1e-6):
        raise AssertionError("leg IK target out of reach (the pelvis plan is infeasible)")
    u = d_vec / d
    fwd = np.stack([np.cos(foot_yaw), np.sin(foot_yaw), np.zeros_like(foot_yaw)], axis=-1)
    n = unit(fwd - np.sum(fwd * u, axis=-1, keepdims=True) * u)
    a = (THIGH_M**2 - SHIN_M**2 + d**2) / (2 * d)
    b = np.sqrt(np.maximum(THIGH_M**2 - a**2, 0.0))
    knee = hip + a * u + b * n
    thigh = frame_from(hip - knee, fwd)
    shin = frame_from(knee - ankle, fwd)
    return thigh, shin


def upper_locals(t: np.ndarray) -> dict[str, np.ndarray]:
    """Local rotations (T, 3, 3) of the spine, head and arm joints."""
    walk, bend, reach = walk_env(t), bend_env(t), reach_env(t)
    phase = 2 * np.pi * (t - 0.8) / 1.14 + 0.33
    swing = 0.32 * walk * np.sin(phase)  # left arm forward while the right leg swings
    out = {}
    for k, name in enumerate(("Spine1", "Spine2", "Spine3")):
        out[name] = rot("y", 0.03 + 0.3 * bend + 0.06 * reach + wobble(t, 10 + k, 0.01)) @ rot(
            "z", -0.05 * walk * np.sin(phase) + wobble(t, 20 + k, 0.01)
        )
    out["Neck"] = rot("y", 0.05 - 0.4 * bend - 0.05 * reach + wobble(t, 30, 0.02))
    out["Head"] = rot("y", 0.08 - 0.2 * bend + wobble(t, 31, 0.03)) @ rot(
        "z", 0.15 * ramp(t, 3.4, 3.9) - 0.15 * ramp(t, 4.5, 5.0) + wobble(t, 32, 0.04)
    )
    flex_l = 0.12 + swing + 0.6 * bend
    flex_r = 0.12 - swing + 1.35 * bend + 1.45 * reach
    out["Left_Shoulder"] = rot("y", -flex_l + wobble(t, 40, 0.03)) @ rot("x", -1.33 + wobble(t, 41, 0.02))
    out["Right_Shoulder"] = rot("y", -flex_r + wobble(t, 42, 0.03)) @ rot("x", 1.33 - 0.1 * reach + wobble(t, 43, 0.02))
    out["Left_Elbow"] = rot("z", -(0.3 + 0.12 * walk * (1 + np.sin(phase)) + 0.4 * bend))
    out["Right_Elbow"] = rot("z", 0.3 + 0.12 * walk * (1 - np.sin(phase)) + 0.05 * bend - 0.22 * reach)
    out["Right_Wrist"] = rot("x", 0.25 * bend) @ rot("z", 0.1 * reach)
    return out


def body_motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global joint rotations (T, 24, 3, 3) (segment frames) and positions (T, 24, 3) at times t."""
    rest = rest_positions()
    n = t.shape[0]
    xy, z_nominal, heading, pitch = pelvis_plan(t)
    g_pelvis = rot("z", heading) @ rot("y", pitch)
    foot = feet(t)
    # highest reachable pelvis for each leg, given where the hips are horizontally
    limits = [z_nominal]
    for side, hip_name in (("L", "Left_Hip"), ("R", "Right_Hip")):
        ankle, _ = foot[side]
        off = g_pelvis @ (rest[J[hip_name]] - rest[0])
        dh = np.linalg.norm(xy + off[:, :2] - ankle[:, :2], axis=-1)
        limits.append(ankle[:, 2] + np.sqrt(LEG_REACH_M**2 - dh**2) - off[:, 2])
    z = softmin(limits, 0.006)
    pelvis = np.concatenate([xy, z[:, None]], axis=-1)

    glob = np.tile(np.eye(3), (n, 24, 1, 1))
    glob[:, 0] = g_pelvis
    locals_ = upper_locals(t)
    legs = {}
    for side, prefix in (("L", "Left_"), ("R", "Right_")):
        ankle, yaw = foot[side]
        hip = pelvis + g_pelvis @ (rest[J[prefix + "Hip"]] - rest[0])
        legs[prefix] = leg_ik(hip, ankle, yaw) + (rot("z", yaw),)
    for j in range(1, 24):
        name = JOINTS[j]
        prefix = "Left_" if name.startswith("Left_") else "Right_" if name.startswith("Right_") else ""
        part = name[len(prefix) :]
        if prefix and part in ("Hip", "Knee", "Ankle", "Foot"):
            thigh, shin, foot_rot = legs[prefix]
            glob[:, j] = {"Hip": thigh, "Knee": shin, "Ankle": foot_rot, "Foot": foot_rot}[part]
        else:
            glob[:, j] = glob[:, PARENTS[j]] @ locals_.get(name, np.eye(3))
    pos = np.zeros((n, 24, 3))
    pos[:, 0] = pelvis
    for j in range(1, 24):
        pos[:, j] = pos[:, PARENTS[j]] + glob[:, PARENTS[j]] @ (rest[j] - rest[PARENTS[j]])
    # the IK must have put every ankle exactly on its planned target
    for side, prefix in (("L", "Left_"), ("R", "Right_")):
        err = np.abs(pos[:, J[prefix + "Ankle"]] - foot[side][0]).max()
        if err > 1e-9:
            raise AssertionError(f"{prefix}Ankle misses its footstep by {err} m")
    return glob, pos


# ---- hands (26 OpenXR joints, rigid finger model in the wrist frame) ------------------------------------------------
HAND_JOINTS = (
    "Palm",
    "Wrist",
    "ThumbMetacarpal",
    "ThumbProximal",
    "ThumbDistal",
    "ThumbTip",
    "IndexMetacarpal",
    "IndexProximal",
    "IndexIntermediate",
    "IndexDistal",
    "IndexTip",
    "MiddleMetacarpal",
    "MiddleProximal",
    "MiddleIntermediate",
    "MiddleDistal",
    "MiddleTip",
    "RingMetacarpal",
    "RingProximal",
    "RingIntermediate",
    "RingDistal",
    "RingTip",
    "LittleMetacarpal",
    "LittleProximal",
    "LittleIntermediate",
    "LittleDistal",
    "LittleTip",
)
#: finger -> (metacarpal base (forward, outward), knuckle (forward, outward), phalanx lengths), m.
FINGERS = {
    "Index": ((0.022, 0.015), (0.030, 0.085), (0.040, 0.023, 0.020)),
    "Middle": ((0.005, 0.015), (0.008, 0.088), (0.044, 0.027, 0.021)),
    "Ring": ((-0.012, 0.015), (-0.013, 0.082), (0.041, 0.026, 0.021)),
    "Little": ((-0.027, 0.013), (-0.032, 0.074), (0.032, 0.019, 0.019)),
}
THUMB_BONES_M = (0.045, 0.032, 0.027)
#: flexion (rad) of (MCP, PIP, DIP) for the fingers and (CMC, MCP, IP) for the thumb.
GRIPS = {
    "relaxed": ((0.35, 0.45, 0.25), (0.15, 0.2, 0.15)),
    "open": ((0.05, 0.05, 0.03), (0.0, 0.05, 0.05)),
    "closed": ((0.95, 1.15, 0.6), (0.45, 0.5, 0.4)),
}
HAND_RADII_M = {"Palm": 0.02, "Wrist": 0.02, "Tip": 0.007, "Distal": 0.008}


def _rotvec(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about one fixed unit axis by (T,) angles."""
    return Rotation.from_rotvec(angle[:, None] * axis[None]).as_matrix()


def hand_local(side: float, flex_f: np.ndarray, flex_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hand joints in the wrist segment frame: positions (T, 26, 3) and OpenXR joint frames (T, 26, 3, 3).

    side: +1 left hand (fingers along +y in T-pose), -1 right. flex_f (T, 3), flex_t (T, 3) flexion angles (rad).
    OpenXR joint frames: -Z along the bone toward the tip, +Y dorsal (back of the hand).
    """
    n_t = flex_f.shape[0]
    fwd, out, dors = np.array([1.0, 0, 0]), np.array([0, side, 0.0]), np.array([0, 0, 1.0])
    axis = -side * fwd  # flexion curls fingers toward the palm (-dorsal)
    pos = np.zeros((n_t, 26, 3))
    bone = np.zeros((n_t, 26, 3))
    up = np.tile(dors, (n_t, 26, 1))

    def put(name: str, p: np.ndarray, b: np.ndarray, y: np.ndarray) -> None:
        i = HAND_JOINTS.index(name)
        pos[:, i], bone[:, i], up[:, i] = p, b, y

    middle_knuckle = FINGERS["Middle"][1][0] * fwd + FINGERS["Middle"][1][1] * out
    palm_dir = unit(middle_knuckle)
    put("Wrist", np.zeros(3), np.tile(palm_dir, (n_t, 1)), np.tile(dors, (n_t, 1)))
    put("Palm", 0.5 * middle_knuckle - 0.01 * dors, np.tile(palm_dir, (n_t, 1)), np.tile(dors, (n_t, 1)))
    for finger, (base, knuckle, lengths) in FINGERS.items():
        p0 = base[0] * fwd + base[1] * out - 0.005 * dors
        p1 = knuckle[0] * fwd + knuckle[1] * out
        d0 = unit(p1 - p0)
        put(f"{finger}Metacarpal", np.tile(p0, (n_t, 1)), np.tile(d0, (n_t, 1)), np.tile(dors, (n_t, 1)))
        p = np.tile(p1, (n_t, 1))
        cum = np.zeros(n_t)
        for k, joint in enumerate(("Proximal", "Intermediate", "Distal")):
            cum = cum + flex_f[:, k]
            r = _rotvec(axis, cum)
            d = r @ d0
            put(f"{finger}{joint}", p, d, r @ dors)
            p = p + lengths[k] * d
        put(f"{finger}Tip", p, d, r @ dors)
    # thumb: from the base of the palm toward forward-outward, curling across the palm
    p = np.tile(0.020 * fwd + 0.010 * out - 0.012 * dors, (n_t, 1))
    d0 = unit(0.6 * fwd + 0.75 * out - 0.25 * dors)
    t_axis = unit(np.cross(d0, -dors))
    y0 = unit(dors - np.dot(dors, d0) * d0)
    cum = np.zeros(n_t)
    for k, joint in enumerate(("Metacarpal", "Proximal", "Distal")):
        cum = cum + flex_t[:, k]
        r = _rotvec(t_axis, cum)
        d = r @ d0
        put(f"Thumb{joint}", p, d, r @ y0)
        p = p + THUMB_BONES_M[k] * d
    put("ThumbTip", p, d, r @ y0)
    z = -unit(bone)
    y = unit(up - np.sum(up * z, axis=-1, keepdims=True) * z)
    frames = np.stack([np.cross(y, z), y, z], axis=-1)
    return pos, frames


def grip_angles(t: np.ndarray, weights: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Blend the grip key poses with per-time weights (summing to 1) -> (T, 3), (T, 3)."""
    f = sum(w[:, None] * np.array(GRIPS[k][0]) for k, w in weights.items())
    th = sum(w[:, None] * np.array(GRIPS[k][1]) for k, w in weights.items())
    return f, th


def hands_motion(t: np.ndarray, glob: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hand joints in the world: positions (T, 2, 26, 3), OpenXR joint frames (T, 2, 26, 3, 3), active (T, 2)."""
    opened, closed = ramp(t, *OPEN_S), ramp(t, *CLOSE_S)
    right = {"relaxed": 1 - opened, "open": opened - closed, "closed": closed}
    left = {"relaxed": np.ones_like(t)}
    out_pos = np.zeros((t.shape[0], 2, 26, 3))
    out_rot = np.zeros((t.shape[0], 2, 26, 3, 3))
    for h, (side, wrist, weights) in enumerate(((1.0, "Left_Wrist", left), (-1.0, "Right_Wrist", right))):
        lp, lr = hand_local(side, *grip_angles(t, weights))
        g = glob[:, J[wrist]]
        out_pos[:, h] = pos[:, J[wrist], None] + np.einsum("tij,tkj->tki", g, lp)
        out_rot[:, h] = g[:, None] @ lr
    active = np.ones((t.shape[0], 2), bool)
    active[:, 0] = ~((t >= LEFT_HAND_INACTIVE_S[0]) & (t < LEFT_HAND_INACTIVE_S[1]))
    return out_pos, out_rot, active


# ---- timing ----------------------------------------------------------------------------------------------------------
def frame_times_ms(rng: np.random.Generator) -> np.ndarray:
    """Integer ms timestamps of the frame lines (before duplication), from START_MS."""
    n = int(DURATION_S * RATE_HZ * 1.2)
    step = 1000.0 / RATE_HZ + np.clip(rng.normal(0.0, JITTER_MS[0], n), -JITTER_MS[1], JITTER_MS[1])
    t = np.concatenate([[0.0], np.cumsum(step)])
    t = t[t <= DURATION_S * 1000.0]
    t = t[(t < DROPOUT_S[0] * 1000.0) | (t > DROPOUT_S[1] * 1000.0)]
    return START_MS + np.round(t).astype(np.int64)


# ---- writing (OpenXR world, recorded-file format) ------------------------------------------------------------------
#: wbdata (x forward, y left, z up) -> OpenXR (x right, y up, z back) coordinates: p_xr = A @ p_wb.
#: Written out here (not taken from schemas/capture/frames.yaml) so the sample tests the reader's conversion.
A_WB_TO_XR = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
#: A device frame (OpenXR: +X right, +Y up, +Z back) in canonical axes (x forward, y left, z up).
DEVICE_IN_CANONICAL = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
HEADSET_OFFSET_M = np.array([0.085, 0.0, 0.075])


def _num(v: float, decimals: int) -> str:
    s = f"{v:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def pose_strings(pos_wb: np.ndarray, rot_xr: np.ndarray, decimals: int = DECIMALS) -> np.ndarray:
    """(..., 3) wbdata positions and (..., 3, 3) OpenXR-world rotations -> (...) "x,y,z,qx,qy,qz,qw" strings."""
    p = pos_wb @ A_WB_TO_XR.T
    q = Rotation.from_matrix(rot_xr.reshape(-1, 3, 3)).as_quat(canonical=True).reshape(*rot_xr.shape[:-2], 4)
    vals = np.concatenate([p, q], axis=-1).reshape(-1, 7)
    out = np.array([",".join(_num(v, decimals) for v in row) for row in vals])
    return out.reshape(pos_wb.shape[:-1])


ZERO_POSE = "0,0,0,0,0,0,1"
ZERO_MOTION = "0,0,0,0,0,0"


def build_lines() -> list[str]:
    """Every line of the sample file (without newlines)."""
    rng = np.random.default_rng(SEED)
    ts_ms = frame_times_ms(rng)
    t = (ts_ms - ts_ms[0]) / 1000.0
    glob, pos = body_motion(t)
    hand_pos, hand_rot, active = hands_motion(t, glob, pos)
    # PICO body joint frames are the world axes in T-pose facing -Z: R_xr = A G A^T; devices/hands: R_xr = A R_wb
    body = pose_strings(pos, A_WB_TO_XR @ glob @ A_WB_TO_XR.T)
    hands = pose_strings(hand_pos, A_WB_TO_XR @ hand_rot, HAND_DECIMALS)
    g_head = glob[:, J["Head"]]
    head_pos = pos[:, J["Head"]] + g_head @ HEADSET_OFFSET_M
    head = pose_strings(head_pos, A_WB_TO_XR @ g_head @ DEVICE_IN_CANONICAL)
    radii = [next((r for k, r in HAND_RADII_M.items() if name.endswith(k)), 0.01) for name in HAND_JOINTS]

    header = {
        "notice": "This is the timestamp and head pose information when obtaining the image for the first frame.",
        "timeStampNs": int(ts_ms[0] - HEADER_LEAD_MS) * 1_000_000,
        "cameraExtrinsics": "synthetic sample: no camera",
        "cameraIntrinsics": "synthetic sample: no camera",
    }
    lines = [json.dumps(header, separators=(",", ":"))]
    dup = set(rng.choice(np.arange(5, len(t) - 5), NUM_DUPLICATES, replace=False).tolist())
    for k in range(len(t)):
        hands_json = {}
        for h, key in enumerate(("leftHand", "rightHand")):
            if active[k, h]:
                locs = [{"p": hands[k, h, i], "s": 15, "r": radii[i]} for i in range(26)]
            else:
                locs = [{"p": ZERO_POSE, "s": 0, "r": 0} for _ in range(26)]
            hands_json[key] = {"isActive": int(active[k, h]), "count": 26, "scale": 1.0, "HandJointLocations": locs}
        controller = {
            "axisX": 0.0,
            "axisY": 0.0,
            "axisClick": False,
            "grip": 0.0,
            "trigger": 0.0,
            "primaryButton": False,
            "secondaryButton": False,
            "menuButton": False,
            "pose": ZERO_POSE,
        }
        frame = {
            "predictTime": round(5412345678.0 + t[k] * 1e6 + 38000.0, 1),
            "appState": {"focus": True},
            "Head": {"pose": head[k], "status": 3},
            "Controller": {"left": controller, "right": controller},
            "Hand": hands_json,
            "Body": {"joints": [{"p": body[k, j], "t": 0, "va": ZERO_MOTION, "wva": ZERO_MOTION} for j in range(24)]},
            "timeStampNs": int(ts_ms[k]) * 1_000_000,
            "Input": 2,
        }
        line = json.dumps(frame, separators=(",", ":"))
        lines.append(line)
        if k in dup:
            lines.append(line)
    return lines


def generate() -> str:
    """The sample file's text."""
    return "\n".join(build_lines()) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output file [default: {DEFAULT_OUT}]")
    args = parser.parse_args(argv)
    text = generate()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(text.encode("utf-8"))
    print(f"wrote {args.out} ({len(text.encode()) / 1e6:.2f} MB, {text.count(chr(10)) - 1} frame lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
