"""The packaged G1 description (wbdata/robot/description/loading.py): contents, hand composition, what the
extractor generates."""

from __future__ import annotations

import hashlib
import importlib.util
import sys

import pytest

from wbdata.robot import g1
from wbdata.skeleton import g1_joint_names

from .description_files import raw_text
from .helpers import REPO_TOOLS


def test_actuated_order_is_the_sdk_order():
    assert g1().actuated_joint_names == g1_joint_names()


def test_dex3_hands_follow_their_arms_and_replace_the_rubber_hands():
    base, hand = g1(), g1("dex3")
    names = hand.actuated_joint_names
    assert len(names) == 43 and hand.robot == "g1_29dof_with_hand_rev_1_0"
    left = [n for n in names if n.startswith("left_hand_")]
    assert names[names.index("left_wrist_yaw_joint") + 1 : names.index("right_shoulder_pitch_joint")] == tuple(left)
    assert left == [
        f"left_hand_{f}_joint" for f in ("thumb_0", "thumb_1", "thumb_2", "middle_0", "middle_1", "index_0", "index_1")
    ]
    assert [n for n in names if not n.startswith(("left_hand_", "right_hand_"))] == list(base.actuated_joint_names)
    link_names = {link.name for link in hand.links}
    assert "left_rubber_hand" not in link_names and "left_hand_palm_link" in link_names
    assert hand.joint("left_hand_palm_joint").child == "left_hand_palm_link"
    assert hand.frame("left_palm") == "left_hand_palm_link" and base.frame_roles.get("left_palm") is None


def test_frames_and_feet():
    d = g1()
    assert d.frame("left_foot") == "left_ankle_roll_link" and d.frame("torso") == "torso_link"
    toe = next(f for f in d.extra_frames if f.name == "left_toe_link")
    assert toe.parent == "left_ankle_roll_link" and toe.origin.xyz_m == (0.1, 0.0, -0.02)
    foot = d.feet["right"]
    assert foot.link == "right_ankle_roll_link" and len(foot.sphere_centers_m) == 4
    assert {round(p[2], 12) for p in foot.sole_points_m} == {-0.035}
    with pytest.raises(KeyError, match="roles"):
        d.frame("tail")


def test_description_is_immutable():
    d = g1()
    with pytest.raises(TypeError):
        d.frame_roles["torso"] = "pelvis"
    assert g1() is d


def test_yaml_is_what_the_extractor_generates(official_dir, monkeypatch):
    """The packaged YAML is byte-for-byte the output of tools/extract_g1_description.py on the official files."""
    spec = importlib.util.spec_from_file_location("extract_g1_description", REPO_TOOLS / "extract_g1_description.py")
    tool = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, tool)  # dataclasses look their module up while the tool loads
    spec.loader.exec_module(tool)
    assert tool.generate(official_dir) == raw_text()


def test_recorded_source_hashes_match_the_official_files(official_dir):
    for name, digest in g1().source["sha256"].items():
        assert hashlib.sha256((official_dir / name).read_bytes()).hexdigest() == digest, name
