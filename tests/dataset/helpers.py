"""Synthetic episodes for the dataset tests: a real RobotMotion (within the G1 joint limits, optional Dex3 hands)
and label arrays of the label-uwbc contract's shapes and dtypes, all deterministic in a seed."""

from __future__ import annotations

import numpy as np

from wbdata.dataset.episode import EpisodeInput
from wbdata.labels import Labels
from wbdata.motion import RobotMotion, VideoRef
from wbdata.robot import g1
from wbdata.rotations import euler_to_matrix, matrix_to_quat_wxyz

FPS = 50.0
PROFILES = ("amo", "sonic")


def robot_motion(num_frames: int, seed: int, *, fps: float = FPS, hands: bool = True) -> RobotMotion:
    """A smooth walk with joint sinusoids inside the joint limits; Dex3 hand angles inside theirs."""
    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / fps
    limits = np.array([j.position_limits_rad for j in g1().actuated_joints])
    mid, half = limits.mean(axis=1), 0.4 * (limits[:, 1] - limits[:, 0]) / 2
    q = mid + half * np.sin(2 * np.pi * rng.uniform(0.2, 1.5, 29) * t[:, None] + rng.uniform(0, 2 * np.pi, 29))
    pos = np.stack([0.3 * t + rng.uniform(-1, 1), 0.2 * np.sin(0.7 * t), 0.75 + 0.03 * np.sin(2 * t)], axis=1)
    rot = euler_to_matrix(
        "ZYX",
        np.stack([0.4 * np.sin(0.5 * t) + rng.uniform(-3, 3), 0.1 * np.sin(1.3 * t), 0.05 * np.cos(0.9 * t)], axis=-1),
    )
    kwargs = {}
    if hands:
        from wbdata.robot.hands import hand_model

        model = hand_model("dex3")
        frac = 0.5 + 0.5 * np.sin(2 * np.pi * 0.8 * t[:, None] + rng.uniform(0, 2 * np.pi, model.num_joints))
        kwargs = {
            "hand_joint_pos": model.lower + frac * (model.upper - model.lower),
            "hand_joint_names": model.joint_names,
            "hand_joint_units": ("rad",) * model.num_joints,
            "hand_model": "dex3",
        }
    valid = np.ones(num_frames, bool)
    valid[num_frames // 3] = False
    return RobotMotion(pos, matrix_to_quat_wxyz(rot), q, fps, frame_valid=valid, **kwargs)


def labels_for(motion: RobotMotion, seed: int, *, gate_parts: bool = True, profiles=PROFILES) -> Labels:
    """Label arrays of the contract's shapes/dtypes (values are arbitrary but deterministic)."""
    from wbdata.uwbc.spec import default_spec

    rng = np.random.default_rng(1000 + seed)
    num_frames = motion.num_frames
    spec = default_spec()
    uwbc = rng.normal(size=(num_frames, 56)).astype(np.float32)
    valid = rng.random((num_frames, 56)) > 0.1
    arm = motion.joint_pos_rad[:, 15:]
    hand = motion.hand_joint_pos if motion.hand_joint_pos is not None else np.zeros((num_frames, 0))
    manipulation = np.concatenate([arm, hand], axis=1).astype(np.float32)
    names = spec.arm_joints + tuple(motion.hand_joint_names)
    gate = rng.random(num_frames).astype(np.float32)
    gate[:3] = np.nan  # not defined at the start (no task direction yet)
    masks = {p: np.random.default_rng(len(p)).random(56) > 0.4 for p in profiles}
    width = 56 - spec.residual_start
    residuals = {p: rng.integers(0, 2, size=(num_frames, width)).astype(np.float32) for p in profiles}
    residuals_valid = {p: rng.random((num_frames, width)) > 0.1 for p in profiles}
    # as the labeller stores them: the residual slots of uwbc hold the first profile's (by name) derivation
    first = sorted(profiles)[0]
    uwbc[:, spec.residual_start :], valid[:, spec.residual_start :] = residuals[first], residuals_valid[first]
    parts = {}
    if gate_parts:
        parts = {
            "g_arm": rng.random((num_frames, 2)),
            "c_arm": rng.random((num_frames, 2)),
            "c_ref_arm": 1 + rng.random((num_frames, 2)),
        }
        parts["g_arm"][:3] = np.nan
    return Labels(
        uwbc=uwbc,
        uwbc_valid=valid,
        masks=masks,
        manipulation=manipulation,
        manipulation_names=names,
        gate=gate,
        fps=motion.fps,
        manipulation_valid=np.ones(manipulation.shape, bool),
        gate_parts=parts,
        residuals=residuals,
        residuals_valid=residuals_valid,
        slot_names=spec.slot_names,
        meta={"format": "wbdata.uwbc_labels/1", "spec": spec.name, "spec_hash": spec.content_hash, "smoothing": "none"},
        source=f"<synthetic labels {seed}>",
    )


def episode(
    seed: int,
    num_frames: int = 60,
    *,
    task: str | None = None,
    hands: bool = True,
    gate_parts: bool = True,
    fps: float = FPS,
    source_format: str = "pico",
    quality: dict | None = None,
) -> EpisodeInput:
    motion = robot_motion(num_frames, seed, fps=fps, hands=hands)
    return EpisodeInput(
        episode_id=f"capture{seed:04d}/0",
        motion=motion,
        labels=labels_for(motion, seed, gate_parts=gate_parts),
        task=f"task {seed % 3}" if task is None else task,
        lineage={"raw_sha256": f"{seed:064x}", "artifact_keys": {"label": f"{seed + 7:064x}"}},
        source_format=source_format,
        quality=quality
        if quality is not None
        else {
            "verdict": "ok" if seed % 4 else "suspect",
            "metrics": {"keypoint_pos_err_m.mean": 0.01 * (1 + seed % 5)},
        },
    )


def episodes(count: int, num_frames: int = 60, **kwargs) -> list[EpisodeInput]:
    """``count`` episodes of varying lengths (num_frames, num_frames + 7, ...)."""
    return [episode(i, num_frames + 7 * (i % 3), **kwargs) for i in range(count)]


# ------------------------------------------------------------------------------------------------- videos
VIDEO_FPS = 30
VIDEO_SIZE = (48, 64)  # (height, width) px
COLOUR_STEP = 16  # per index step in R (k % 16) and G (k // 16): far above h264 + yuv420p loss on flat frames


def index_colour(k: int, blue: int = 128) -> tuple[int, int, int]:
    """The RGB colour of source frame ``k`` of :func:`write_index_video` (it encodes k % 256)."""
    return (COLOUR_STEP * (k % 16), COLOUR_STEP * ((k // 16) % 16), blue)


def colour_index(rgb: np.ndarray) -> int:
    """The source frame index (mod 256) a decoded (H, W, 3) frame shows (its mean colour, rounded to the grid)."""
    mean = rgb.reshape(-1, 3).mean(axis=0)
    return int(round(mean[0] / COLOUR_STEP)) + 16 * int(round(mean[1] / COLOUR_STEP))


def write_index_video(path, num_frames: int, *, blue: int = 128, fps: int = VIDEO_FPS) -> VideoRef:
    """A flat-colour h264 mp4 whose frame k shows :func:`index_colour`(k) (PyAV), as a VideoRef (offset 0)."""
    from fractions import Fraction

    import av

    from wbdata.io import sha256_file
    from wbdata.motion import VideoRef

    height, width = VIDEO_SIZE
    with av.open(str(path), "w", format="mp4") as container:
        stream = container.add_stream("libx264", rate=fps, options={"crf": "18", "g": "10"})
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        stream.time_base = Fraction(1, fps)
        for k in range(num_frames):
            rgb = np.empty((height, width, 3), np.uint8)
            rgb[:] = index_colour(k, blue)
            frame = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format="yuv420p")
            frame.pts = k
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode(None):
            container.mux(packet)
    return VideoRef(str(path), sha256_file(path), 0.0)


def expected_source_frames(num_frames: int, fps: float, offset_s: float, video_fps: int = VIDEO_FPS) -> np.ndarray:
    """Source frame nearest t / fps + offset_s for each output frame t."""
    return np.floor((np.arange(num_frames) / fps + offset_s) * video_fps + 0.5).astype(int)


def decode_video(path) -> tuple[np.ndarray, list[np.ndarray]]:
    """(frame times s, RGB frames) of every frame of an mp4, in presentation order."""
    import av

    times, frames = [], []
    with av.open(str(path)) as container:
        for frame in container.decode(container.streams.video[0]):
            times.append(float(frame.time))
            frames.append(frame.to_ndarray(format="rgb24"))
    order = np.argsort(times)
    return np.asarray(times)[order], [frames[i] for i in order]
