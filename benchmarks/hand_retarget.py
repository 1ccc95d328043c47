"""Finger retargeting benchmark: frames/s of wbdata.retarget.hands.finger_angles per hand model.

Run: python benchmarks/hand_retarget.py [--frames N] [--repeat N]
The bundled PICO sample's hands (both tracked most of the time) tiled to N frames. Prints one line per model.
Single process; take the best of N repeats (the machine's other load shows up as noise).
"""

from __future__ import annotations

import argparse

import numpy as np
from timing import (
    best_seconds,  # benchmarks/timing.py (this script's directory is on sys.path)
)

from wbdata.capture.registry import read_capture
from wbdata.retarget.hands import finger_angles
from wbdata.robot.hands import hand_model, hand_model_names
from wbdata.sample_data import sample_capture_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    motion = read_capture(sample_capture_path()).segments[0]
    reps = -(-args.frames // motion.num_frames)
    pos = np.tile(motion.hand_joint_pos_world_m, (reps, 1, 1, 1))[: args.frames]
    quat = np.tile(motion.hand_joint_quat_world_wxyz, (reps, 1, 1, 1))[: args.frames]
    active = np.tile(motion.hand_active, (reps, 1))[: args.frames]
    for name in hand_model_names():
        model = hand_model(name)
        seconds = best_seconds(lambda model=model: finger_angles(pos, quat, active, model), args.repeat)
        print(
            f"finger_angles {name:14s} H={model.num_joints:2d}  {args.frames} frames  {seconds * 1e3:8.1f} ms  "
            f"{args.frames / seconds:,.0f} frames/s"
        )


if __name__ == "__main__":
    main()
