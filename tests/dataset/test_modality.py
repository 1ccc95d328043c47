"""meta/modality.json: the state and action groups of a dataset."""

from __future__ import annotations

from tests.dataset.helpers import episode
from wbdata.dataset.columns import resolve_schema
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.modality import modality_json


def test_modality_groups_cover_state_and_action():
    from wbdata.uwbc.spec import default_spec

    schema = resolve_schema(load_feature_spec(), episode(0))
    mod = modality_json(schema)
    state = mod["state"]
    assert [(g["start"], g["end"]) for g in state.values()] == [
        (0, 6),
        (6, 12),
        (12, 15),
        (15, 22),
        (22, 29),
        (29, 36),
        (36, 43),
    ]
    assert list(state)[-2:] == ["left_hand", "right_hand"]
    uspec = default_spec()
    # every action group slices LeRobot's `action`: the manipulation stream (28 columns), then the 56 UWBC slots
    manip = schema.feature("action.manipulation").width
    assert {g["original_key"] for g in mod["action"].values()} == {"action"}
    assert mod["action"]["right_hand"] == {"start": 21, "end": 28, "original_key": "action"}
    assert mod["action"]["pelvis_height"] == {"start": manip + 10, "end": manip + 11, "original_key": "action"}
    assert mod["action"]["turning_flag"]["start"] == manip + uspec.residual("turning_flag").slot
    names = schema.feature("action").names
    for group, rng in mod["action"].items():
        if group in [f.name for f in uspec.fields]:
            assert names[rng["start"] : rng["end"]] == uspec.slot_names[rng["start"] - manip : rng["end"] - manip]
    assert mod["annotation"] == {"human.task_description": {"original_key": "task_index"}}


def test_action_profile_groups_slice_only_its_slots():
    """With one controller's slots in `action`, each field's group covers the columns of its carried slots."""
    import dataclasses

    import numpy as np

    from wbdata.uwbc.profiles import load_profile

    slots = tuple(int(i) for i in np.flatnonzero(load_profile("amo").consumed))
    schema = resolve_schema(load_feature_spec(), dataclasses.replace(episode(0), action_slots=slots))
    action = modality_json(schema)["action"]
    names = schema.feature("action").names
    manip = schema.feature("action.manipulation").width
    assert len(names) == manip + len(slots)
    assert action["base_lin_vel"]["start"] == manip
    assert "lower_q" not in action  # AMO consumes no joint slot
    covered = sorted(i for g in action.values() for i in range(g["start"], g["end"]))
    assert covered == list(range(len(names)))  # the groups tile the action vector
