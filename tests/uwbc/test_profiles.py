"""Controller capability profiles (wbdata/uwbc/profiles.py): the seed profiles' facts and schema errors."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from wbdata.errors import SchemaError
from wbdata.robot import g1
from wbdata.schema import load_yaml
from wbdata.uwbc.profiles import available_profiles, load_profile, load_profiles, parse_profile, profiles_dir


def test_seed_profiles_consume_the_spec_slots():
    expected = {
        "sonic": list(range(16, 46)) + [48, 49],
        "amo": [0, 1, 2, 6, 7, 10, 11, 12, 13, 14, 15, 46],
        "gear_wbc": [0, 1, 2, 3, 4, 5, 10, 11, 12, 13, 14, 15, 46],
        "homie": [0, 1, 2, 3, 4, 5, 10, 11, 12],
    }
    assert set(available_profiles()) >= set(expected)
    for name, slots in expected.items():
        profile = load_profile(name)
        assert np.flatnonzero(profile.consumed).tolist() == slots, name
        assert profile.control_rate_hz == 50.0


def test_ranges_from_the_notes_and_the_robot_model():
    amo = load_profile("amo")
    assert (amo.range_lower[0], amo.range_upper[0]) == (-0.5, 0.5)
    assert (amo.range_lower[1], amo.range_upper[1]) == (-0.4, 0.4)
    assert (amo.range_lower[14], amo.range_upper[14]) == (-0.52, 1.57)  # torso pitch
    assert np.isnan(amo.range_lower[10])  # AMO publishes no height range
    gear = load_profile("gear_wbc")
    assert (gear.range_lower[5], gear.range_upper[5]) == (-1.0, 1.0)
    sonic = load_profile("sonic")
    joints = g1().actuated_joints[:15]
    np.testing.assert_array_equal(sonic.range_lower[16:31], [j.position_limits_rad[0] for j in joints])
    np.testing.assert_array_equal(sonic.range_upper[31:46], [j.velocity_limit_rad_s for j in joints])
    np.testing.assert_array_equal(sonic.range_lower[31:46], [-j.velocity_limit_rad_s for j in joints])


def test_native_vectors():
    amo = load_profile("amo")
    assert amo.native_names == (
        "vx",
        "target_yaw",
        "vy",
        "height_offset",
        "torso_yaw",
        "torso_pitch",
        "torso_roll",
        "turning_flag",
    )
    assert dict(amo.derived_by_controller).keys() == {"stand_flag"}
    assert amo.context_slots == (2, 11, 12)
    assert [c.frame for c in amo.native] == [
        "pelvis",
        "episode",
        "pelvis",
        "world",
        "heading",
        "heading",
        "heading",
        "none",
    ]
    gear = load_profile("gear_wbc")
    assert dict(gear.derived_by_controller).keys() == {"stand_flag"}
    assert {c.name: c.frame for c in gear.native}["wz"] == "pelvis"
    sonic = load_profile("sonic")
    assert sonic.native_dim == 32
    assert sonic.native_names[:3] == (
        "joint_pos.left_hip_pitch_joint",
        "joint_pos.right_hip_pitch_joint",
        "joint_pos.waist_yaw_joint",
    )  # Isaac Lab order
    assert load_profile("homie").native_dim == 4


def test_load_profiles_parses_comma_lists_and_rejects_unknown_and_duplicates():
    assert [p.name for p in load_profiles("sonic, amo,gear_wbc")] == ["sonic", "amo", "gear_wbc"]
    with pytest.raises(SchemaError, match="no such controller profile.*available"):
        load_profiles("amo,nope")
    with pytest.raises(SchemaError, match="twice"):
        load_profiles("amo,amo")


def _amo():
    return copy.deepcopy(load_yaml(profiles_dir() / "amo.yaml"))


def _component(data, name):
    return next(c for c in data["native"]["components"] if c["name"] == name)


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda d: d["consumes"].append("base_lin_vel.w"), "consumes[5]"),
        (lambda d: d["consumes"].append("wobble"), "consumes[5]"),
        (lambda d: d["consumes"].append("base_lin_vel.x"), "consumes[5]"),
        (lambda d: d["valid_ranges"].update({"base_lin_vel.x": [0.5, -0.5]}), "valid_ranges.base_lin_vel.x"),
        (lambda d: d["valid_ranges"].update({"base_ang_vel.z": [-1, 1]}), "valid_ranges.base_ang_vel.z"),
        (
            lambda d: d["valid_ranges"].update({"heading": {"from_robot": "position_limits"}}),
            "valid_ranges.heading.from_robot",
        ),
        (
            lambda d: d["derivation"]["turning_flag"].pop("min_abs_heading_rate_rad_s"),
            "derivation.turning_flag.min_abs_heading_rate_rad_s",
        ),
        (
            lambda d: d["derivation"]["turning_flag"].update(max_planar_speed_m_s="fast"),
            "derivation.turning_flag.max_planar_speed_m_s",
        ),
        (
            lambda d: d["derivation"]["turning_flag"].update(max_planar_speed_m_s=-0.1),
            "derivation.turning_flag.max_planar_speed_m_s",
        ),
        (lambda d: d["residuals"].append("locomotion_mode"), "residuals[1]"),
        (lambda d: d["residuals"].append("stand_flag"), "residuals[1]"),
        (lambda d: d["residuals"].remove("turning_flag"), "residuals"),
        (lambda d: d["derived_by_controller"].update(turning_flag="x"), "derived_by_controller.turning_flag"),
        (lambda d: d["derived_by_controller"].update(wobble="x"), "derived_by_controller.wobble"),
        (lambda d: _component(d, "torso_pitch").update(frame="pelvis"), "native.components[torso_pitch].frame"),
        (lambda d: _component(d, "vx").update(frame="heading"), "native.components[vx].frame"),
        (lambda d: _component(d, "vx").update(frame="camera"), "native.components[vx].frame"),
        (lambda d: _component(d, "vx").pop("frame"), "native.components[vx].frame"),
        (lambda d: _component(d, "vx")["from_uwbc"].update(tilt=[12, 11]), "native.components[vx].from_uwbc.tilt"),
        (lambda d: _component(d, "vx")["from_uwbc"].update(component="w"), "native.components[vx].from_uwbc.component"),
        (lambda d: _component(d, "vx")["to_uwbc"].update(component="y"), "native.components[vx].to_uwbc"),
        (
            lambda d: _component(d, "vx")["from_uwbc"].update(slots=[13, 14, 15]),
            "native.components[vx].from_uwbc.slots",
        ),
        (
            lambda d: _component(d, "torso_roll")["to_uwbc"].update(op="body_to_heading"),
            "native.components[torso_roll].to_uwbc.component",
        ),
        (
            lambda d: d["native"]["components"].remove(_component(d, "torso_roll")),
            "native.components[torso_yaw].from_uwbc",
        ),
        (lambda d: d["consumes"].remove("pelvis_tilt"), "native.components[vx].from_uwbc"),
        (lambda d: d["consumes"].append("pelvis_xy"), "native.components"),
        (
            lambda d: _component(d, "height_offset")["to_uwbc"].update(offset=0.7),
            "native.components[height_offset].to_uwbc",
        ),
        (
            lambda d: [_component(d, "height_offset")[k].update(slot=5) for k in ("from_uwbc", "to_uwbc")],
            "native.components[height_offset].from_uwbc",
        ),
        (
            lambda d: _component(d, "height_offset")["to_uwbc"].update(slot=1),
            "native.components[height_offset].to_uwbc",
        ),
        (
            lambda d: _component(d, "target_yaw")["from_uwbc"].update(op="sin_cos"),
            "native.components[target_yaw].from_uwbc.op",
        ),
        (lambda d: d["native"]["components"].pop(), "native.components"),
        (lambda d: d.update(name="amo2"), "name"),
        (lambda d: d.update(control_rate_hz=0), "control_rate_hz"),
        (lambda d: d.pop("native"), "native"),
    ],
)
def test_profile_errors_name_the_bad_key(edit, key):
    data = _amo()
    edit(data)
    with pytest.raises(SchemaError) as info:
        parse_profile(data, profiles_dir() / "amo.yaml")
    assert info.value.key == key, str(info.value)
    assert "amo.yaml" in info.value.source


def test_code_map_must_invert():
    data = copy.deepcopy(load_yaml(profiles_dir() / "sonic.yaml"))
    _component(data, "planner_mode")["to_uwbc"]["map"][8] = 4
    with pytest.raises(SchemaError) as info:
        parse_profile(data, profiles_dir() / "sonic.yaml")
    assert info.value.key == "native.components[planner_mode].to_uwbc.map"


def test_a_new_controller_is_a_new_file(tmp_path):
    data = copy.deepcopy(load_yaml(profiles_dir() / "homie.yaml"))
    data["name"] = "homie_fast"
    data["valid_ranges"]["base_lin_vel.x"] = [-1.0, 2.0]
    path = tmp_path / "homie_fast.yaml"
    path.write_text(yaml.safe_dump(data))
    profile = load_profile(path)
    assert profile.name == "homie_fast" and profile.range_upper[0] == 2.0


def test_registry_consumers_are_the_profiles_that_consume_each_residual():
    from wbdata.uwbc.spec import default_spec

    profiles = {name: load_profile(name) for name in available_profiles()}
    for entry in default_spec().residuals:
        assert set(entry.consumers) == {n for n, p in profiles.items() if entry.name in p.residuals}, entry.name
