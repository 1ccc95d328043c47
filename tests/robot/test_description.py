"""The embedded G1 description: contents, schema validation (errors name the key), hand composition, model_hash."""

from __future__ import annotations

import copy
import hashlib
import importlib.util
import math
import sys
from functools import lru_cache

import pytest
import yaml

from wbdata.errors import SchemaError
from wbdata.robot import g1, load_description, model_hash
from wbdata.robot.description import G1_DESCRIPTION, parse_description
from wbdata.schema import schemas_root
from wbdata.skeleton import g1_joint_names

from .helpers import REPO_TOOLS


@lru_cache(maxsize=1)
def _raw_text() -> str:
    return (schemas_root() / G1_DESCRIPTION).read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _raw() -> dict:
    return yaml.safe_load(_raw_text())


def raw() -> dict:
    """A fresh, mutable copy of the packaged YAML mapping."""
    return copy.deepcopy(_raw())


def entry(items: list, name: str) -> dict:
    return next(item for item in items if item["name"] == name)


# ------------------------------------------------------------------------------------------------------ contents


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
    assert tool.generate(official_dir) == _raw_text()


def test_recorded_source_hashes_match_the_official_files(official_dir):
    for name, digest in g1().source["sha256"].items():
        assert hashlib.sha256((official_dir / name).read_bytes()).hexdigest() == digest, name


# ------------------------------------------------------------------------------------------------------ validation


MUTATIONS = {
    "missing axis": (lambda d: entry(d["joints"], "left_knee_joint").pop("axis"), "joints[left_knee_joint].axis"),
    "axis not unit": (
        lambda d: entry(d["joints"], "left_knee_joint").update(axis=[0.0, 2.0, 0.0]),
        "joints[left_knee_joint].axis",
    ),
    "number as string": (
        lambda d: entry(d["joints"], "left_knee_joint")["origin"].update(xyz_m=[0, "0.1", 0]),
        "joints[left_knee_joint].origin.xyz_m[1]",
    ),
    "limits reversed": (
        lambda d: entry(d["joints"], "waist_yaw_joint").update(position_limits_rad=[1.0, -1.0]),
        "joints[waist_yaw_joint].position_limits_rad",
    ),
    "zero velocity limit": (
        lambda d: entry(d["joints"], "waist_yaw_joint").update(velocity_limit_rad_s=0),
        "joints[waist_yaw_joint].velocity_limit_rad_s",
    ),
    "unknown joint type": (
        lambda d: entry(d["joints"], "waist_yaw_joint").update(type="prismatic"),
        "joints[waist_yaw_joint].type",
    ),
    "unknown parent": (
        lambda d: entry(d["joints"], "waist_yaw_joint").update(parent="chest"),
        "joints[waist_yaw_joint].parent",
    ),
    "unknown key": (
        lambda d: entry(d["joints"], "waist_yaw_joint").update(damping=0.1),
        "joints[waist_yaw_joint].damping",
    ),
    "fixed joint with limits": (
        lambda d: entry(d["joints"], "head_joint").update(effort_limit_nm=1.0),
        "joints[head_joint].effort_limit_nm",
    ),
    "duplicate joint": (
        lambda d: d["joints"].append(copy.deepcopy(entry(d["joints"], "head_joint"))),
        "joints[head_joint]",
    ),
    "two parents": (lambda d: entry(d["joints"], "head_joint").update(child="logo_link"), "joints[head_joint].child"),
    "disconnected link": (lambda d: d["joints"].remove(entry(d["joints"], "head_joint")), "links[head_link]"),
    "negative mass": (
        lambda d: entry(d["links"], "torso_link")["inertial"].update(mass_kg=-1.0),
        "links[torso_link].inertial.mass_kg",
    ),
    "inertia not positive definite": (
        lambda d: entry(d["links"], "torso_link")["inertial"].update(inertia_kgm2=[1.0, 2.0, 0, 1.0, 0, 1.0]),
        "links[torso_link].inertial.inertia_kgm2",
    ),
    "bad geometry type": (
        lambda d: entry(d["links"], "left_ankle_roll_link")["collision"][0].update(type="capsule"),
        "links[left_ankle_roll_link].collision[0].type",
    ),
    "mesh path not a name": (
        lambda d: entry(d["links"], "pelvis")["visual"][0].update(file="meshes/pelvis.STL"),
        "links[pelvis].visual[0].file",
    ),
    "role to unknown frame": (lambda d: d["frames"]["roles"].update(torso="chest_link"), "frames.roles.torso"),
    "extra frame parent": (
        lambda d: d["frames"]["extra"][0].update(parent="toe"),
        "frames.extra[left_toe_link].parent",
    ),
    "foot link": (lambda d: d["foot_contacts"]["left"].update(link="left_foot"), "foot_contacts.left.link"),
    "too few foot points": (
        lambda d: d["foot_contacts"]["left"].update(sphere_centers_m=[[0, 0, 0]]),
        "foot_contacts.left.sphere_centers_m",
    ),
    "missing root height": (lambda d: d["floating_base"].pop("default_height_m"), "floating_base.default_height_m"),
    "wrong schema": (lambda d: d.update(schema="wbdata.skeleton"), "schema"),
    "wrong version": (lambda d: d.update(version=2), "version"),
    "missing links": (lambda d: d.pop("links"), "links"),
}


@pytest.mark.parametrize("mutate, key", MUTATIONS.values(), ids=MUTATIONS.keys())
def test_validation_errors_name_the_key(mutate, key):
    data = raw()
    mutate(data)
    with pytest.raises(SchemaError) as info:
        parse_description(data, "g1.yaml")
    assert (info.value.source, info.value.key) == ("g1.yaml", key)
    assert f"g1.yaml: key '{key}'" in str(info.value)


HAND_MUTATIONS = {
    "hand joint missing axis": (
        lambda h: entry(h["joints"], "right_hand_index_1_joint").pop("axis"),
        "hands.dex3.joints[right_hand_index_1_joint].axis",
    ),
    "replaces an unknown link": (lambda h: h["replaces_links"].append("tail_link"), "hands.dex3.replaces_links"),
    "hand link without its joint": (
        lambda h: h["joints"].remove(entry(h["joints"], "left_hand_palm_joint")),
        "links[left_hand_palm_link]",
    ),
}


@pytest.mark.parametrize("mutate, key", HAND_MUTATIONS.values(), ids=HAND_MUTATIONS.keys())
def test_hand_section_errors_name_the_key(mutate, key):
    data = raw()
    mutate(data["hands"]["dex3"])
    parse_description(copy.deepcopy(data), "g1.yaml")  # the base model does not read the hand section
    with pytest.raises(SchemaError) as info:
        parse_description(data, "g1.yaml", hands="dex3")
    assert info.value.key == key


def test_unknown_hand_model_is_named():
    with pytest.raises(SchemaError, match=r"key 'hands.inspire'.*dex3"):
        parse_description(raw(), "g1.yaml", hands="inspire")


def test_bad_file_is_named(tmp_path):
    bad = tmp_path / "g1.yaml"
    bad.write_text(_raw_text().replace("    axis: [0.0, 1.0, 0.0]\n", "    axis: [0.0, 1.0]\n", 1))
    with pytest.raises(SchemaError, match=r"g1.yaml: key 'joints\[left_hip_pitch_joint\].axis'"):
        load_description(bad)
    bad.write_text("links: [\n")
    with pytest.raises(SchemaError, match="invalid YAML"):
        load_description(bad)


# ------------------------------------------------------------------------------------------------------ model_hash


def test_model_hash_is_stable_and_formatting_independent(tmp_path):
    reference = model_hash(g1())
    assert len(reference) == 64 and model_hash(parse_description(raw(), "other/path.yaml")) == reference
    # Re-serialised (no comments, block style, other key order) and with the provenance changed: same model.
    data = raw()
    data["source"]["commit"] = "0" * 40
    data["frames"]["roles"] = dict(reversed(list(data["frames"]["roles"].items())))
    path = tmp_path / "reformatted.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=True, default_flow_style=False))
    assert model_hash(load_description(path)) == reference
    # An integer spelled without '.0' is the same number.
    data = raw()
    entry(data["joints"], "left_hip_pitch_joint")["velocity_limit_rad_s"] = 32
    assert model_hash(parse_description(data, "g1.yaml")) == reference


CHANGES = {
    "origin in the last digit": lambda d: entry(d["joints"], "left_hip_pitch_joint")["origin"]["xyz_m"].__setitem__(
        1, math.nextafter(0.064452, 1.0)
    ),
    "mass": lambda d: entry(d["links"], "torso_link")["inertial"].update(mass_kg=6.781),
    "effort limit": lambda d: entry(d["joints"], "left_knee_joint").update(effort_limit_nm=140.0),
    "mjcf limit": lambda d: entry(d["joints"], "left_ankle_roll_joint").pop("mjcf_effort_limit_nm"),
    "frame role": lambda d: d["frames"]["roles"].update(head="torso_link"),
    "toe offset": lambda d: d["frames"]["extra"][0]["origin"].update(xyz_m=[0.11, 0.0, -0.02]),
    "foot radius": lambda d: d["foot_contacts"]["left"].update(radius_m=0.006),
    "root height": lambda d: d["floating_base"].update(default_height_m=0.8),
}


@pytest.mark.parametrize("change", CHANGES.values(), ids=CHANGES.keys())
def test_model_hash_changes_with_the_model(change):
    data = raw()
    change(data)
    assert model_hash(parse_description(data, "g1.yaml")) != model_hash(g1())


def test_model_hash_distinguishes_the_hand_variant():
    assert model_hash(g1("dex3")) != model_hash(g1())
