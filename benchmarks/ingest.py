"""Ingest benchmark: frames/s of PICO parsing, AMASS loading (SMPL-X body model and stored-joints paths) and BVH.

Run: python benchmarks/ingest.py [--repeat N] [--amass-frames N]
Prints one line per case. Single process; the machine's other load shows up as noise (take the best of N).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # tests/synthetic_smpl.py writes the synthetic SMPL-X model files

from timing import (
    best_seconds,  # benchmarks/timing.py (this script's directory is on sys.path)
)

from tests.synthetic_smpl import write_model  # noqa: E402
from wbdata.capture.config import IngestConfig  # noqa: E402
from wbdata.capture.registry import read_capture  # noqa: E402
from wbdata.sample_data import sample_capture_path  # noqa: E402

CMU_BVH = REPO.parent / "shared" / "data" / "mocap" / "cmu_01_01.bvh"


def pico_source_frames(path: Path) -> int:
    return sum(1 for _ in path.open()) - 1  # one JSON frame per line after the header


def report(name: str, frames: int, seconds: float) -> None:
    print(f"{name:<44} {frames:>7} frames  {seconds * 1e3:8.1f} ms  {frames / seconds:>10,.0f} frames/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--amass-frames", type=int, default=10_000)
    args = parser.parse_args()

    sample = sample_capture_path()
    config = IngestConfig.defaults()
    n = pico_source_frames(sample)
    report(
        "PICO XRoboToolkit txt (sample, -> 50 Hz)", n, best_seconds(lambda: read_capture(sample, config), args.repeat)
    )

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        models = tmp / "models"
        write_model(models, "smplx", "neutral")
        rng = np.random.default_rng(0)
        t = args.amass_frames
        poses = rng.normal(0.0, 0.2, (t, 165))
        capture = tmp / "seq_smplx.npz"
        np.savez(
            capture,
            poses=poses,
            trans=rng.normal(0, 0.1, (t, 3)),
            betas=np.zeros(10),
            gender="neutral",
            mocap_frame_rate=np.array(120.0),
        )
        smplx_config = config.with_overrides(smpl_model_dir=str(models), min_segment_s=0.0)
        report(
            "AMASS SMPL-X npz via body model (synthetic)",
            t,
            best_seconds(lambda: read_capture(capture, smplx_config), args.repeat),
        )
        motion = read_capture(capture, smplx_config).segments[0]
        with_joints = tmp / "seq_joints.npz"
        np.savez(
            with_joints,
            poses=poses,
            trans=rng.normal(0, 0.1, (t, 3)),
            betas=np.zeros(10),
            gender="neutral",
            mocap_frame_rate=np.array(120.0),
            joints=motion.joint_pos_world_m,
        )
        report(
            "AMASS SMPL-X npz with stored joints",
            t,
            best_seconds(lambda: read_capture(with_joints, config), args.repeat),
        )

    if CMU_BVH.is_file():
        report("BVH CMU cgspeed (real clip)", 2752, best_seconds(lambda: read_capture(CMU_BVH, config), args.repeat))
    else:
        print(f"BVH: {CMU_BVH} not found, skipped")


if __name__ == "__main__":
    main()
