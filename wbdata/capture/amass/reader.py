"""AMASS-style SMPL-family npz captures -> HumanMotion (:mod:`~wbdata.capture.amass.sequence` for the fields,
:mod:`~wbdata.capture.amass.joints` for the positions).

World: AMASS is Z-up already (the root orientation carries SMPL's Y-up -> Z-up turn); positions are kept as they are.

SMPL-X expression coefficients, if a file has them, are not applied (zero expression).
Orientations: global rotations G_j = G_parent(j) @ R_j over the SMPL-24 chain (hand joints: the family's hand
joint, see ``smpl_families.yaml``), mapped to canonical joint frames with ``frame_convention("amass_zup")``.

The file is loaded with ``allow_pickle=False``; object members are refused (UntrustedFileError) unless
``config.trust_pickle`` is set.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbdata.capture.amass.joints import joint_positions_m
from wbdata.capture.amass.sequence import (
    CONVENTION,
    float_field,
    load_npz_members,
    parse_sequence,
    smpl24_local_rotations,
)
from wbdata.capture.anthropometry import estimate_subject_height_m
from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.frames import frame_convention
from wbdata.capture.resample import resample_uniform
from wbdata.capture.safe_npz import npz_member_names
from wbdata.capture.skeleton_fk import global_rotations
from wbdata.errors import CaptureError, MotionValidationError
from wbdata.io import sha256_file
from wbdata.motion import HumanMotion
from wbdata.rotations import matrix_to_quat_wxyz
from wbdata.skeleton import smpl24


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
