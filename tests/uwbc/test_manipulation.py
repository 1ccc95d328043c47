"""The manipulation stream (wbdata/uwbc/manipulation.py): arm targets + the configured hand model's joints."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.robot.hands import hand_model
from wbdata.uwbc.errors import LabelError
from wbdata.uwbc.manipulation import manipulation_stream
from wbdata.uwbc.spec import default_spec

from .helpers import random_joint_motion

SPEC = default_spec()


def with_hand(motion, name, order=None):
    model = hand_model(name)
    names = list(model.joint_names)
    values = np.linspace(model.lower, model.upper, motion.num_frames)  # (T, H) in the model's order
    if order is not None:
        names = [names[i] for i in order]
        values = values[:, order]
    units = tuple(model.joints[model.joint_names.index(n)].unit for n in names)
    return motion.replace(
        hand_joint_pos=values, hand_joint_names=tuple(names), hand_joint_units=units, hand_model=name
    ), model


@pytest.mark.parametrize("name", ["dex3", "brainco_revo2", "inspire"])
def test_hand_columns_follow_the_hand_model_order(name):
    m = random_joint_motion(num_frames=12)
    model = hand_model(name)
    order = list(reversed(range(model.num_joints)))
    m, model = with_hand(m, name, order)
    stream = manipulation_stream(m, SPEC)
    assert stream.hand_model == name
    assert stream.names == SPEC.arm_joints + model.joint_names
    assert stream.units == ("rad",) * 14 + tuple(j.unit for j in model.joints)
    np.testing.assert_array_equal(stream.values[:, :14], m.joint_pos_rad[:, 15:])
    np.testing.assert_allclose(stream.values[:, 14:], np.linspace(model.lower, model.upper, 12))
    assert stream.valid.shape == stream.values.shape and stream.valid.all()


def test_hand_requests_the_motion_cannot_serve():
    m = random_joint_motion(num_frames=5)
    assert manipulation_stream(m, SPEC).names == SPEC.arm_joints
    with pytest.raises(LabelError, match="no hand_joint_pos"):
        manipulation_stream(m, SPEC, "dex3")
    m_dex3, _ = with_hand(m, "dex3")
    with pytest.raises(LabelError, match="hand_model is 'dex3'"):
        manipulation_stream(m_dex3, SPEC, "inspire")
    partial = m_dex3.replace(
        hand_joint_pos=m_dex3.hand_joint_pos[:, 1:],
        hand_joint_names=m_dex3.hand_joint_names[1:],
        hand_joint_units=m_dex3.hand_joint_units[1:],
    )
    with pytest.raises(LabelError, match="lack joint 'left_hand_thumb_0_joint'"):
        manipulation_stream(partial, SPEC)
