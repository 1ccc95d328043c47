"""QA recording benchmark: seconds and frames/s of wbdata.qa.write_qa_recording, and the .rrd size.

Run: python benchmarks/qa_recording.py [--frames N ...] [--repeat N] [--robots DIR]
The bundled PICO sample retargeted (Dex3 fingers), its targets, and its labels (3 profiles + gate), tiled to N frames
(the motion repeats; the arrays are what counts). Each case writes robot + human + targets + labels + quality, the
full recording `wbdata qa` writes. Prints one line per case (best of N repeats; one process).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from wbdata.capture.registry import read_capture
from wbdata.motion import HumanMotion, RobotMotion
from wbdata.qa.recording import write_qa_recording
from wbdata.retarget import retarget_motion
from wbdata.retarget.retarget import retarget_targets
from wbdata.retarget.targets import RetargetTargets
from wbdata.sample_data import sample_capture_path
from wbdata.uwbc.gate_map import GateParams, load_or_build_gate_map
from wbdata.uwbc.labels import label_motion
from wbdata.uwbc.profiles import load_profiles


def tile(arr: np.ndarray, num: int) -> np.ndarray:
    reps = -(-num // len(arr))
    return np.concatenate([arr] * reps)[:num]


def tiled_inputs(human: HumanMotion, robot: RobotMotion, targets: RetargetTargets, labels: dict, num: int):
    times = np.arange(num) / human.fps
    big_human = human.replace(
        joint_pos_world_m=tile(human.joint_pos_world_m, num),
        joint_quat_world_wxyz=tile(human.joint_quat_world_wxyz, num),
        timestamps_s=times,
        frame_valid=tile(human.frame_valid, num),
        devices={},
        hand_joint_pos_world_m=tile(human.hand_joint_pos_world_m, num),
        hand_joint_quat_world_wxyz=tile(human.hand_joint_quat_world_wxyz, num),
        hand_active=tile(human.hand_active, num),
    )
    big_robot = RobotMotion(
        tile(robot.root_pos_world_m, num),
        tile(robot.root_quat_world_wxyz, num),
        tile(robot.joint_pos_rad, num),
        robot.fps,
        tile(robot.frame_valid, num),
        hand_joint_pos=tile(robot.hand_joint_pos, num),
        hand_joint_names=robot.hand_joint_names,
        hand_joint_units=robot.hand_joint_units,
        hand_model=robot.hand_model,
    )
    big_targets = RetargetTargets(
        targets.frame_names,
        tile(targets.pos_world_m, num),
        tile(targets.quat_world_wxyz, num),
        targets.pos_weight,
        targets.ori_weight,
        targets.fps,
        targets.human_frame_names,
    )
    n0 = len(labels["uwbc"])
    big_labels = {k: (tile(v, num) if getattr(v, "ndim", 0) and len(v) == n0 else v) for k, v in labels.items()}
    return big_human, big_robot, big_targets, big_labels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, nargs="+", default=[430, 5000, 30000])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--robots", default=None, help="official G1 directory (meshes)")
    args = parser.parse_args()

    human = read_capture(sample_capture_path()).segments[0]
    robot, report = retarget_motion(human, hand_model="dex3")
    targets = retarget_targets(human)[0]
    params = GateParams.defaults()
    labels = label_motion(
        robot, load_profiles("sonic,amo,gear_wbc"), gate_map=load_or_build_gate_map(params), gate_params=params
    )
    arrays = labels.to_arrays()[0]
    with tempfile.TemporaryDirectory() as tmp:
        for num in args.frames:
            h, r, t, lab = tiled_inputs(human, robot, targets, arrays, num)
            out = Path(tmp) / f"qa_{num}.rrd"
            best = np.inf
            for _ in range(args.repeat):
                start = time.perf_counter()
                write_qa_recording(out, r, human=h, labels=lab, quality=report, targets=t, official_dir=args.robots)
                best = min(best, time.perf_counter() - start)
            print(
                f"{num:>7} frames ({num / r.fps:7.1f} s of motion): {best:6.2f} s, {num / best:8.0f} frames/s, "
                f"{out.stat().st_size / 1e6:7.1f} MB{' (meshes)' if args.robots else ''}"
            )


if __name__ == "__main__":
    main()
