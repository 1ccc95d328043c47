"""The dataset schema a feature spec and the first episode fix, and the columns it makes of an episode."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.dataset.helpers import episode
from wbdata.dataset.columns import resolve_schema
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.skeleton import g1_joint_names


def test_names_follow_lerobot_g1_and_the_slot_table():
    from wbdata.robot.hands import hand_model
    from wbdata.uwbc.spec import default_spec

    ep = episode(1)
    schema = resolve_schema(load_feature_spec(), ep)
    state = schema.feature("observation.state")
    dex3 = hand_model("dex3")
    assert state.names[:3] == ("kLeftHipPitch.q", "kLeftHipRoll.q", "kLeftHipYaw.q")
    assert state.names[28] == "kRightWristYaw.q"
    assert state.names[29:] == tuple(f"{n}.q" for n in dex3.sdk_names)
    assert state.info()["info"]["source_names"] == list(g1_joint_names()) + list(dex3.joint_names)
    assert schema.feature("action.uwbc").names == default_spec().slot_names
    assert schema.feature("action.manipulation").names == ep.labels.manipulation_names
    assert schema.feature("label.gate").info()["names"] is None and schema.feature("label.gate").shape == [1]
    assert schema.robot_type == dex3.lerobot_robot_type and schema.fps == 50


def test_columns_are_the_sources_in_order():
    ep = episode(2)
    schema = resolve_schema(load_feature_spec(), ep)
    cols = schema.columns(ep)
    np.testing.assert_array_equal(cols["observation.state"][:, :29], ep.motion.joint_pos_rad.astype(np.float32))
    np.testing.assert_array_equal(cols["observation.state"][:, 29:], ep.motion.hand_joint_pos.astype(np.float32))
    np.testing.assert_array_equal(cols["action.uwbc"], ep.labels.uwbc)
    np.testing.assert_array_equal(
        cols["reference.root_quat_world_wxyz"], ep.motion.root_quat_world_wxyz.astype(np.float32)
    )
    # NaN gate (not defined) is written as the spec's fill value, its validity stays False
    assert np.isnan(ep.labels.gate[:3]).all() and (cols["label.gate"][:3] == 0).all()
    assert not cols["label.gate_valid"][:3].any() and cols["label.gate_valid"][3:].all()
    assert cols["label.uwbc_valid"].dtype == bool and cols["action.uwbc"].dtype == np.float32


def test_optional_parts_follow_the_first_episode():
    spec = load_feature_spec()
    no_hands = resolve_schema(spec, episode(3, hands=False, gate_parts=False))
    assert no_hands.feature("observation.state").width == 29
    assert "label.gate_g_arm" not in [f.key for f in no_hands.features]
    assert no_hands.robot_type == spec.robot_type_default
    with pytest.raises(DatasetError, match="episode 'capture0004/0'.*hand model"):
        no_hands.columns(episode(4, hands=True, gate_parts=False))
    with pytest.raises(DatasetError, match="episode 'capture0005/0'.*has label.gate_g_arm"):
        no_hands.columns(episode(5, hands=False, gate_parts=True))
    with_parts = resolve_schema(spec, episode(6))
    with pytest.raises(DatasetError, match="episode 'capture0007/0'.*feature label.gate_g_arm.*labels.gate_g_arm"):
        with_parts.columns(episode(7, gate_parts=False))


def test_episodes_that_do_not_fit_are_refused_by_name():
    spec = load_feature_spec()
    schema = resolve_schema(spec, episode(0))
    with pytest.raises(DatasetError, match="episode 'capture0001/0'.*30 fps, the dataset 50 fps"):
        schema.columns(episode(1, fps=30.0))
    with pytest.raises(DatasetError, match="29.97 fps is not an integer"):
        resolve_schema(spec, episode(1, fps=29.97))
    bad = episode(2)
    labels = dataclasses.replace(bad.labels, slot_names=("x",) + bad.labels.slot_names[1:])
    with pytest.raises(DatasetError, match="slot 0 'x'.*another slot table"):
        schema.columns(dataclasses.replace(bad, labels=labels))
    nan = episode(3)
    uwbc = nan.labels.uwbc.copy()
    uwbc[5, 7] = np.nan
    valid = nan.labels.uwbc_valid.copy()
    valid[5, 7] = True  # a non-finite value where the slot is valid: refused (action's column 7 after manipulation)
    manip = schema.feature("action.manipulation").width
    nan_labels = dataclasses.replace(nan.labels, uwbc=uwbc, uwbc_valid=valid)
    with pytest.raises(
        DatasetError, match=f"capture0003/0.*action: non-finite value at frame 5, component {manip + 7}"
    ):
        schema.columns(dataclasses.replace(nan, labels=nan_labels))
    valid = valid.copy()
    valid[5, 7] = False  # where it is invalid, action holds 0 and action.uwbc keeps the error
    with pytest.raises(DatasetError, match="capture0003/0.*action.uwbc: non-finite value at frame 5, component 7"):
        schema.columns(dataclasses.replace(nan, labels=dataclasses.replace(nan.labels, uwbc=uwbc, uwbc_valid=valid)))
    from wbdata.motion import VideoRef

    video = dataclasses.replace(episode(4), videos={"cam_left_high": VideoRef("x.mp4", "0" * 64)})
    with pytest.raises(DatasetError, match="camera 'cam_left_high' has no video feature"):
        schema.columns(video)
