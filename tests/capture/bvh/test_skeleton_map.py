"""BVH skeleton maps (schemas/skeletons/bvh_*.yaml, wbdata/capture/bvh/skeleton_map.py): every SMPL-24 joint mapped
with proper rest rotations, contract errors named by key, LAFAN1 axes checked against GMR, unknown skeletons listed."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.capture.bvh.helpers import (
    CHAIN,
    CMU_UNIT_M,
    GMR_LAFAN1_TO_G1,
    angle_deg,
    lafan_tpose_text,
    read_error,
    write,
)
from wbdata.capture.bvh.skeleton_map import JointAxes, bvh_skeleton, bvh_skeletons
from wbdata.errors import SchemaError
from wbdata.schema import parse_contract


def test_skeleton_schemas_map_all_24_joints_with_proper_rest_rotations():
    names = {s.name for s in bvh_skeletons()}
    assert {"cmu_cgspeed", "lafan1"} <= names
    cmu, lafan = bvh_skeleton("cmu_cgspeed"), bvh_skeleton("lafan1")
    assert cmu.unit_scale_m == CMU_UNIT_M and lafan.unit_scale_m == 0.01
    assert cmu.convention.name == "yup_face_z" and cmu.rest == "world_aligned" and lafan.rest == "per_joint"
    for skeleton in (cmu, lafan):
        assert len(skeleton.smpl24_joints) == 24
        for joint in skeleton.smpl24_joints:
            c = skeleton.canonical_to_rest(joint)
            np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(c) == pytest.approx(1.0)
    # LAFAN1 Hips: canonical forward/left/up are local +Y/+Z/+X, i.e. the quaternion (0.5, 0.5, 0.5, 0.5).
    np.testing.assert_allclose(lafan.canonical_to_rest("Hips"), [[0, 0, 1], [1, 0, 0], [0, 1, 0]])


def test_joint_axes_errors_name_the_key():
    def axes(entry):
        return parse_contract(JointAxes, entry, Path("s.yaml"), prefix="orientation.joint_axes.Hips")

    with pytest.raises(SchemaError, match=r"s\.yaml: key 'orientation\.joint_axes\.Hips\.up'"):
        axes({"forward": "+Y", "left": "+Z", "up": "X"})
    with pytest.raises(SchemaError, match="right-handed"):
        axes({"forward": "+Y", "left": "+Z", "up": "-X"})
    with pytest.raises(SchemaError, match=r"joint_axes\.Hips\.up': missing"):
        axes({"forward": "+Y", "left": "+Z"})
    with pytest.raises(SchemaError, match=r"joint_axes\.Hips\.down': unknown key"):
        axes({"forward": "+Y", "left": "+Z", "up": "+X", "down": "-X"})
    np.testing.assert_array_equal(
        axes({"forward": "+Y", "left": "+Z", "up": "+X"}).matrix(), [[0, 0, 1], [1, 0, 0], [0, 1, 0]]
    )


@pytest.mark.parametrize("joint", sorted(GMR_LAFAN1_TO_G1))
def test_lafan1_joint_axes_agree_with_gmr_g1_offsets(joint):
    """Independent check of the schema's per-joint frames (roll included), from another project's numbers.

    GMR: R_link = M G_j Q_j. Ours: M G_j C_j = canonical pose A of that body part. So Q_j = C_j A^T.
    """
    quat, pose = GMR_LAFAN1_TO_G1[joint]
    ours = bvh_skeleton("lafan1").canonical_to_rest(joint) @ pose.as_matrix().T
    gmr = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    assert angle_deg(ours, gmr) < 1e-6


def test_lafan1_names_missing_an_end_site_is_reported(tmp_path):
    text = lafan_tpose_text()
    # Give LeftHand a child instead of its End Site: LAFAN1's Left_Hand maps to "LeftHand/End Site".
    text = re.sub(
        r"(JOINT LeftHand\n\s*\{\n\s*OFFSET 25 0 0\n\s*CHANNELS 3 Zrotation Yrotation Xrotation\n)"
        r"\s*End Site\n\s*\{\n\s*OFFSET 0 0 0\n\s*\}\n",
        r"\1JOINT LeftFinger\n{\nOFFSET 5 0 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 1 0 0\n}\n}\n",
        text,
    )
    assert "LeftFinger" in text
    err = read_error(write(tmp_path, text))
    assert "lafan1" in str(err) and "LeftHand/End Site" in str(err)


def test_unknown_skeleton_lists_the_supported_ones(tmp_path):
    err = read_error(write(tmp_path, CHAIN))
    text = str(err)
    assert "unknown BVH skeleton" in text and "Root, A, B" in text
    assert "cmu_cgspeed" in text and "lafan1" in text
