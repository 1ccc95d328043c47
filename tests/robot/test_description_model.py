"""The robot description model (wbdata/robot/description/model.py): model_hash is stable and changes with the model."""

from __future__ import annotations

import math

import pytest
import yaml

from wbdata.robot import g1, load_description, model_hash
from wbdata.robot.description import parse_description

from .description_files import entry, raw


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
