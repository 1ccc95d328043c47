"""Skeleton definitions (wbdata/skeleton.py, schemas/skeletons/): known joints and parents, mirror pairs, the G1
joint order; a bad file names the key."""

from __future__ import annotations

import pytest

from wbdata.errors import SchemaError
from wbdata.schema import load_contract
from wbdata.skeleton import SkeletonFile, g1_joint_names, hand26, smpl24


def test_smpl24_tree_and_mirror_pairs():
    skeleton = smpl24()
    assert skeleton.num_joints == 24 and skeleton.joint_names[0] == "Pelvis" and skeleton.parents[0] == -1
    assert skeleton.joint_names[skeleton.parents[skeleton.index("Left_Knee")]] == "Left_Hip"
    for left, right in skeleton.mirror_pairs:
        assert skeleton.joint_names[left].replace("Left", "Right") == skeleton.joint_names[right]
    with pytest.raises(KeyError, match="smpl24"):
        skeleton.index("Tail")
    assert hand26().num_joints == 26


def test_g1_joint_order_is_the_sdk_order():
    names = g1_joint_names()
    assert len(names) == 29 and names[0] == "left_hip_pitch_joint" and names[14] == "waist_pitch_joint"


def test_a_bad_skeleton_file_names_the_key(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        "schema: wbdata.skeleton\nversion: 1\nname: bad\njoints:\n  - {name: a, parent: null}\n  - {name: 3}\n"
    )
    with pytest.raises(SchemaError) as info:
        load_contract(SkeletonFile, path, kind="wbdata.skeleton")
    assert info.value.key == "joints[1].name" and str(path) in str(info.value)
