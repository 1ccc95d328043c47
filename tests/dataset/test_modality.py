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
    assert mod["action"]["pelvis_height"] == {"start": 10, "end": 11, "original_key": "action.uwbc"}
    assert mod["action"]["turning_flag"]["start"] == uspec.residual("turning_flag").slot
    assert mod["action"]["right_hand"] == {"start": 21, "end": 28, "original_key": "action.manipulation"}
    assert mod["annotation"] == {"human.task_description": {"original_key": "task_index"}}
