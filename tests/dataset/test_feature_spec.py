"""The feature spec contract (schemas/dataset/lerobot_g1.yaml): errors name the file and the dotted key, a feature
by its key."""

from __future__ import annotations

import copy

import pytest

from wbdata.dataset.feature_spec import load_feature_spec, parse_feature_spec
from wbdata.dataset.metadata import DEFAULT_FEATURES
from wbdata.errors import SchemaError
from wbdata.schema import load_yaml, schemas_root

SPEC_PATH = schemas_root() / "dataset/lerobot_g1.yaml"


def test_feature_keys_start_with_their_role_and_labels_are_not_model_inputs():
    spec = load_feature_spec()
    keys = [f.key for f in spec.features]
    inputs = [
        "observation.state",
        "observation.joint_vel_rad_s",
        "observation.imu_gravity_pelvis",
        "observation.imu_ang_vel_pelvis_rad_s",
        "observation.odometry_heading_episode",
        "observation.odometry_pelvis_xy_episode_m",
        "action",
        "action.uwbc",
        "action.manipulation",
    ]
    assert keys[: len(inputs)] == inputs
    for f in spec.features:
        assert f.key == "action" or f.key.startswith(f.role + ".")
        if f.role in ("label", "reference"):
            assert not f.key.startswith(("observation", "action"))
    assert all(k.startswith(("label.", "reference.")) for k in keys[len(inputs) :])
    assert not set(keys) & set(DEFAULT_FEATURES)


@pytest.mark.parametrize("key", ["observation.gate", "action_gate", "gate", "label/gate"])
def test_a_label_named_like_a_model_input_is_refused(key):
    data = load_yaml(SPEC_PATH)
    entry = next(f for f in data["features"] if f["key"] == "label.gate")
    entry["key"] = key
    with pytest.raises(SchemaError, match=rf"features\[{key}\]\.key"):
        parse_feature_spec(data, SPEC_PATH)


def test_spec_errors_name_the_key():
    data = load_yaml(SPEC_PATH)
    bad = copy.deepcopy(data)
    bad["features"][0]["parts"][0]["source"] = "robot.joint_vel"
    with pytest.raises(SchemaError, match=r"features\[observation.state\]\.parts\[0\]\.source.*unknown source"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    bad["joint_sdk_names"][3] = ["left_hip_yaw_joint", "kLeftKnee"]
    with pytest.raises(SchemaError, match=r"joint_sdk_names\[3\]"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    next(f for f in bad["features"] if f["key"] == "label.gate")["valid"] = "label.gate_missing"
    with pytest.raises(SchemaError, match=r"features\[label.gate\]\.valid"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    bad["codebase_version"] = "v2.1"
    with pytest.raises(SchemaError, match="codebase_version"):
        parse_feature_spec(bad, SPEC_PATH)


def test_video_spec_errors_name_the_key():
    spec = load_feature_spec()
    data = load_yaml(spec.path)
    data["videos"][0]["encoder"] = "no_such_encoder"
    with pytest.raises(SchemaError, match=r"videos\[0\].encoder"):
        parse_feature_spec(data, spec.path)
    data = load_yaml(spec.path)
    data["videos"][0]["key"] = "camera.head"
    with pytest.raises(SchemaError, match=r"videos\[0\].key"):
        parse_feature_spec(data, spec.path)
    data = load_yaml(spec.path)
    del data["videos"][0]["gop"]
    with pytest.raises(SchemaError, match=r"videos\[0\].gop"):
        parse_feature_spec(data, spec.path)


def test_structure_errors_name_the_key_and_the_file():
    data = load_yaml(SPEC_PATH)
    bad = copy.deepcopy(data)
    bad["layout"]["chunks_size"] = 0
    with pytest.raises(SchemaError, match=r"lerobot_g1\.yaml.*layout\.chunks_size.*greater than 0"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    next(f for f in bad["features"] if f["key"] == "label.gate")["scalr"] = True
    with pytest.raises(SchemaError, match=r"features\[label\.gate\]\.scalr.*unknown key"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    del next(f for f in bad["features"] if f["key"] == "label.gate")["unit"]
    with pytest.raises(SchemaError, match=r"features\[label\.gate\]\.unit.*missing"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    bad["features"][0]["parts"][0]["names"] = "no_such_rule"
    with pytest.raises(SchemaError, match=r"features\[observation\.state\]\.parts\[0\]\.names.*naming rule"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    bad["quantiles"] = [0.5, 0.1]
    with pytest.raises(SchemaError, match=r"key 'quantiles'.*increasing"):
        parse_feature_spec(bad, SPEC_PATH)
    bad = copy.deepcopy(data)
    bad["version"] = 1
    with pytest.raises(SchemaError, match=r"key 'version'"):
        parse_feature_spec(bad, SPEC_PATH)


def test_the_spec_is_frozen_and_its_content_hash_follows_the_content():
    import pydantic

    spec = load_feature_spec()
    assert spec.path == str(SPEC_PATH) and len(spec.content_hash) == 64
    assert spec.chunks_size == 1000 and spec.quantile_keys == ("q01", "q10", "q50", "q90", "q99")
    assert spec.joint_sdk_order[0] == "kLeftHipPitch" and len(spec.joint_sdk_order) == 29
    with pytest.raises(pydantic.ValidationError):
        spec.default_task = "x"
    small = spec.with_layout(data_files_size_in_mb=1)
    assert small.data_files_size_in_mb == 1 and spec.data_files_size_in_mb == 100
    assert small.content_hash == spec.content_hash and small.path == spec.path
    with pytest.raises(KeyError):
        spec.with_layout(fps=30)
    data = load_yaml(SPEC_PATH)
    data["default_task"] = "walk"
    assert parse_feature_spec(data, SPEC_PATH).content_hash != spec.content_hash
    assert parse_feature_spec(load_yaml(SPEC_PATH), SPEC_PATH).content_hash == spec.content_hash
