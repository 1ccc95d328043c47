"""The robot description file contract (wbdata/robot/description/contract.py): errors name the key, hand sections
too."""

from __future__ import annotations

import copy

import pytest

from wbdata.errors import SchemaError
from wbdata.robot import load_description
from wbdata.robot.description import parse_description

from .description_files import entry, raw, raw_text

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
    bad.write_text(raw_text().replace("    axis: [0.0, 1.0, 0.0]\n", "    axis: [0.0, 1.0]\n", 1))
    with pytest.raises(SchemaError, match=r"g1.yaml: key 'joints\[left_hip_pitch_joint\].axis'"):
        load_description(bad)
    bad.write_text("links: [\n")
    with pytest.raises(SchemaError, match="invalid YAML"):
        load_description(bad)
