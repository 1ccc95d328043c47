"""BVH forward kinematics (wbdata/capture/bvh/fk.py) on a synthetic chain with hand-computed answers."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from tests.capture.bvh.helpers import (
    CHAIN,
    bvh_text,
)
from wbdata.capture.bvh.fk import forward_kinematics, local_transforms
from wbdata.capture.bvh.parse import parse_bvh


def test_chain_fk_matches_hand_computed_positions():
    clip = parse_bvh(CHAIN, "chain.bvh")
    assert clip.joint_names == ("Root", "A", "B", "B/End Site")
    assert clip.num_frames == 4 and clip.fps == 10.0
    pos, _ = forward_kinematics(clip)
    expected = np.array(
        [
            # rest: position channels replace the root OFFSET (Z=3, X=1, Y=2 -> (1, 2, 3)).
            [[1, 2, 3], [2, 2, 3], [2, 4, 3], [2, 4, 6]],
            # root Rz(90): A -> root + (0,1,0); A Ry(90): B -> A + Rz Ry (0,2,0) = A + (-2,0,0); end -> B + (0,3,0).
            [[1, 2, 3], [1, 3, 3], [-1, 3, 3], [-1, 6, 3]],
            # A "Zrotation Yrotation Xrotation" = (90, 0, 90): R = Rz(90) Rx(90); B = A + (0,0,2), end = B + (3,0,0).
            [[1, 2, 3], [2, 2, 3], [2, 2, 5], [5, 2, 5]],
            # B "Yrotation Xrotation Zrotation" = (90, 90, 0): R = Ry(90) Rx(90); end = B + (0,-3,0).
            [[1, 2, 3], [2, 2, 3], [2, 4, 3], [2, 1, 3]],
        ],
        dtype=float,
    )
    np.testing.assert_allclose(pos, expected, atol=1e-12)


def test_channel_rotation_is_the_intrinsic_product_in_file_order():
    rng = np.random.default_rng(0)
    angles = rng.uniform(-180, 180, size=(6, 9))
    frames = [" ".join(f"{v:.6f}" for v in np.concatenate([[3, 1, 2], row])) for row in angles]
    clip = parse_bvh(bvh_text(CHAIN.split("MOTION")[0] + "MOTION\n", frames, "0.1"), "chain.bvh")
    rot, _ = local_transforms(clip)
    for joint, cols, order in ((0, slice(0, 3), "XYZ"), (1, slice(3, 6), "ZYX"), (2, slice(6, 9), "YXZ")):
        want = Rotation.from_euler(order, np.round(angles[:, cols], 6), degrees=True).as_matrix()
        np.testing.assert_allclose(rot[:, joint], want, atol=1e-9)
